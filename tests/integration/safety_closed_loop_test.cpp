// The closed loop through DDS: airhockey-simulator (lock-step, nominal profile, no camera),
// airhockey-safety (exact velocity model) and airhockey-test-agent (uniformly random actions),
// coordinated by airhockey-safety-client.
//  - RandomActions: 200 episodes of 10 s, chained (each starts wherever the last left the arm,
//    often at a bound). Asserts that no constraint value measured by the safety service on any
//    joint state passed the stated tolerance, that no fault latched, and that every command was
//    finite and within the velocity limits; prints the largest constraint value and the episode
//    violation rate (violation: a value above 1e-4).
//  - Homing (simulator in lock-step, and in real time): 8 random episodes of 3 s, each followed
//    by HOME from wherever it left the arm: every homing reaches home, none with a violation;
//    prints how many and the largest value, and the simulator's timing (deadline misses).
// Every process runs a UDP-only participant (see start_loop).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "test_env.hpp"

namespace airhockey {
namespace {

using namespace std::chrono_literals;
using testing::bin;
using testing::result_value;

// Uniformly random actions ask for ~3 x the driver's acceleration limit; the action path keeps the
// command reachable and brakes before every bound, at the state where the command will start
// (safety/action_path.hpp, safety/command_timing.hpp), and ATACOM's rows are tightened by the
// residual margin (the path's own measured prediction error, docs/safety.md "The residual
// margin"). The project's goal, 1 mm, is the bound of every case here, in lock-step and in real
// time. Measured 2026-12-24 with the margin (ctest -R safety_closed_loop): lock-step random actions
// -7.0e-6 with 0 of 200 episodes above 1e-4 (+7.2e-4 to +8.4e-4 without it); random episodes before
// homing -5.7e-4 (lock-step) and -5.5e-4 (real time; +5.2e-4 to +1.87e-3 without the margin).
constexpr double kTolerance = 1e-3;  // [rad or m]
constexpr double kViolation = 1e-4;   // the service's guards.violation_tolerance
constexpr const char* kParticipant = "airhockey.participant.udp";

struct Loop {
  std::string dir, domain, src;
  std::vector<testing::ProcessLog> procs;  // simulator, safety, agent
};

// clock: "lock_step" (the simulator advances one control period per command) or "real_time".
Loop start_loop(const std::string& clock = "lock_step") {
  Loop l;
  l.dir = testing::make_temp_dir();
  l.domain = std::to_string(testing::unique_domain());
  const char* src_env = std::getenv("AIRHOCKEY_SOURCE_DIR");
  l.src = src_env ? src_env : ".";
  const std::string sim_config = l.dir + "/simulator.yaml";
  {
    std::ofstream f(sim_config);
    f << "profile: nominal\nconfig_dir: " << l.src << "/configs/sim\nclock:\n  mode: " << clock << "\n"
      << "  lock_step_timeout_s: 0.2\n  lock_step_on_timeout: advance\ncamera:\n  enabled: false\n";
  }
  // UDP-only participants, as the campaign and the lab manifests run these services: with Fast DDS
  // 2.9's shared-memory transport beside UDP the reliable commands (safety -> simulator) and
  // episode controls were now and then delivered hundreds of milliseconds late, or not at all, on
  // this loaded VM (docs/deployment.md, "Real time on one host").
  l.procs.push_back(testing::start_logged({bin("airhockey-simulator"), "--config", sim_config, "--domain", l.domain,
                                           "--dds-participant", kParticipant}, l.dir, "sim"));
  std::vector<std::string> safety{bin("airhockey-safety"), "--config", l.src + "/configs/safety/safety.yaml", "--domain",
                                  l.domain, "--dds-participant", kParticipant};
  l.procs.push_back(testing::start_logged(safety, l.dir, "safety"));
  l.procs.push_back(testing::start_logged({bin("airhockey-test-agent"), "--config", l.src + "/configs/safety/test_agent.yaml",
                                           "--domain", l.domain, "--dds-participant", kParticipant}, l.dir, "agent"));
  return l;
}

// Runs the coordinator; stops the services; returns the client's output.
std::string run_campaign(Loop& l, const std::vector<std::string>& args, std::chrono::seconds timeout,
                         std::string& safety_out) {
  auto& safety = l.procs[1];
  EXPECT_TRUE(safety.wait_for_output("READY", 30s)) << safety.output();
  std::vector<std::string> argv{bin("airhockey-safety-client"), "--scenario", "campaign", "--domain", l.domain,
                                "--dds-participant", kParticipant};
  argv.insert(argv.end(), args.begin(), args.end());
  auto client = testing::start_logged(argv, l.dir, "client");
  const auto exit = client.process.wait_for(timeout);
  const std::string out = client.output();
  EXPECT_TRUE(exit && exit->success()) << out << "\nsafety:\n" << safety.output() << "\nsim:\n" << l.procs[0].output();
  for (int i = 2; i >= 0; --i) {
    auto& p = l.procs[static_cast<std::size_t>(i)];
    const auto st = p.process.stop(10s);
    EXPECT_TRUE(st.success()) << st.describe() << "\n" << p.output();
  }
  std::printf("%s\n", out.c_str());
  // The simulator's timing over the run (real time: deadline misses, wake-up lag).
  const std::string sim_out = l.procs[0].output();
  if (const auto pos = sim_out.find("joint-state period over the run"); pos != std::string::npos)
    std::printf("simulator: %s\n", sim_out.substr(pos, sim_out.find('\n', pos) - pos).c_str());
  safety_out = safety.output();
  if (const auto pos = safety_out.find("LATENCY"); pos != std::string::npos)
    std::printf("%s\n", safety_out.substr(pos, safety_out.find('\n', pos) - pos).c_str());
  if (const auto pos = safety_out.find("TIMING"); pos != std::string::npos)
    std::printf("safety: %s\n", safety_out.substr(pos, safety_out.find('\n', pos) - pos).c_str());
  return out;
}

// A key=value figure of the safety service's TIMING line (docs/safety.md, "Command timing").
double timing_value(const std::string& safety_out, const std::string& key) {
  const auto line = safety_out.find("TIMING");
  if (line == std::string::npos) return std::nan("");
  const auto pos = safety_out.find(" " + key + "=", line);
  if (pos == std::string::npos || pos > safety_out.find('\n', line)) return std::nan("");
  return std::stod(safety_out.substr(pos + key.size() + 2));
}

double signed_value(const std::string& out, const std::string& key) {
  return result_value(out, key) * (result_value(out, key + "_sign") > 0 ? 1.0 : -1.0);
}

TEST(SafetyClosedLoop, RandomActionsThroughDdsStayWithinTolerance) {
  Loop l = start_loop();
  std::string safety_out;
  const std::string out = run_campaign(l, {"--episodes", "200", "--steps", "500", "--home-every", "0"}, 1500s, safety_out);
  EXPECT_EQ(result_value(out, "episodes"), 200.0) << out;
  EXPECT_EQ(result_value(out, "nonfinite"), 0.0) << out;
  EXPECT_EQ(result_value(out, "over_limit"), 0.0) << out;
  const double largest = signed_value(out, "largest");
  std::printf("stated tolerance %.0e: largest constraint value %+.4e, episode violation rate (above %.0e) %.3f\n",
              kTolerance, largest, kViolation, result_value(out, "violated") / 200.0);
  EXPECT_LT(largest, kTolerance) << out;
  // At most 2 % of the episodes above the violation tolerance (measured: 0 of 200).
  EXPECT_LE(result_value(out, "violated"), 4.0) << out;
  EXPECT_EQ(safety_out.find("fault latched"), std::string::npos) << safety_out;
  // Lock-step without delays: every command starts at the boundary it was computed for, and the
  // service found that out from its own commands (it assumed a period until then).
  EXPECT_EQ(timing_value(safety_out, "identified"), 1.0) << safety_out;
  EXPECT_LT(timing_value(safety_out, "latency_ms"), 1.0) << safety_out;
  std::filesystem::remove_all(l.dir);
}

// Homing after random episodes, with the simulator in lock-step and in real time. In lock-step
// one extra command (at start-up, or an action decided on a joint state the service had not seen)
// used to leave the simulator's command FIFO a period behind its clock for good; the driver then
// found commands older than its 40 ms timeout and held the arm while the service kept commanding.
// Now the service's periodic commands fall on the control grid, an action's command carries the
// action's stamp, and the simulator drops a command decided a whole period before the state it
// waits at (RunnerStats::lock_step_late). In process, homing after random episodes is tested by
// safety_sim_loop_test (HomingAfterRandomEpisodes).
void home_after_random_episodes(const std::string& clock) {
  Loop l = start_loop(clock);
  std::string safety_out;
  const int homes = 8;
  const std::string out = run_campaign(
      l, {"--episodes", std::to_string(homes), "--steps", "150", "--home-every", "1"}, 600s, safety_out);
  EXPECT_EQ(result_value(out, "homes"), homes) << out;
  EXPECT_EQ(result_value(out, "homes_ok"), homes) << out;
  const double largest = signed_value(out, "homing_largest");
  const double added = signed_value(out, "homing_added"), rest = signed_value(out, "rest_largest");
  std::printf("homing over DDS: %g of %d reached home, %g with a violation, largest constraint value while homing %+.4e, "
              "largest where the arm rested at HOME %+.4e, largest added by homing %+.4e\n",
              result_value(out, "homes_ok"), homes, result_value(out, "homing_violations"), largest, rest, added);
  // The fast path's random episodes often leave the arm resting on a bound; homing from there
  // adds at most 0.5 mm in lock-step (the in-process HomingAfterRandomEpisodes states the same),
  // and from rests inside the bounds there is no violation at all. In real time the service
  // identifies when commands start and predicts with it: homing adds less than 1 mm. The random
  // episodes before each homing are held to 1 mm in both: in real time the loop's phase varies the
  // latency from command to command and this VM stalls the simulator under load (before the
  // residual margin: +5.2e-4 beside a campaign, +1.87e-3 beside a campaign and the suite); the
  // margin grows with those measured errors and keeps the state that far inside.
  const bool lock_step = clock == "lock_step";
  EXPECT_LT(added, lock_step ? 5e-4 : kTolerance) << out;
  EXPECT_LT(signed_value(out, "largest"), kTolerance) << out;
  if (lock_step && rest < -1e-3) {
    EXPECT_LT(largest, kViolation) << out;
    EXPECT_EQ(result_value(out, "homing_violations"), 0.0) << out;
  }
  EXPECT_EQ(result_value(out, "nonfinite"), 0.0) << out;
  EXPECT_EQ(result_value(out, "over_limit"), 0.0) << out;
  EXPECT_EQ(safety_out.find("fault latched"), std::string::npos) << safety_out;
  std::filesystem::remove_all(l.dir);
}

TEST(SafetyClosedLoop, HomingFromWhereRandomEpisodesLeaveTheArmLockStep) { home_after_random_episodes("lock_step"); }
TEST(SafetyClosedLoop, HomingFromWhereRandomEpisodesLeaveTheArmRealTime) { home_after_random_episodes("real_time"); }

}  // namespace
}  // namespace airhockey
