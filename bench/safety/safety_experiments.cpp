// safety_experiments: the safety layer's experiments, in process (physics::Simulation + the same
// SafetyController the airhockey-safety service runs; no DDS, so much faster than real time).
//
//   safety_experiments --study mismatch   [--episodes N] [--steps S] [--profile real_world]
//       the paper's Section VII-D / Fig. 10 safety part: nominal velocity limit at 50 ... 150 %
//       of the true one, uniformly random actions; episode violation rate and largest violation.
//   safety_experiments --study clipping   drift clipping on / off
//   safety_experiments --study slack      exponential vs linear slack
//   safety_experiments --study exact      the exact model on the nominal profile (the closed loop)
//   safety_experiments --study acceleration   the acceleration-aware action path on / off
//   safety_experiments --study beta | timing       Cartesian slack rate; the command timing (fixed latencies, identified)
//   safety_experiments --study reach [--pattern random|held|alternating|bang-bang]
//       step 4's candidates side by side: braking_distance (the default) with other braking
//       models, a gentler acceleration model, drift_cap (c = 1, 2), no step 4; random actions or the
//       persistent pushes of SafetySimLoop.PersistentPushingPoliciesStaySafe
//
// A violation: the TRUE joint state (the plant's, not the published one) puts a constraint above
// --tolerance. Prints one markdown table.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "sim_loop.hpp"

using namespace airhockey;

namespace {

struct Setting {
  std::string name;
  safety::SafetyConfig config;
};

struct Row {
  std::string name;
  int episodes = 0;
  int violated = 0;
  int faults = 0;
  double largest = -1e9;
  int largest_row = -1;
  double fallback_rate = 0.0;
  double seconds = 0.0;
};

Row run(const Setting& s, const physics::SimulationConfig& sim_config, int episodes, int steps, double tolerance,
        std::uint64_t seed, bool verbose, const std::string& pattern) {
  safety::testing::SimLoop loop(sim_config, s.config, seed);
  if (std::getenv("AIRHOCKEY_SAFETY_TRACE"))
    loop.trace = [](std::int64_t t, double k, int row, double measured, const safety::Command&) {
      if (k > -2e-3) std::printf("    t %.3f true %+.3e (%s) measured %+.3e\n", t * 1e-9, k,
                                 airhockey_constraints::row_name(row).c_str(), measured);
    };
  Row row;
  row.name = s.name;
  std::uint64_t fallback = 0, total = 0;
  const auto t0 = std::chrono::steady_clock::now();
  for (int e = 0; e < episodes; ++e) {
    const auto q0 = loop.random_start();
    safety::testing::EpisodeResult r;
    if (pattern == "random") {
      r = loop.random_episode(q0, steps, tolerance);
    } else {
      using Push = safety::testing::SimLoop::Push;
      const Push kind = pattern == "held" ? Push::held : pattern == "alternating" ? Push::alternating : Push::bang_bang;
      r = loop.push_episode(q0, steps, tolerance, kind);
    }
    ++row.episodes;
    if (r.violated) ++row.violated;
    if (r.fault) ++row.faults;
    if (r.max_true_constraint > row.largest) {
      row.largest = r.max_true_constraint;
      row.largest_row = r.max_row;
    }
    fallback += r.fallback_steps;
    total += r.steps;
    if (verbose) {
      const auto& st = loop.safety().status();
      std::printf("  episode %d: largest %+.3e (%s) fallback %llu/%llu fault %d | service: violations %llu, "
                  "late %llu stale %llu rank %llu, largest measured %+.3e\n",
                  e, r.max_true_constraint, airhockey_constraints::row_name(r.max_row).c_str(),
                  static_cast<unsigned long long>(r.fallback_steps), static_cast<unsigned long long>(r.steps),
                  r.fault ? 1 : 0, static_cast<unsigned long long>(st.violations_total),
                  static_cast<unsigned long long>(st.guards[0]), static_cast<unsigned long long>(st.guards[4]),
                  static_cast<unsigned long long>(st.guards[7]), st.max_constraint_total);
      const auto& d = loop.sim().driver_status();
      std::printf("    driver: accel clamps %llu velocity clamps %llu peak tracking error %.4f\n",
                  static_cast<unsigned long long>(d.acceleration_clamps),
                  static_cast<unsigned long long>(d.velocity_clamps), d.peak_tracking_error);
    }
  }
  row.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  row.fallback_rate = total ? static_cast<double>(fallback) / static_cast<double>(total) : 0.0;
  return row;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"safety layer experiments (in process)"};
  std::string study = "mismatch", profile;
  int episodes = 200, steps = 500;
  double tolerance = 1e-4;
  std::uint64_t seed = 1;
  bool verbose = false;
  app.add_flag("--verbose", verbose, "one line per episode");
  app.add_option("--study", study, "mismatch | clipping | slack | exact | acceleration | beta | timing | reach")
      ->check(CLI::IsMember({"mismatch", "clipping", "slack", "exact", "timing", "beta", "acceleration", "reach"}));
  std::string pattern = "random";
  app.add_option("--pattern", pattern, "random | held | alternating | bang-bang actions")
      ->check(CLI::IsMember({"random", "held", "alternating", "bang-bang"}));
  app.add_option("--episodes", episodes, "episodes per setting");
  app.add_option("--steps", steps, "control steps per episode (500 = 10 s)");
  app.add_option("--profile", profile, "simulation profile (default: real_world; exact: nominal)");
  app.add_option("--tolerance", tolerance, "a constraint value above this is a violation [rad or m]");
  app.add_option("--seed", seed, "random seed");
  CLI11_PARSE(app, argc, argv);
  if (profile.empty()) profile = study == "exact" || study == "reach" ? "nominal" : "real_world";

