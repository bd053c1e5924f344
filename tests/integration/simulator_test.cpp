// The simulator service (airhockey-simulator) with a client process (airhockey-sim-probe) over
// DDS: in real time the joint states keep 1 kHz with stamps 1 ms apart, under 1% lost while
// the reader keeps up, and the camera frames come
// at their rate with the right size; the scaled clock runs twice as fast; in lock-step mode each
// command advances exactly one control period (20 joint states 1 ms apart and one ground truth),
// the clock holds without commands and ignores bad ones (counted, service DEGRADED), and the
// commanded joint velocity moves the arm. Every process is stopped and /dev/shm left clean.
#include <gtest/gtest.h>

#include <signal.h>

#include <fstream>
#include <sstream>
#include <iostream>
#include <regex>

#include "launcher/shm_cleanup.hpp"
#include "test_env.hpp"

namespace airhockey {
namespace {

using namespace std::chrono_literals;

struct SimulatorRun {
  std::string dir = testing::make_temp_dir();
  std::string domain = std::to_string(testing::unique_domain());
  std::set<std::string> shm_before = testing::shm_files();
  testing::ProcessLog sim;
  std::string final_output;  // the simulator's whole log, kept by stop_and_check

  /// Starts the simulator with the shipped service.yaml plus `overrides` (YAML lines) and `args`.
  void start(const std::string& overrides, const std::vector<std::string>& args = {}) {
    const char* source = std::getenv("AIRHOCKEY_SOURCE_DIR");
    ASSERT_NE(source, nullptr);
    const std::string shipped = testing::read_file(std::string(source) + "/configs/sim/service.yaml");
    // The shipped file with config_dir and constraints_file made absolute, then the test's keys replacing the shipped ones.
    std::string yaml;
    std::istringstream in(shipped);
    std::string line;
    std::set<std::string> replaced;
    std::istringstream ov(overrides);
    while (std::getline(ov, line))
      if (!line.empty() && line[0] != ' ') replaced.insert(line.substr(0, line.find(':')));
    bool skipping = false;
    while (std::getline(in, line)) {
      if (!line.empty() && line[0] != ' ' && line[0] != '#') skipping = replaced.count(line.substr(0, line.find(':'))) > 0;
      if (skipping || line.rfind("config_dir:", 0) == 0 || line.rfind("constraints_file:", 0) == 0) continue;
      yaml += line + "\n";
    }
    yaml += "config_dir: " + std::string(source) + "/configs/sim\n";
    yaml += "constraints_file: " + std::string(source) + "/configs/atacom/airhockey_constraints.yaml\n" + overrides;
    std::ofstream(dir + "/service.yaml") << yaml;
    std::vector<std::string> argv{testing::bin("airhockey-simulator"), "--config", dir + "/service.yaml", "--domain", domain};
    argv.insert(argv.end(), args.begin(), args.end());
    sim = testing::start_logged(argv, dir, "simulator");
    ASSERT_TRUE(sim.wait_for_output("simulator: profile", 20s)) << sim.output();
  }

  std::string probe(const std::vector<std::string>& args, const std::string& name) {
    std::vector<std::string> argv{testing::bin("airhockey-sim-probe"), "--domain", domain};
    argv.insert(argv.end(), args.begin(), args.end());
    auto p = testing::start_logged(argv, dir, name);
    const auto exit = p.process.wait_for(90s);
    EXPECT_TRUE(exit.has_value() && exit->success()) << p.output();
    const std::string out = p.output();
    std::cout << testing::result_line(out) << std::flush;
    return out;
  }

