// The PA10 reset in process, many in a row: physics::Simulation (table, puck, drift, the
// emulated PA10) + reset_sequencer::ResetSequencer + the estimator's puck filter on camera-like
// measurements (the true puck at the camera's rate and latency, with noise; none while the puck
// is held, off the table or in a goal). Between resets an "episode" hits the puck at a random
// speed and direction; the iiwa stays at home (the safety side reports it not homed during the
// episode and 1 s after, as homing takes). A puck the PA10 cannot reach is put back by the
// simulated operator (as the simulator service's operator does); a reset fault is cleared by the
// simulated operator after 5 s (as the coordinator does against the simulator). Prints the reset
// figures: operator interventions by kind, reset time, attempts, start error against the plan.
//
//   build/bin/reset_probe --profile real_world --resets 200 --tolerance 0.06
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <numeric>
#include <random>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "config/config.hpp"
#include "estimator/puck_filter.hpp"
#include "physics/simulation.hpp"
#include "reset_sequencer/reset_sequencer.hpp"

namespace reset_probe {
// The reset service's file (configs/reset/reset.yaml): its sequencer block, the rest accepted.
struct ResetFile {
  airhockey::reset_sequencer::ResetConfig sequencer;
};
void read_config(airhockey::config::Node& n, ResetFile& c) {
  std::int64_t domain = 0;
  double d = 0.0;
  std::string text;
  n.optional("domain_id", domain);
  n.optional("sequencer", c.sequencer);
  n.optional("pa10_state_timeout_wall_s", d);
  n.optional("report_period_s", d);
  n.optional("state_dir", text);
}
}  // namespace reset_probe

using namespace airhockey;
namespace rs = reset_sequencer;
using reset_probe::ResetFile;