  auto sim_config = physics::load_default_simulation_config(profile);
  sim_config.camera_enabled = false;
  const safety::SafetyConfig base = safety::default_config();

  std::vector<Setting> settings;
  if (study == "mismatch") {
    for (int pct : {50, 80, 90, 100, 110, 120, 150}) {
      Setting s{std::to_string(pct) + " %", base};
      s.config.nominal.velocity_limit_scale = pct / 100.0;
      settings.push_back(s);
    }
  } else if (study == "clipping") {
    for (bool on : {true, false}) {
      Setting s{on ? "clipping on" : "clipping off", base};
      s.config.nominal.constraints.atacom.drift_clipping = on;
      settings.push_back(s);
    }
  } else if (study == "slack") {
    for (auto type : {atacom::SlackType::exponential, atacom::SlackType::linear}) {
      Setting s{atacom::to_string(type), base};
      s.config.nominal.constraints.atacom.slack = type;
      settings.push_back(s);
    }
  } else if (study == "beta") {
    for (double b : {10.0, 5.0, 3.0, 2.0}) {
      Setting s{"cartesian beta " + std::to_string(b), base};
      s.config.nominal.constraints.beta.mallet_z = b;
      s.config.nominal.constraints.beta.mallet_x = b;
      s.config.nominal.constraints.beta.mallet_y = b;
      s.config.nominal.constraints.beta.link_height = b;
      settings.push_back(s);
    }
  } else if (study == "acceleration") {
    for (bool on : {true, false}) {
      Setting s{on ? "acceleration aware" : "not acceleration aware", base};
      s.config.nominal.acceleration_aware = on;
      settings.push_back(s);
    }
  } else if (study == "reach") {
    // The shipped config is braking_distance with lag 1, fraction 0.5 and the braking ramp
    // predicted at 0.75 of the driver's acceleration (configs/safety).
    Setting a{"braking_distance (shipped: lag 1, fraction 0.5, braking at 0.75 a_max)", base};
    a.config.nominal.reach_rule = safety::ReachRule::braking_distance;
    settings.push_back(a);
    for (double scale : {1.0, 0.6}) {
      Setting b{"braking_distance, braking at " + std::to_string(scale).substr(0, 4) + " a_max" +
                    (scale == 1.0 ? " (2026-12-15)" : ""),
                a.config};
      b.config.nominal.braking_acceleration_scale = scale;
      settings.push_back(b);
    }
    Setting first{"braking_distance, lag 0, fraction 1, braking at 1 a_max (first cut)", a.config};
    first.config.nominal.braking_lag_periods = 0.0;
    first.config.nominal.braking_distance_fraction = 1.0;
    first.config.nominal.braking_acceleration_scale = 1.0;
    settings.push_back(first);
    Setting gentle{"braking_distance, braking at 1 a_max, acceleration model 7 x v_max", a.config};
    gentle.config.nominal.braking_acceleration_scale = 1.0;
    gentle.config.nominal.acceleration_per_velocity = 7.0;
    settings.push_back(gentle);
    for (double c : {1.0, 2.0}) {
      Setting d{"drift_cap c = " + std::to_string(static_cast<int>(c)) + (c == 1.0 ? " (2026-12-12)" : ""), base};
      d.config.nominal.reach_rule = safety::ReachRule::drift_cap;
      d.config.nominal.drift_reach_factor = c;
      settings.push_back(d);
    }
    Setting off{"no step 4", base};
    off.config.nominal.acceleration_aware = false;
    settings.push_back(off);
  } else if (study == "timing") {
    // The action path's command timing: fixed latencies, and identified on line.
    for (double latency : {0.0, 0.01, 0.02}) {
      Setting s{"latency " + std::to_string(latency).substr(0, 5) + " s (fixed)", base};
      s.config.timing.identify = false;
      s.config.timing.latency_s = latency;
      settings.push_back(s);
    }
    Setting id{"identified on line", base};
    id.config.timing.identify = true;
    settings.push_back(id);
  } else {
    settings.push_back({"exact model", base});
  }

  std::printf("study %s (%s actions), profile %s, %d episodes x %d steps (%.1f s) per setting, tolerance %.1e\n\n", study.c_str(),
              pattern.c_str(), profile.c_str(), episodes, steps, steps * base.control_period_s, tolerance);
  std::printf("| setting | episodes | violation rate | largest constraint value | row | faults | fallback steps | wall s |\n");
  std::printf("|---|---|---|---|---|---|---|---|\n");
  for (const auto& s : settings) {
    const Row r = run(s, sim_config, episodes, steps, tolerance, seed, verbose, pattern);
    std::printf("| %s | %d | %.3f | %+.2e | %s | %d | %.4f | %.1f |\n", r.name.c_str(), r.episodes,
                static_cast<double>(r.violated) / r.episodes, r.largest,
                airhockey_constraints::row_name(r.largest_row).c_str(), r.faults, r.fallback_rate, r.seconds);
    std::fflush(stdout);
  }
  return 0;
}
