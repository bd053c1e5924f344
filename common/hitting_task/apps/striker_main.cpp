// scripted_striker: the scripted striker (hitting_task::ScriptedStriker) over the hitting task's
// evaluation starts, through the safety action path. Prints the success rate, the mallet speed at
// the first hit, the puck speed after it and the safety figures. With --policy FILE the same for
// an exported SAC policy (deterministic), e.g. the shipped one on the real-world profile.
//   scripted_striker [--task configs/hitting_task/task.yaml] [--profile nominal|real_world|large_gap]
//                    [--episodes 100] [--seed 1000] [--reach-rule braking_distance|drift_cap]
//                    [--no-acceleration-aware] [--drift-reach-factor 1] [--csv FILE]
//                    [--policy configs/policy/pretrained_nominal.pt]
//                    [--latency-s L [--lag-s TAU]]   (a fixed command timing instead of identifying it)
// The safety figures come twice: on the plant's true joint state and on the joint states the
// safety path sees (published: noisy and late).
#include <algorithm>
#include <cstdio>
#include <exception>
#include <array>
#include <fstream>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "airhockey_constraints/airhockey_constraints.hpp"
#include "hitting_task/hitting_env.hpp"
#include "hitting_task/scripted_striker.hpp"
#include "hitting_task/task_config.hpp"
#include "safety/command_timing.hpp"
#include "sac/policy.hpp"

using namespace airhockey::hitting_task;

namespace {
double percentile(std::vector<double> v, double p) {
  if (v.empty()) return -1.0;
  std::sort(v.begin(), v.end());
  const auto i = static_cast<std::size_t>(p * static_cast<double>(v.size() - 1) + 0.5);
  return v[std::min(i, v.size() - 1)];
}
}  // namespace