  /// SIGTERM: the simulator stops cleanly; nothing of this test is left in /dev/shm.
  void stop_and_check() {
    kill(sim.process.pid(), SIGTERM);
    const auto exit = sim.process.wait_for(20s);
    ASSERT_TRUE(exit.has_value()) << sim.output();
    EXPECT_TRUE(exit->success()) << sim.output();
    EXPECT_NE(sim.output().find("simulator stopped"), std::string::npos) << sim.output();
    // Port files re-created without a listener by a late send are removed as the launcher does
    // after a stop (launcher/shm_cleanup.hpp); segments and locked ports must be gone already.
    launcher::remove_lockless_ports(std::stoi(domain));
    std::string left;
    for (const auto& f : testing::shm_files_left(shm_before)) left += f + " ";
    EXPECT_TRUE(left.empty()) << "left in /dev/shm: " << left;
    final_output = sim.output();
    std::filesystem::remove_all(dir);
  }
};

double value(const std::string& out, const std::string& key) { return testing::result_value(out, key); }

TEST(Simulator, RealTimeKeepsJointStateRateAndPublishesCameraFrames) {
  SimulatorRun run;
  run.start("");  // the shipped config: real time, nominal profile, camera on
  const std::string out = run.probe({"--mode", "listen", "--duration-s", "3"}, "listen");
  ASSERT_NE(out.find("RESULT"), std::string::npos) << out;
  // Joint states: the simulator writes 1 kHz per wall second, stamps exactly 1 ms apart. Best
  // effort: while this reader keeps up a few may be lost (seen: 1-2 of 3000, single samples), under
  // 1%; a reader descheduled on a loaded machine also loses what its backlog overflows (seen: 81
  // of 2920 after an 88 ms stall, which failed the old 1% bound on all losses), bounded at 10% in
  // all only to catch a stream that mostly fails.
  const double count = value(out, "js_count");
  EXPECT_GT(value(out, "js_sent_rate_hz"), 950.0);
  EXPECT_LT(value(out, "js_sent_rate_hz"), 1050.0);
  EXPECT_NEAR(value(out, "time_scale"), 1.0, 0.02);
  EXPECT_DOUBLE_EQ(value(out, "js_step_min_ms"), 1.0);
  EXPECT_LT(value(out, "js_lost_on_time"), 0.01 * count) << "lost while the reader was on time";
  EXPECT_EQ(value(out, "js_lost"), value(out, "js_lost_on_time") + value(out, "js_lost_late"));
  EXPECT_LT(value(out, "js_lost"), 0.1 * count);
  if (value(out, "js_lost") == 0) {
    EXPECT_DOUBLE_EQ(value(out, "js_step_max_ms"), 1.0);
  }
  // Camera frames: 120 Hz, 640x480 BGR, stamps whole camera periods apart.
  EXPECT_GT(value(out, "frame_rate_hz"), 108.0);
  EXPECT_LT(value(out, "frame_rate_hz"), 132.0);
  EXPECT_EQ(value(out, "frame_width"), 640);
  EXPECT_EQ(value(out, "frame_height"), 480);
  EXPECT_EQ(value(out, "frame_bytes"), 640 * 480 * 3);
  EXPECT_EQ(value(out, "frame_bad"), 0);
  // Ground truth at the control rate, PA10 state present.
  EXPECT_GT(value(out, "gt_rate_hz"), 45.0);
  EXPECT_LT(value(out, "gt_rate_hz"), 55.0);
  EXPECT_EQ(value(out, "gt_bad"), 0);
  EXPECT_GT(value(out, "pa10"), 0);
  run.stop_and_check();
}

TEST(Simulator, ScaledClockRunsTwiceAsFast) {
  SimulatorRun run;
  run.start("clock: {mode: scaled, time_scale: 2.0}\ncamera: {enabled: false}\n");
  const std::string out = run.probe({"--mode", "listen", "--duration-s", "2"}, "listen");
  // 2 +-0.05 over the window, unless the simulator fell behind and took a new time base: the
  // scaled clock runs at normal priority, and a process descheduled for more than clock.max_lag_s
  // re-bases rather than bursting (1.896 measured beside a pre-training, 2026-12-25, after a
  // 100 ms stall). Never ahead.
  const double scale = value(out, "time_scale");
  EXPECT_LT(scale, 2.05) << out;
  EXPECT_GT(scale, 1.5) << out;
  EXPECT_LT(value(out, "js_rate_hz"), 2100.0);
  EXPECT_DOUBLE_EQ(value(out, "js_step_min_ms"), 1.0);
  EXPECT_EQ(value(out, "frames"), 0) << "camera off";
  run.stop_and_check();
  std::smatch m;
  const std::string& log = run.final_output;
  ASSERT_TRUE(std::regex_search(log, m, std::regex("resyncs ([0-9]+)"))) << log;
  const int resyncs = std::stoi(m[1]);
  std::printf("scaled x2: time scale %.4f over the window, %d re-bases of the clock\n", scale, resyncs);
  if (resyncs == 0) {
    EXPECT_NEAR(scale, 2.0, 0.05) << "no re-base, yet not twice as fast\n" << out;
  }
}

TEST(Simulator, LockStepAdvancesOnePeriodPerCommandAndTheArmMoves) {
  SimulatorRun run;
  run.start("clock: {mode: lock_step, lock_step_timeout_s: 1.0, lock_step_on_timeout: hold, lock_step_republish_s: 0.1}\n"
            "camera: {enabled: false}\ninitial_puck: [0.3, 0.2]\n");
  const std::string out = run.probe({"--mode", "lockstep", "--commands", "50", "--joint", "0", "--velocity", "0.3",
                                     "--bad-commands"},
                                    "lockstep");
  ASSERT_NE(out.find("RESULT"), std::string::npos) << out;
  EXPECT_EQ(value(out, "held"), 1) << "the clock moved without a command";
  EXPECT_EQ(value(out, "bad_held"), 1) << "a bad command moved the clock";
  EXPECT_EQ(value(out, "exact"), 50) << "periods that were not exactly 20 joint states 1 ms apart";
  EXPECT_EQ(value(out, "missing"), 0);
  EXPECT_EQ(value(out, "extra"), 0);
  EXPECT_EQ(value(out, "gt_exact"), 50);
  // 0.3 rad/s on joint 0 for 1 s of simulated time (less the acceleration ramp of the driver).
  EXPECT_GT(value(out, "dq"), 0.28);
  EXPECT_LT(value(out, "dq"), 0.31);
  EXPECT_LT(value(out, "dq_other_max"), 0.01);

  // The operator sees the counts: 50 accepted, 2 rejected, and the service degraded.
  auto status = testing::start_logged({testing::bin("airhockey-status"), "--domain", run.domain, "--listen-s", "2.5",
                                       "--expect", "simulator"},
                                      run.dir, "status");
  ASSERT_TRUE(status.process.wait_for(30s).has_value());
  const std::string table = status.output();
  std::cout << table << std::flush;
  EXPECT_NE(table.find("cmd 50 ok 2 rej (dds 0 per 1 fut 1"), std::string::npos) << table;
  EXPECT_NE(table.find("degraded"), std::string::npos) << table;
  run.stop_and_check();
}

// A command stream that stops while its writer goes on writing (the reader made deaf after 30
// commands, --test-deaf-commands-after: it takes and drops everything, as the stalled stream
// delivered nothing): the watchdog finds it once the writer's heartbeat is 5 commands ahead and
// quiet has lasted 1 s, re-creates the reader, and the commands arrive again; the heartbeat
// counts the stall (its topic counter too) and says DEGRADED only while it lasts.
TEST(Simulator, ACommandStreamThatStopsWhileItsWriterWritesIsFoundAndRecovered) {
  SimulatorRun run;
  run.start("clock: {mode: lock_step, lock_step_timeout_s: 0.05, lock_step_on_timeout: advance, lock_step_republish_s: 0.1}\n"
            "camera: {enabled: false}\n",
            {"--test-deaf-commands-after", "30"});
  const auto t0 = std::chrono::steady_clock::now();
  const std::string out = run.probe({"--mode", "lockstep", "--commands", "200", "--quiet-ms", "0"}, "lockstep");
  const double probe_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_NE(out.find("RESULT"), std::string::npos) << out;
  const std::string log = run.sim.output();
  const auto found = log.find("the command reader is re-created (stall 1, recovery 1)");
  ASSERT_NE(found, std::string::npos) << log;
  EXPECT_NE(log.find("joint velocity commands arrive again after the stall"), std::string::npos) << log;
  // Every command after the stall was accepted again: 200 sent, 30 before the deaf reader, the
  // ones lost while it was deaf (the watchdog's second and the heartbeat's lag: at 0.05 s per
  // period about 20 to 45) and none lost after.
  auto status = testing::start_logged({testing::bin("airhockey-status"), "--domain", run.domain, "--listen-s", "2.5",
                                       "--expect", "simulator"},
                                      run.dir, "status");
  ASSERT_TRUE(status.process.wait_for(30s).has_value());
  const std::string table = status.output();
  std::cout << table << std::flush;
  std::smatch m;
  ASSERT_TRUE(std::regex_search(table, m, std::regex("cmd ([0-9]+) ok"))) << table;
  const int accepted = std::stoi(m[1]);
  std::printf("probe %.1f s: %d of 200 commands accepted, the stall in the log: %s\n", probe_s, accepted,
              log.substr(found > 200 ? found - 200 : 0, 300).c_str());
  EXPECT_GE(accepted, 200 - 60) << table;
  EXPECT_LE(accepted, 200 - 5) << "the deaf reader dropped fewer than the watchdog needs to see";
  EXPECT_NE(table.find("cmd stalls 1"), std::string::npos) << table;
  EXPECT_EQ(table.find("STALLED"), std::string::npos) << "recovered: no longer stalled\n" << table;
  run.stop_and_check();
}

}  // namespace
}  // namespace airhockey
