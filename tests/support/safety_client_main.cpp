// airhockey-safety-client: a test process that plays the robot (joint states at 1 kHz of stamp
// time, integrating the commands it receives as an ideal velocity-controlled arm), the learner
// (one action per 20 ms of stamps) and the coordinator (episode control) against a real
// airhockey-safety process, feeds it the bad or missing input of one scenario, and reads back
// every command and status.
//
//   airhockey-safety-client --domain N --scenario NAME [--episodes-actions K]
//   scenarios: normal late malformed unknown_episode out_of_order stale_joint_state
//              malformed_joint_state constraint_violation bench
//   airhockey-safety-client --domain N --scenario campaign --episodes E --steps S --home-every H
//       the coordinator only, against airhockey-simulator + airhockey-safety + airhockey-test-agent:
//       E episodes of S steps (START, wait for step S in the safety status, STOP), HOME every H
//       episodes; prints
//       RESULT episodes=<n> largest=<k> violated=<n> homes=<n> homes_ok=<n> homing_violations=<n>
//         homing_largest=<|k|> homing_largest_sign=<0|1> homing_added=<|dk|> homing_added_sign=<0|1>
//         rest_largest=<|k|> rest_largest_sign=<0|1> commands=<n> nonfinite=<n> over_limit=<n>
//         (homing_added: the largest value while homing less where the arm rested when HOME went out,
//         clamped at 0 from below; rest_largest: the largest such resting value)
//         largest_sign=<0|1>   (a homing that does not reach home ends the campaign)
//       and one line per homing: HOME episode=<e> reached=<0|1> rest=<k> largest=<k> added=<dk> violations=<n>
//
// Every command is checked: finite, and within the iiwa's velocity limits. Prints
//   RESULT commands=<n> nonfinite=<n> over_limit=<n> max_ratio=<r> late=<n> malformed=<n>
//     unknown=<n> order=<n> stale=<n> bad_js=<n> violation=<n> rank=<n> fb_none=<n> fb_zero=<n>
//     fb_hold=<n> fb_stop=<n> fault_seen=<0|1> final_mode=<m> violations_total=<n>
//     rtt_median_us=<r> rtt_p99_us=<r>
// (guard counts from the last status; fb_* the fallbacks of every status received).
#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <limits>
#include <mutex>
#include <thread>
#include <vector>

#include <CLI/CLI.hpp>

#include "dds/participant.hpp"
#include "runtime/service_options.hpp"
#include "runtime/shutdown.hpp"
#include "runtime/time.hpp"
#include "safety/safety_controller.hpp"