int main(int argc, char** argv) {
  std::string task = default_config_dir() + "/task.yaml", profile, reach_rule, csv;
  int episodes = 100;
  unsigned long long seed = 1000;
  bool no_aware = false;
  double drift_reach_factor = 0.0, strike_speed = 0.0;
  CLI::App app{"The scripted striker through the safety action path: success, speeds, safety"};
  app.add_option("--task", task, "task YAML");
  app.add_option("--profile", profile, "simulation profile (overrides the task's)");
  app.add_option("--episodes", episodes, "evaluation starts")->check(CLI::PositiveNumber);
  app.add_option("--seed", seed, "seed of the starts (the pre-training evaluation's: 1000)");
  app.add_option("--reach-rule", reach_rule, "step 4's rule (overrides the task's)");
  app.add_flag("--no-acceleration-aware", no_aware, "step 4 off");
  app.add_option("--drift-reach-factor", drift_reach_factor, "drift_cap's factor (overrides the task's)");
  app.add_option("--strike-speed", strike_speed, "desired mallet speed of the strike [m/s]");
  bool weighted = false;
  double setup = 0.0;
  app.add_flag("--limit-weighted", weighted, "least squares weighted by the velocity limits");
  app.add_option("--setup-distance", setup, "run-up behind the contact point [m]");
  app.add_option("--csv", csv, "per-episode CSV");
  std::string policy_file;
  app.add_option("--policy", policy_file, "evaluate this exported policy instead of the scripted striker");
  double latency = -1.0, lag = 0.0;
  app.add_option("--latency-s", latency, "fixed command latency of the action path [s] (default: identified on line)");
  app.add_option("--lag-s", lag, "with --latency-s: the fixed tracking lag [s]");
  double margin = -1.0;
  app.add_option("--residual-margin-periods", margin, "(B)'s residual margin memory [periods] (0: off; overrides the safety file's)");
  double margin_scale = -1.0;
  app.add_option("--residual-margin-scale", margin_scale, "ATACOM's rows tightened by this multiple of the residual margin (0: off; overrides the safety file's)");
  CLI11_PARSE(app, argc, argv);
  try {
    HittingTaskConfig cfg = load_task_config(task);
    if (!profile.empty()) cfg.profile = profile;
    airhockey::safety::NominalModelConfig& nominal = cfg.safety.nominal;
    if (!reach_rule.empty()) nominal.reach_rule = airhockey::safety::parse_reach_rule(reach_rule);
    if (no_aware) nominal.acceleration_aware = false;
    if (drift_reach_factor > 0.0) nominal.drift_reach_factor = drift_reach_factor;
    if (margin >= 0.0) nominal.residual_margin_periods = margin;
    if (margin_scale >= 0.0) nominal.residual_margin_scale = margin_scale;
    if (latency >= 0.0) {
      cfg.safety.timing.identify = false;
      cfg.safety.timing.latency_s = latency;
      cfg.safety.timing.tracking_lag_s = lag;
      cfg.safety.timing.max_latency_s = std::max(cfg.safety.timing.max_latency_s, latency);
      cfg.safety.timing.max_tracking_lag_s = std::max(cfg.safety.timing.max_tracking_lag_s, lag);
    }
    HittingEnv env(cfg);
    ScriptedStrikerConfig sc;
    if (strike_speed > 0.0) sc.strike_speed_m_s = strike_speed;
    if (setup > 0.0) sc.setup_distance_m = setup;
    sc.limit_weighted = weighted;
    ScriptedStriker striker(sc);
    std::unique_ptr<airhockey::sac::Policy> policy;
    if (!policy_file.empty())
      policy = std::make_unique<airhockey::sac::Policy>(airhockey::sac::Policy::load(policy_file));
    std::array<float, kObservationSize> obs{};
    std::array<float, kActionSize> act{};
    auto agent = [&]() {
      if (!policy) return striker.act(env);
      const Observation& o = env.observation();
      for (std::size_t i = 0; i < obs.size(); ++i) obs[i] = static_cast<float>(o[i]);
      policy->act(obs.data(), act.data());
      Action a{};
      for (std::size_t i = 0; i < a.size(); ++i) a[i] = act[i];
      return a;
    };
    std::mt19937_64 rng(seed);
    std::ofstream out;
    if (!csv.empty()) {
      out.open(csv);
      out << "episode,puck_x0,puck_y0,success,termination,steps,mallet_speed_at_hit,puck_speed_after_hit,"
             "max_constraint,max_constraint_row,violation_events,braking_periods,scaled_periods,max_constraint_seen,"
             "command_latency_s\n";
    }
    int successes = 0, hits = 0, violations = 0, violations_seen = 0;
    double worst_seen = -1e9;
    long braking = 0, scaled = 0, steps = 0;
    double worst = -1e9;
    int worst_row = -1;
    std::vector<double> mallet_speed, puck_speed, saturations;
    for (int e = 0; e < episodes; ++e) {
      const auto start = env.sample_start(rng);
      env.reset(start[0], start[1]);
      striker.reset(env);
      double saturation = -1.0;  // largest |command_i| / v_max,i in the period of the first hit
      while (!env.done()) {
        const int hits_before = env.episode_stats().mallet_hits;
        env.step(agent());
        if (hits_before == 0 && env.episode_stats().mallet_hits > 0)
          for (std::size_t i = 0; i < 7; ++i)
            saturation = std::max(saturation, std::abs(env.last_command()[i]) / env.action_gain()[i]);
      }
      if (saturation >= 0.0) saturations.push_back(saturation);
      const EpisodeStats& st = env.episode_stats();
      successes += st.success ? 1 : 0;
      if (st.mallet_speed_at_hit >= 0) {
        ++hits;
        mallet_speed.push_back(st.mallet_speed_at_hit);
        puck_speed.push_back(st.puck_speed_after_hit);
      }
      if (st.max_constraint > worst) {
        worst = st.max_constraint;
        worst_row = st.max_constraint_row;
      }
      violations += st.violation_events > 0 ? 1 : 0;
      worst_seen = std::max(worst_seen, st.max_constraint_seen);
      violations_seen += st.max_constraint_seen > cfg.violation_tolerance ? 1 : 0;
      braking += st.braking_periods;
      scaled += st.acceleration_scaled;
      steps += st.steps;
      if (out)
        out << e << ',' << start[0] << ',' << start[1] << ',' << (st.success ? 1 : 0) << ','
            << to_string(st.termination) << ',' << st.steps << ',' << st.mallet_speed_at_hit << ','
            << st.puck_speed_after_hit << ',' << st.max_constraint << ',' << st.max_constraint_row << ','
            << st.violation_events << ',' << st.braking_periods << ',' << st.acceleration_scaled << ','
            << st.max_constraint_seen << ',' << env.command_latency_s() << '\n';
    }
    std::printf("%s: profile %s, reach rule %s%s, %d episodes\n",
                policy ? ("policy " + policy_file).c_str() : "scripted striker", cfg.profile.c_str(),
                airhockey::safety::to_string(nominal.reach_rule), nominal.acceleration_aware ? "" : " (step 4 off)",
                episodes);
    const airhockey::safety::TimingEstimate te = env.timing_estimate();
    std::printf("  command timing: the path predicts with latency %.2f ms, lag %.1f ms (%s); the fit: %.2f ms, "
                "%.1f ms, contrast %.1f, %llu informative joint states\n",
                env.command_latency_s() * 1e3, env.tracking_lag_s() * 1e3,
                cfg.safety.timing.identify ? (te.identified ? "identified" : "not identified yet: the assumption")
                                           : "fixed",
                te.latency_s * 1e3, te.tracking_lag_s * 1e3, te.contrast,
                static_cast<unsigned long long>(te.informative_samples));
    std::printf("  success %.3f (%d of %d), hit the puck in %d\n", successes / static_cast<double>(episodes),
                successes, episodes, hits);
    std::printf("  mallet speed at the hit [m/s]: median %.3f, p10 %.3f, p90 %.3f, max %.3f\n",
                percentile(mallet_speed, 0.5), percentile(mallet_speed, 0.1), percentile(mallet_speed, 0.9),
                percentile(mallet_speed, 1.0));
    std::printf("  puck speed after the hit [m/s]: median %.3f, p10 %.3f, p90 %.3f\n", percentile(puck_speed, 0.5),
                percentile(puck_speed, 0.1), percentile(puck_speed, 0.9));
    const auto saturated = std::count_if(saturations.begin(), saturations.end(), [](double x) { return x > 0.94; });
    std::printf("  at the hit the fastest joint command is at %.2f (median) of its velocity limit; %ld of %zu hits "
                "with a joint at the driver's reference limit (0.95 of the velocity limit)\n",
                percentile(saturations, 0.5), static_cast<long>(saturated), saturations.size());
    std::printf("  largest constraint value %.3e (%s), episodes with a violation %d, braking periods %.3f, "
                "scaled periods %.3f\n",
                worst, worst_row >= 0 ? airhockey::airhockey_constraints::row_name(worst_row).c_str() : "-",
                violations, static_cast<double>(braking) / static_cast<double>(std::max(steps, 1L)),
                static_cast<double>(scaled) / static_cast<double>(std::max(steps, 1L)));
    std::printf("  on the joint states the safety path sees: largest constraint value %.3e, episodes above %.0e %d\n",
                worst_seen, cfg.violation_tolerance, violations_seen);
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "scripted_striker: %s\n", e.what());
    return 2;
  }
}