namespace {

rs::Pa10Phase to_phase(pa10::Phase p) {
  switch (p) {
    case pa10::Phase::kIdle: return rs::Pa10Phase::idle;
    case pa10::Phase::kMovingToPick: return rs::Pa10Phase::moving_to_pick;
    case pa10::Phase::kPicking: return rs::Pa10Phase::picking;
    case pa10::Phase::kTransporting: return rs::Pa10Phase::carrying;
    case pa10::Phase::kPlacing: return rs::Pa10Phase::placing;
    case pa10::Phase::kRetracting: return rs::Pa10Phase::retracting;
    case pa10::Phase::kFault: return rs::Pa10Phase::fault;
  }
  return rs::Pa10Phase::fault;
}

double percentile(std::vector<double> v, double p) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  const double k = p * static_cast<double>(v.size() - 1);
  const auto i = static_cast<std::size_t>(k);
  return i + 1 < v.size() ? v[i] + (k - static_cast<double>(i)) * (v[i + 1] - v[i]) : v[i];
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"The PA10 reset in process, many in a row, with its figures"};
  std::string profile = "real_world", reset_file = std::string(AIRHOCKEY_SOURCE_DIR) + "/configs/reset/reset.yaml";
  int resets = 200;
  std::uint64_t seed = 1;
  double tolerance = 0.06, operator_delay_s = 3.0, clear_after_s = 5.0, episode_s = 3.0;
  double noise_m = 0.0006, frame_drop = 0.0;  // the vision's position RMS at rest (docs/vision.md)
  bool verbose = false;
  app.add_option("--profile", profile, "simulation profile (configs/sim)");
  app.add_option("--reset-config", reset_file, "the reset service's file (its sequencer block)");
  app.add_option("--resets", resets, "resets in a row")->check(CLI::PositiveNumber);
  app.add_option("--seed", seed, "targets and episodes");
  app.add_option("--tolerance", tolerance, "placement tolerance [m] (the campaign's reset_tolerance_m)");
  app.add_option("--noise", noise_m, "camera position noise, one sigma [m]");
  app.add_option("--frame-drop", frame_drop, "fraction of camera frames lost (a loaded lock-step pipeline drops ~25 %)");
  app.add_option("--episode-s", episode_s, "plant time of each episode between resets [s]");
  bool no_hits = false;
  app.add_flag("--no-hits", no_hits, "no hit in the episodes: each reset starts where the last left the puck");
  app.add_flag("--verbose", verbose, "a line per reset");
  CLI11_PARSE(app, argc, argv);

  auto sim_cfg = physics::load_default_simulation_config(profile);
  sim_cfg.camera_enabled = false;
  physics::Simulation sim(sim_cfg);
  sim.reset(-0.5, 0.0);
  const rs::ResetConfig rc = config::load_config_file<ResetFile>(reset_file).sequencer;
  rs::ResetSequencer seq(rc, 1);
  estimator::PuckFilter filter;
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0.0, noise_m);
  std::uniform_real_distribution<double> udrop(0.0, 1.0);
  std::uniform_real_distribution<double> ux(-0.7, -0.2), uy(-0.39105, 0.39105), uang(-M_PI, M_PI), uspeed(0.5, 2.5);

  const std::int64_t camera_period_ns = static_cast<std::int64_t>(1e9 / 120.0);
  const std::int64_t camera_latency_ns = static_cast<std::int64_t>(sim_cfg.profile.sensors.camera_latency_s * 1e9);
  struct Frame {
    std::int64_t due_ns;
    estimator::PuckMeasurement m;
  };
  std::vector<Frame> frames;
  std::int64_t next_frame_ns = 0, homed_after_ns = 0;
  bool episode = false;
  rs::Observations obs;
  std::int64_t operator_asked_ns = -1, fault_since_ns = -1;

  std::map<std::string, int> interventions;  // by kind
  std::vector<double> reset_s, attempts, err_plan, err_truth, start_speed;
  int off_target = 0, done = 0, pick_commands = 0, picks_failed_before = 0;
  double last_pick_x = 0.0, last_pick_y = 0.0;
  std::uint64_t failed_seen = 0;
  std::map<std::string, int> miss_kinds;

  auto step_world = [&](bool run_sequencer) {
    sim.step();
    const std::int64_t now = sim.time_ns();
    const auto truth = sim.ground_truth();
    const auto& pk = truth.puck;
    // The camera: the puck on the table and not in the gripper.
    if (now >= next_frame_ns) {
      next_frame_ns += camera_period_ns;
      const bool visible = !truth.puck_held && std::abs(pk.x) < 0.974 && std::abs(pk.y) < 0.519;
      if (visible && !(frame_drop > 0.0 && udrop(rng) < frame_drop)) {
        estimator::PuckMeasurement m;
        m.stamp_ns = now;
        m.x = pk.x + noise(rng);
        m.y = pk.y + noise(rng);
        frames.push_back({now + camera_latency_ns, m});
      }
    }
    while (!frames.empty() && frames.front().due_ns <= now) {
      filter.update(frames.front().m);
      frames.erase(frames.begin());
    }
    if (!run_sequencer || now % 10000000 != 0) return;
    const estimator::PuckEstimate e = filter.current();
    obs.puck.valid = true;
    obs.puck.stamp_ns = e.stamp_ns;
    obs.puck.tracking = e.status == estimator::TrackStatus::kTracking;
    obs.puck.x = e.state[0];
    obs.puck.y = e.state[1];
    obs.puck.vx = e.state[3];
    obs.puck.vy = e.state[4];
    obs.safety = {true, now, !episode && now >= homed_after_ns && sim.iiwa_at_home()};
    const auto& ps = sim.pa10_state();
    obs.pa10.valid = true;
    obs.pa10.stamp_ns = now;
    obs.pa10.command_id = ps.command_id;
    obs.pa10.phase = to_phase(ps.phase);
    obs.pa10.in_shared_workspace = ps.in_table_workspace;
    obs.pa10.holding_puck = ps.holding_puck;
    obs.pa10.failed_picks = static_cast<std::uint32_t>(ps.sequences_failed);
    obs.pa10.fault_reason = ps.fault == pa10::Fault::kNone ? "" : pa10::to_string(ps.fault);
    const rs::Output out = seq.update(now, obs);
    if (out.command) {
      pa10::Command c;
      c.id = out.command->command_id;
      c.pick_x = out.command->pick_x;
      c.pick_y = out.command->pick_y;
      c.place_x = out.command->place_x;
      c.place_y = out.command->place_y;
      switch (out.command->kind) {
        case rs::Pa10CommandKind::pick_and_place:
          c.type = pa10::Command::Type::kPickAndPlace;
          ++pick_commands;
          last_pick_x = c.pick_x;
          last_pick_y = c.pick_y;
          if (verbose)
            std::printf("    pick at (%+.3f, %+.3f): puck (%+.3f, %+.3f) v (%+.3f, %+.3f), estimate v (%+.3f, %+.3f)\n", c.pick_x,
                        c.pick_y, pk.x, pk.y, pk.vx, pk.vy, obs.puck.vx, obs.puck.vy);
          break;
        case rs::Pa10CommandKind::retract: c.type = pa10::Command::Type::kAbort; break;
        case rs::Pa10CommandKind::clear_fault: c.type = pa10::Command::Type::kClearFault; break;
      }
      sim.pa10_command(c);
    }
    if (ps.sequences_failed > failed_seen) {
      failed_seen = ps.sequences_failed;
      const double miss = std::hypot(pk.x - last_pick_x, pk.y - last_pick_y), speed = std::hypot(pk.vx, pk.vy);
      ++miss_kinds[ps.fault == pa10::Fault::kPuckNotFound ? (miss > 0.02 ? "missed by > 2 cm" : "too fast") : pa10::to_string(ps.fault)];
      if (verbose)
        std::printf("    pick failed (%s): puck (%+.3f, %+.3f) %.3f m from the pick point, %.3f m/s\n", pa10::to_string(ps.fault),
                    pk.x, pk.y, miss, speed);
    }
    const auto& st = seq.status();
    // The simulated operator: a puck the PA10 cannot reach is put back after operator_delay_s.
    if (st.waiting_for_operator) {
      if (operator_asked_ns < 0) operator_asked_ns = now;
      if (now - operator_asked_ns >= static_cast<std::int64_t>(operator_delay_s * 1e9) &&
          ps.phase == pa10::Phase::kIdle) {
        const bool unseen = st.operator_reason.find("not seen") != std::string::npos;
        const bool in_goal = truth.events.outcome != physics::Outcome::kNone || std::abs(pk.x) >= 0.974;
        ++interventions[unseen ? (in_goal ? "operator: puck in a goal or off the table" : "operator: puck not seen")
                               : "operator: puck outside the PA10's reach"];
        sim.set_puck_state(physics::PuckState{-0.5, 0.0, 0.0, 0.0, 0.0, 0.0});
        sim.physics().clear_events();
        operator_asked_ns = -1;
      }
    } else {
      operator_asked_ns = -1;
    }
    // A reset fault: cleared after clear_after_s (counted: a person had to come).
    if (st.phase == rs::Phase::fault) {
      if (fault_since_ns < 0) {
        fault_since_ns = now;
        ++interventions["fault: " + std::string(rs::to_string(st.fault))];
        if (verbose)
          std::printf("  fault: %s; puck truth (%+.3f, %+.3f) v (%+.3f, %+.3f), estimate (%+.3f, %+.3f) v (%+.3f, %+.3f) %s\n",
                      st.fault_reason.c_str(), pk.x, pk.y, pk.vx, pk.vy, obs.puck.x, obs.puck.y, obs.puck.vx,
                      obs.puck.vy, obs.puck.tracking ? "tracking" : "not tracking");
      }
      if (now - fault_since_ns >= static_cast<std::int64_t>(clear_after_s * 1e9)) {
        seq.operator_command();
        fault_since_ns = -1;
      }
    }
  };

  std::printf("reset_probe: profile %s, %d resets, tolerance %.3f m, seed %llu\n", profile.c_str(), resets, tolerance,
              static_cast<unsigned long long>(seed));
  for (int r = 0; r < resets; ++r) {
    // The episode: the puck hit at a random speed and direction, the iiwa "away" until 1 s after.
    episode = true;
    const double a = uang(rng), v = uspeed(rng);
    const auto truth = sim.ground_truth();
    if (!no_hits && !truth.puck_held && std::abs(truth.puck.x) < 0.974)
      sim.set_puck_state(physics::PuckState{truth.puck.x, truth.puck.y, 0.0, v * std::cos(a), v * std::sin(a), 0.0});
    const std::int64_t end = sim.time_ns() + static_cast<std::int64_t>(episode_s * 1e9);
    while (sim.time_ns() < end) step_world(true);
    episode = false;
    homed_after_ns = sim.time_ns() + 1000000000;
    // The reset.
    const double tx = ux(rng), ty = uy(rng);
    const std::int64_t t0 = sim.time_ns();
    seq.request(rs::Request{static_cast<std::uint64_t>(r + 1), static_cast<std::uint64_t>(r + 1), tx, ty, tolerance});
    bool ok = false;
    while (sim.time_ns() - t0 < static_cast<std::int64_t>(600e9)) {
      step_world(true);
      if (seq.status().phase == rs::Phase::done && seq.status().request_id == static_cast<std::uint64_t>(r + 1)) {
        ok = true;
        break;
      }
    }
    const auto& st = seq.status();
    const auto t = sim.ground_truth().puck;
    if (!ok) {
      std::printf("reset %d: not done after 600 s (phase %s, %s)\n", r + 1, rs::to_string(st.phase), st.fault_reason.c_str());
      continue;
    }
    ++done;
    reset_s.push_back(static_cast<double>(sim.time_ns() - t0) * 1e-9);
    attempts.push_back(st.attempts);
    err_plan.push_back(std::hypot(st.puck_x - tx, st.puck_y - ty));
    err_truth.push_back(std::hypot(t.x - tx, t.y - ty));
    start_speed.push_back(std::hypot(t.vx, t.vy));
    if (st.off_target) ++off_target;
    if (verbose)
      std::printf("reset %3d: target (%+.3f, %+.3f) %5.1f s, %u attempts, %s, puck (%+.3f, %+.3f) at %.3f m/s, error %.3f m%s\n",
                  r + 1, tx, ty, reset_s.back(), st.attempts, st.off_target ? "off target" : "on target", t.x, t.y,
                  start_speed.back(), err_truth.back(), st.request_operator_calls ? " (operator)" : "");
  }
  (void)picks_failed_before;
  int total_interventions = 0;
  std::printf("done %d of %d; PICK_AND_PLACE %d; off target %d; PA10 failed picks %llu\n", done, resets, pick_commands,
              off_target, static_cast<unsigned long long>(sim.pa10_state().sequences_failed));
  for (const auto& [kind, n] : miss_kinds) std::printf("  failed picks: %s %d\n", kind.c_str(), n);
  std::printf("operator interventions (per 1000 resets):\n");
  for (const auto& [kind, n] : interventions) {
    std::printf("  %-45s %4d  (%.1f)\n", kind.c_str(), n, 1000.0 * n / resets);
    if (kind.rfind("operator: puck in a goal", 0) != 0) total_interventions += n;
  }
  std::printf("  %-45s %4d  (%.1f)\n", "all but goal returns", total_interventions, 1000.0 * total_interventions / resets);
  std::printf("reset time (plant) median %.1f s, p95 %.1f s; attempts mean %.2f, max %.0f; start error vs plan (estimate) "
              "median %.3f m, p95 %.3f m; (truth) median %.3f m, p95 %.3f m; start speed median %.3f m/s, p95 %.3f m/s\n",
              percentile(reset_s, 0.5), percentile(reset_s, 0.95),
              attempts.empty() ? NAN : std::accumulate(attempts.begin(), attempts.end(), 0.0) / attempts.size(),
              attempts.empty() ? NAN : *std::max_element(attempts.begin(), attempts.end()), percentile(err_plan, 0.5),
              percentile(err_plan, 0.95), percentile(err_truth, 0.5), percentile(err_truth, 0.95),
              percentile(start_speed, 0.5), percentile(start_speed, 0.95));
  std::printf("drift map: %llu windows fitted, %llu dropped\n",
              static_cast<unsigned long long>(seq.drift_map().windows_fitted()),
              static_cast<unsigned long long>(seq.drift_map().windows_dropped()));
  return 0;
}