namespace airhockey {
namespace {

using JointArray = std::array<double, 7>;
const JointArray kLimit{1.48353, 1.48353, 1.74533, 1.30900, 2.26893, 2.35619, 2.35619};
const double kNan = std::numeric_limits<double>::quiet_NaN();

struct Observed {
  std::mutex mutex;
  std::uint64_t commands = 0, nonfinite = 0, over_limit = 0;
  double max_ratio = 0.0;
  JointArray last_velocity{};
  std::int64_t last_command_stamp = 0;
  std::uint32_t last_step = 0;
  std::array<std::uint64_t, 4> fallbacks{};
  msgs::SafetyStatus last_status;
  bool have_status = false, fault_seen = false;
  std::vector<std::int64_t> rtt_ns;
  std::int64_t pending_send_ns = 0;
  std::uint32_t pending_step = 0;
};

JointArray pose_above_band(const JointArray& home, double dz) {
  kinematics::IiwaKinematics kin;
  kinematics::JointVector q0, q;
  for (int i = 0; i < 7; ++i) q0[i] = home[static_cast<std::size_t>(i)];
  Eigen::Vector3d p = kin.mallet_position(q0);
  p.z() += dz;
  kin.solve_mallet_ik(p, q0, q);
  JointArray out{};
  for (int i = 0; i < 7; ++i) out[static_cast<std::size_t>(i)] = q[i];
  return out;
}

struct CampaignArgs {
  int episodes = 200, steps = 500, home_every = 10;
  bool trace_homing = false;
  /// The episode control's readers to wait for before the first start (safety, simulator and
  /// agent; a lab set has also the estimator and the reset sequencer): a start sent before the
  /// agent's reader matched is lost to it (volatile), and the episode never moves.
  int control_readers = 3;
};

/// The participant's DDS options beside the domain and the profiles file.
struct DdsArgs {
  std::string participant_profile = "airhockey.participant";
  std::string security_dir;  ///< DDS Security folder (with a .secure profile); empty: plain
  std::string identity;      ///< empty: the program's own (safety_client)
};

int run(const std::string& scenario, int domain, const std::string& profiles, int bench_actions,
        const CampaignArgs& campaign = {}, const DdsArgs& dds_args = {}) {
  runtime::ShutdownSignal shutdown;
  dds::ParticipantOptions po;
  po.domain_id = domain;
  po.profiles_file = profiles;
  po.participant_profile = dds_args.participant_profile;
  po.security_dir = dds_args.security_dir;
  po.security_identity = dds_args.identity;
  po.service_name = "safety_client";
  dds::Participant participant(po);
  Observed obs;

  auto js_writer = participant.create_writer(dds::topics::kJointState);
  auto action_writer = participant.create_writer(dds::topics::kAgentAction);
  auto control_writer = participant.create_writer(dds::topics::kEpisodeControl);
  auto command_reader = participant.create_reader(dds::topics::kJointVelocityCommand, [&](const msgs::JointVelocityCommand& m) {
    std::lock_guard<std::mutex> lock(obs.mutex);
    ++obs.commands;
    bool finite = true;
    for (std::size_t i = 0; i < 7; ++i) {
      const double v = m.velocity_rad_s()[i];
      if (!std::isfinite(v)) finite = false;
      else {
        obs.max_ratio = std::max(obs.max_ratio, std::abs(v) / kLimit[i]);
        if (std::abs(v) > kLimit[i]) ++obs.over_limit;
      }
    }
    if (!finite) ++obs.nonfinite;
    obs.last_velocity = m.velocity_rad_s();
    obs.last_command_stamp = m.header().stamp_ns();
    obs.last_step = m.step();
    if (obs.pending_send_ns != 0 && m.step() == obs.pending_step) {
      obs.rtt_ns.push_back(runtime::monotonic_ns() - obs.pending_send_ns);
      obs.pending_send_ns = 0;
    }
  }, [](const msgs::JointVelocityCommand&, std::string&) { return true; });  // count non-finite ones too
  auto status_reader = participant.create_reader(dds::topics::kSafetyStatus, [&](const msgs::SafetyStatus& m) {
    std::lock_guard<std::mutex> lock(obs.mutex);
    obs.last_status = m;
    obs.have_status = true;
    ++obs.fallbacks[static_cast<std::size_t>(std::min<int>(3, static_cast<int>(m.fallback())))];
    if (m.mode() == msgs::SAFETY_FAULT) obs.fault_seen = true;
  });

  if (scenario == "campaign") {
    // The joint states, to report where a homing stalls (and, with --trace-homing, every 0.5 s
    // of stamps while homing: q - q_home and the newest command).
    std::mutex js_mutex;
    msgs::JointState newest_js;
    std::int64_t next_trace = 0;
    const JointArray home = safety::SafetyController(safety::default_config()).home_position();
    std::atomic<bool> homing_now{false};
    auto js_reader = participant.create_reader(dds::topics::kJointState, [&](const msgs::JointState& m) {
      std::lock_guard<std::mutex> lock(js_mutex);
      newest_js = m;
      if (campaign.trace_homing && homing_now && m.header().stamp_ns() >= next_trace) {
        next_trace = m.header().stamp_ns() + 500000000;
        JointArray v;
        std::int64_t cmd_stamp = 0;
        {
          std::lock_guard<std::mutex> lock2(obs.mutex);
          v = obs.last_velocity;
          cmd_stamp = obs.last_command_stamp;
        }
        std::printf("TRACE t=%.3f cmd_t=%.3f q-home", m.header().stamp_ns() * 1e-9, cmd_stamp * 1e-9);
        for (std::size_t i = 0; i < 7; ++i) std::printf(" %+.4f", m.position_rad()[i] - home[i]);
        std::printf(" qd");
        for (std::size_t i = 0; i < 7; ++i) std::printf(" %+.4f", m.velocity_rad_s()[i]);
        std::printf(" cmd");
        for (std::size_t i = 0; i < 7; ++i) std::printf(" %+.4f", v[i]);
        std::printf("\n");
        std::fflush(stdout);
      }
    });
    if (!control_writer->wait_for_readers(static_cast<std::size_t>(campaign.control_readers), std::chrono::seconds(30))) {
      std::cerr << campaign.control_readers << " readers (safety, simulator, agent, ...) did not all match the episode control within 30 s\n";
      return 1;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
    msgs::EpisodeControl control;
    auto send = [&](msgs::EpisodeCommand c, std::uint64_t id) {
      control.header().stamp_ns(0);
      control.episode_id(id);
      control.command(c);
      control_writer->write(control);
    };
    // Waits (wall time) until the newest status satisfies pred.
    auto wait_status = [&](auto pred, double seconds) {
      const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(static_cast<int>(seconds * 1000));
      while (std::chrono::steady_clock::now() < deadline && !shutdown.requested()) {
        {
          std::lock_guard<std::mutex> lock(obs.mutex);
          if (obs.have_status && pred(obs.last_status)) return true;
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(2));
      }
      return false;
    };
    double largest = -1e9, homing_largest = -1e9, homing_added = -1e9, rest_largest = -1e9;
    int violated = 0, homes = 0, homes_ok = 0, homing_violations = 0, done = 0;
    for (int e = 1; e <= campaign.episodes && !shutdown.requested(); ++e) {
      const auto id = static_cast<std::uint64_t>(e);
      send(msgs::EPISODE_START, id);
      if (!wait_status([&](const msgs::SafetyStatus& s) {
            return s.mode() == msgs::SAFETY_EPISODE && s.episode_id() == id && s.step() >= static_cast<std::uint32_t>(campaign.steps);
          }, 120.0)) {
        std::cerr << "episode " << e << " did not reach step " << campaign.steps << "\n";
        break;
      }
      {
        std::lock_guard<std::mutex> lock(obs.mutex);
        largest = std::max(largest, obs.last_status.max_constraint_value());
        if (obs.last_status.violations_episode() > 0) ++violated;
      }
      send(msgs::EPISODE_STOP, id);
      wait_status([&](const msgs::SafetyStatus& s) { return s.mode() == msgs::SAFETY_IDLE; }, 10.0);
      ++done;
      if (campaign.home_every > 0 && e % campaign.home_every == 0) {
        // Homing from wherever the random episode left the arm, once it has come to rest (the
        // service holds in idle; 300 ms of wall time is at least 15 control periods).
        std::this_thread::sleep_for(std::chrono::milliseconds(300));
        double rest = -1e9;  // the largest constraint value where the arm rests when HOME goes out
        {
          std::lock_guard<std::mutex> lock(obs.mutex);
          for (double k : obs.last_status.constraint_values()) rest = std::max(rest, k);
        }
        rest_largest = std::max(rest_largest, rest);
        ++homes;
        homing_now = true;
        send(msgs::EPISODE_HOME, id);
        const bool started = wait_status([&](const msgs::SafetyStatus& s) { return s.mode() == msgs::SAFETY_HOMING; }, 10.0);
        const bool ok = started && wait_status([&](const msgs::SafetyStatus& s) { return s.mode() == msgs::SAFETY_IDLE; }, 60.0);
        homing_now = false;
        if (!ok) {
          std::lock_guard<std::mutex> lock(js_mutex);
          std::cerr << "stalled at q - q_home =";
          for (std::size_t i = 0; i < 7; ++i) std::cerr << " " << newest_js.position_rad()[i] - home[i];
          std::cerr << ", qd =";
          for (std::size_t i = 0; i < 7; ++i) std::cerr << " " << newest_js.velocity_rad_s()[i];
          std::cerr << ", torque =";
          for (std::size_t i = 0; i < 7; ++i) std::cerr << " " << newest_js.torque_nm()[i];
          std::lock_guard<std::mutex> lock2(obs.mutex);
          std::cerr << ", newest command (stamp " << obs.last_command_stamp * 1e-9 << " s, joint state "
                    << newest_js.header().stamp_ns() * 1e-9 << " s) =";
          for (std::size_t i = 0; i < 7; ++i) std::cerr << " " << obs.last_velocity[i];
          std::cerr << ", status fallback " << static_cast<int>(obs.last_status.fallback()) << " constraint values =";
          for (double k : obs.last_status.constraint_values()) std::cerr << " " << k;
          std::cerr << "\n";
        }
        std::lock_guard<std::mutex> lock(obs.mutex);
        if (ok) ++homes_ok;
        else std::cerr << "homing after episode " << e << " did not reach home: mode " << static_cast<int>(obs.last_status.mode())
                       << " " << obs.last_status.fault_reason() << "\n";
        if (obs.last_status.violations_episode() > 0) ++homing_violations;
        // The status's largest value since HOME.
        homing_largest = std::max(homing_largest, obs.last_status.max_constraint_value());
        homing_added = std::max(homing_added, obs.last_status.max_constraint_value() - std::max(0.0, rest));
        std::printf("HOME episode=%d reached=%d rest=%+.6f largest=%+.6f added=%+.6f violations=%u\n", e, ok ? 1 : 0, rest,
                    obs.last_status.max_constraint_value(), obs.last_status.max_constraint_value() - std::max(0.0, rest),
                    static_cast<unsigned>(obs.last_status.violations_episode()));
        std::fflush(stdout);
        if (!ok) break;
      }
    }
    std::lock_guard<std::mutex> lock(obs.mutex);
    std::printf("RESULT episodes=%d largest=%.6f largest_sign=%d violated=%d homes=%d homes_ok=%d homing_violations=%d "
                "homing_largest=%.6f homing_largest_sign=%d homing_added=%.6f homing_added_sign=%d rest_largest=%.6f "
                "rest_largest_sign=%d commands=%llu nonfinite=%llu over_limit=%llu\n",
                done, std::abs(largest), largest > 0 ? 1 : 0, violated, homes, homes_ok, homing_violations,
                std::abs(homing_largest), homing_largest > 0 ? 1 : 0, std::abs(homing_added), homing_added > 0 ? 1 : 0,
                std::abs(rest_largest), rest_largest > 0 ? 1 : 0,
                static_cast<unsigned long long>(obs.commands), static_cast<unsigned long long>(obs.nonfinite),
                static_cast<unsigned long long>(obs.over_limit));
    std::printf("largest constraint value %+.6e over %d episodes, violation rate %.4f\n", largest, done,
                done ? static_cast<double>(violated) / done : 0.0);
    if (homes > 0)
      std::printf("homing: %d of %d reached home, %d with a violation, largest constraint value while homing %+.6e\n",
                  homes_ok, homes, homing_violations, homing_largest);
    std::fflush(stdout);
    return done == campaign.episodes ? 0 : 1;
  }

  if (!js_writer->wait_for_readers(1, std::chrono::seconds(20)) || !action_writer->wait_for_readers(1, std::chrono::seconds(20)) ||
      !control_writer->wait_for_readers(1, std::chrono::seconds(20))) {
    std::cerr << "the safety service did not match within 20 s\n";
    return 1;
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(300));

  const safety::SafetyController reference(safety::default_config());
  JointArray q = reference.home_position();
  std::int64_t stamp = 1000000;
  const std::int64_t kMs = 1000000;
  msgs::JointState js;
  msgs::AgentAction action;
  msgs::EpisodeControl control;
  auto send_control = [&](msgs::EpisodeCommand c, std::uint64_t id) {
    control.header().stamp_ns(stamp);
    control.episode_id(id);
    control.command(c);
    control_writer->write(control);
  };
  auto send_js = [&](const JointArray& pos, const JointArray& vel) {
    js.header().stamp_ns(stamp);
    js.position_rad(pos);
    js.velocity_rad_s(vel);
    js_writer->write(js);
  };
  auto send_action = [&](std::uint64_t episode, std::uint32_t step, std::vector<double> a, std::int64_t s) {
    action.header().stamp_ns(s);
    action.episode_id(episode);
    action.step(step);
    action.action(a);
    {
      std::lock_guard<std::mutex> lock(obs.mutex);
      obs.pending_send_ns = runtime::monotonic_ns();
      obs.pending_step = step;
    }
    action_writer->write(action);
  };
  // One millisecond of the robot: integrate the newest command, publish the joint state.
  auto tick = [&](bool publish = true) {
    JointArray v;
    {
      std::lock_guard<std::mutex> lock(obs.mutex);
      v = obs.last_velocity;
    }
    for (std::size_t i = 0; i < 7; ++i) q[i] += v[i] * 1e-3;
    stamp += kMs;
    if (publish) send_js(q, v);
    std::this_thread::sleep_for(std::chrono::microseconds(900));
  };
  auto good = [](int k) {
    std::vector<double> a(7);
    for (int i = 0; i < 7; ++i) a[static_cast<std::size_t>(i)] = 0.4 * std::sin(0.3 * k + i);
    return a;
  };

  for (int i = 0; i < 100; ++i) tick();  // idle: holds
  const std::uint64_t episode = 1;
  send_control(msgs::EPISODE_START, episode);
  const int steps = scenario == "bench" ? bench_actions : 60;
  for (int k = 1; k <= steps && !shutdown.requested(); ++k) {
    const auto step = static_cast<std::uint32_t>(k);
    if (scenario == "late" && k >= 20 && k < 35) {
      for (int t = 0; t < 20; ++t) tick();  // no action: 300 ms late
      continue;
    }
    if (scenario == "malformed" && k == 20) send_action(episode, step, {0.1, 0.2, 0.3}, stamp);
    else if (scenario == "malformed" && k == 21) send_action(episode, step, {0.1, kNan, 0, 0, 0, 0, 0}, stamp);
    else if (scenario == "malformed" && k == 22) send_action(episode, step, {0, 0, 0, 0, 0, 0, 100.0}, stamp);
    else if (scenario == "malformed" && k == 23) send_action(episode, step, {}, stamp);
    else send_action(episode, step, good(k), stamp);
    if (scenario == "unknown_episode" && k >= 20 && k < 25) send_action(99, step, good(k), stamp);
    if (scenario == "out_of_order" && k >= 20 && k < 25) {
      send_action(episode, step, good(k), stamp);          // repeated
      send_action(episode, step - 10, good(k), stamp);     // older
    }
    if (scenario == "stale_joint_state" && k == 20) {
      // The joint states stop for 400 ms of wall time; the learner keeps acting on newer stamps.
      for (int t = 0; t < 20; ++t) {
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
        stamp += 20 * kMs;
        send_action(episode, static_cast<std::uint32_t>(21 + t), good(t), stamp);
      }
      k = 40;
    }
    if (scenario == "constraint_violation" && k == 20) q = pose_above_band(reference.home_position(), 0.025);
    if (scenario == "constraint_violation" && k == 40) q = pose_above_band(reference.home_position(), 0.06);
    if (scenario == "constraint_violation" && k == 55) {
      q = reference.home_position();
      for (int t = 0; t < 300; ++t) tick();  // the controlled stop ramps down
      send_control(msgs::EPISODE_CLEAR_FAULT, episode);
      for (int t = 0; t < 5; ++t) tick();
      send_control(msgs::EPISODE_START, episode + 1);
      for (int t = 0; t < 5; ++t) tick();
      send_control(msgs::EPISODE_STOP, episode + 1);
      break;
    }
    for (int t = 0; t < 20; ++t) {
      if (scenario == "malformed_joint_state" && k >= 20 && k < 22) {
        JointArray bad = q, badv{};
        bad[static_cast<std::size_t>(t % 7)] = kNan;
        badv[static_cast<std::size_t>((t + 3) % 7)] = std::numeric_limits<double>::infinity();
        stamp += kMs;
        send_js(t % 2 ? bad : q, t % 2 ? JointArray{} : badv);
        std::this_thread::sleep_for(std::chrono::microseconds(900));
        continue;
      }
      tick();
    }
  }
  send_control(msgs::EPISODE_STOP, episode);
  for (int i = 0; i < 50; ++i) tick();  // idle again: holds
  std::this_thread::sleep_for(std::chrono::milliseconds(100));

  std::lock_guard<std::mutex> lock(obs.mutex);
  if (!obs.have_status) {
    std::cerr << "no safety status received\n";
    return 1;
  }
  const auto& g = obs.last_status.guards();
  std::vector<std::int64_t> rtt = obs.rtt_ns;
  std::sort(rtt.begin(), rtt.end());
  auto pct = [&](double p) {
    return rtt.empty() ? 0.0 : static_cast<double>(rtt[std::min(rtt.size() - 1, static_cast<std::size_t>(p * static_cast<double>(rtt.size())))]) * 1e-3;
  };
  std::printf("RESULT commands=%llu nonfinite=%llu over_limit=%llu max_ratio=%.4f late=%llu malformed=%llu unknown=%llu "
              "order=%llu stale=%llu bad_js=%llu violation=%llu rank=%llu fb_none=%llu fb_zero=%llu fb_hold=%llu "
              "fb_stop=%llu fault_seen=%d final_mode=%d violations_total=%llu rtt_median_us=%.1f rtt_p99_us=%.1f\n",
              static_cast<unsigned long long>(obs.commands), static_cast<unsigned long long>(obs.nonfinite),
              static_cast<unsigned long long>(obs.over_limit), obs.max_ratio,
              static_cast<unsigned long long>(g.late_action()), static_cast<unsigned long long>(g.malformed_action()),
              static_cast<unsigned long long>(g.unknown_episode()), static_cast<unsigned long long>(g.out_of_order()),
              static_cast<unsigned long long>(g.stale_joint_state()), static_cast<unsigned long long>(g.malformed_joint_state()),
              static_cast<unsigned long long>(g.constraint_violation()), static_cast<unsigned long long>(g.rank_deficient()),
              static_cast<unsigned long long>(obs.fallbacks[0]), static_cast<unsigned long long>(obs.fallbacks[1]),
              static_cast<unsigned long long>(obs.fallbacks[2]), static_cast<unsigned long long>(obs.fallbacks[3]),
              obs.fault_seen ? 1 : 0, static_cast<int>(obs.last_status.mode()),
              static_cast<unsigned long long>(obs.last_status.violations_total()), pct(0.5), pct(0.99));
  std::fflush(stdout);
  return 0;
}

}  // namespace
}  // namespace airhockey

int main(int argc, char** argv) {
  CLI::App app{"test client of airhockey-safety"};
  std::string scenario = "normal";
  int domain = 0, bench_actions = 2000;
  std::string profiles;
  airhockey::DdsArgs dds_args;
  app.add_option("--scenario", scenario)->check(CLI::IsMember({"normal", "late", "malformed", "unknown_episode", "out_of_order",
                                                               "stale_joint_state", "malformed_joint_state",
                                                               "constraint_violation", "bench", "campaign"}));
  app.add_option("--domain", domain);
  app.add_option("--dds-profiles", profiles);
  app.add_option("--dds-participant", dds_args.participant_profile);
  app.add_option("--dds-security", dds_args.security_dir, "DDS Security folder (with a .secure participant profile)");
  app.add_option("--dds-identity", dds_args.identity, "DDS Security identity (default: safety_client)");
  app.add_option("--bench-actions", bench_actions);
  airhockey::CampaignArgs campaign;
  app.add_option("--episodes", campaign.episodes);
  app.add_option("--steps", campaign.steps);
  app.add_option("--home-every", campaign.home_every);
  app.add_flag("--trace-homing", campaign.trace_homing);
  app.add_option("--control-readers", campaign.control_readers, "episode control readers to wait for (default 3)")
      ->check(CLI::Range(1, 64));
  CLI11_PARSE(app, argc, argv);
  airhockey::runtime::ServiceOptions options;
  options.dds_profiles_file = profiles;
  return airhockey::run(scenario, domain, airhockey::runtime::resolve_dds_profiles(options), bench_actions, campaign, dds_args);
}
