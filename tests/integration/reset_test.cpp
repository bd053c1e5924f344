// The PA10 reset over DDS, every service a process: airhockey-simulator (real time, nominal
// profile, camera on; it runs the emulated PA10), airhockey-vision, airhockey-estimator (the puck
// estimate the sequencer verifies with), airhockey-safety (holds the iiwa, reports it homed) and
// airhockey-reset, each on this test's own domain; this test plays the coordinator.
//  - ResetPutsThePuckWithinTolerance: a ResetRequest; the ResetStatus goes through the phases to
//    RESET_DONE; the puck (simulator's ground truth, and the estimate in the status) lies within the
//    tolerance of the requested position; while the PA10 was in the shared workspace the safety
//    service reported it and held the arm (fallback hold, pa10_in_workspace).
//  - InterlockBrokenThePa10IsNotSent: the iiwa not homed on purpose (the safety service in an
//    episode, not holding at home): the request waits in RESET_HOMING_ROBOT, no PICK_AND_PLACE is
//    ever sent, the PA10 never enters the shared workspace, and the homing timeout faults the
//    reset with its reason. Then the robot is homed (STOP, HOME) and the operator's CLEAR_FAULT
//    restarts the request, which completes.
//  - UnreachablePuckTheOperatorPutsItBack: the puck at rest beside the side rim, outside the reach
//    of a PA10 that picks only in its place region: the status waits for the operator
//    (waiting_for_operator, with the reason), the simulator's operator puts the puck back after
//    its delay, and the reset completes.
//  - ResetsInARowOnTheRealWorldProfileWithoutAnOperator: the real-world table (its air flow drifts
//    the puck on the +y half), lock-step, the simulator's operator off: 200 requests in a row to
//    random starts of the campaign's region (0.06 m, the real-world campaign's tolerance), each
//    DONE without a fault or an operator call; the figures printed (attempts, plant time, start
//    error against the plan from the ground truth, off-target starts). Halfway the reset service
//    is restarted: it reads back the drift map it kept in its state folder, and the file it leaves
//    has the resets' placements.
// Every process is stopped with SIGTERM and exits cleanly; no /dev/shm file of theirs is left.
#include <gtest/gtest.h>

#include <signal.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <mutex>
#include <random>
#include <sstream>

#include "dds/participant.hpp"
#include "launcher/shm_cleanup.hpp"
#include "test_env.hpp"

namespace airhockey {
namespace {

using namespace std::chrono_literals;

// The /dev/shm files a process has mapped or open (as vision_estimator_test: other engineers'
// processes may run beside this test).
std::set<std::string> shm_held_by(const std::string& pid) {
  std::set<std::string> out;
  const std::string maps = testing::read_file("/proc/" + pid + "/maps");
  for (std::size_t pos = maps.find("/dev/shm/"); pos != std::string::npos; pos = maps.find("/dev/shm/", pos + 1))
    out.insert(maps.substr(pos + 9, maps.find('\n', pos) - pos - 9));
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator("/proc/" + pid + "/fd", ec)) {
    const auto target = std::filesystem::read_symlink(e.path(), ec).string();
    if (target.rfind("/dev/shm/", 0) == 0) out.insert(target.substr(9));
  }
  return out;
}

struct Received {
  std::mutex mutex;
  std::vector<msgs::ResetStatus> status;
  std::vector<msgs::Pa10Command> commands;
  bool pa10_entered = false;          // any Pa10State with in_shared_workspace
  std::uint64_t safety_saw_pa10 = 0;  // SafetyStatus with pa10_in_workspace
  std::uint64_t safety_moved_with_pa10 = 0;  // ... and a fallback other than hold / stop
  std::uint64_t safety_homed = 0;
  msgs::GroundTruth truth;
  bool have_truth = false;
};

// Simulator settings beyond the shipped service.yaml's.
struct SimOptions {
  std::string profile = "nominal";
  bool lock_step = false;  ///< as fast as the services answer (the safety service's idle commands)
  bool operator_enabled = true;
};

class ResetLoop {
 public:
  /// reset_yaml: the reset service's config (empty: the shipped one); the puck starts at rest at
  /// initial_puck.
  explicit ResetLoop(const std::string& reset_yaml = "", std::array<double, 2> initial_puck = {-0.5, 0.0},
                     const SimOptions& sim = SimOptions()) {
    const char* source = std::getenv("AIRHOCKEY_SOURCE_DIR");
    src_ = source ? source : ".";
    dir_ = testing::make_temp_dir();
    domain_id_ = testing::unique_domain();
    const std::string domain = std::to_string(domain_id_);
    {
      // The shipped simulator config, with an absolute config_dir and the test's puck.
      std::istringstream in(testing::read_file(src_ + "/configs/sim/service.yaml"));
      std::string line, yaml;
      bool in_operator = false;
      while (std::getline(in, line)) {
        if (line.rfind("config_dir:", 0) == 0 || line.rfind("initial_puck:", 0) == 0 || line.rfind("profile:", 0) == 0)
          continue;
        if (!line.empty() && line[0] != ' ') in_operator = line.rfind("operator:", 0) == 0;
        if (sim.lock_step && line.find("mode: real_time") != std::string::npos)
          line.replace(line.find("mode: real_time"), 15, "mode: lock_step");
        if (in_operator && !sim.operator_enabled && line.find("enabled: true") != std::string::npos)
          line.replace(line.find("enabled: true"), 13, "enabled: false");
        yaml += line + "\n";
      }
      yaml += "profile: " + sim.profile + "\n";
      yaml += "config_dir: " + src_ + "/configs/sim\n";
      yaml += "initial_puck: [" + std::to_string(initial_puck[0]) + ", " + std::to_string(initial_puck[1]) + "]\n";
      std::ofstream(dir_ + "/simulator.yaml") << yaml;
      std::ofstream(dir_ + "/reset.yaml") << (reset_yaml.empty() ? testing::read_file(src_ + "/configs/reset/reset.yaml")
                                                                 : reset_yaml);
    }
    dds::ParticipantOptions opts;
    opts.domain_id = domain_id_;
    opts.profiles_file = src_ + "/configs/dds/profiles.xml";
    opts.service_name = "reset_test";
    participant_ = std::make_unique<dds::Participant>(opts);
    status_reader_ = participant_->create_reader(dds::topics::kResetStatus, [this](const msgs::ResetStatus& m) {
      std::lock_guard<std::mutex> lock(rx_.mutex);
      rx_.status.push_back(m);
    });
    command_reader_ = participant_->create_reader(dds::topics::kPa10Command, [this](const msgs::Pa10Command& m) {
      std::lock_guard<std::mutex> lock(rx_.mutex);
      rx_.commands.push_back(m);
    });
    pa10_reader_ = participant_->create_reader(dds::topics::kPa10State, [this](const msgs::Pa10State& m) {
      std::lock_guard<std::mutex> lock(rx_.mutex);
      rx_.pa10_entered = rx_.pa10_entered || m.in_shared_workspace();
    });
    safety_reader_ = participant_->create_reader(dds::topics::kSafetyStatus, [this](const msgs::SafetyStatus& m) {
      std::lock_guard<std::mutex> lock(rx_.mutex);
      if (m.pa10_in_workspace()) {
        ++rx_.safety_saw_pa10;
        if (m.fallback() != msgs::FALLBACK_HOLD && m.fallback() != msgs::FALLBACK_STOP) ++rx_.safety_moved_with_pa10;
      }
      rx_.safety_homed += m.iiwa_homed();
    });
    truth_reader_ = participant_->create_reader(dds::topics::kGroundTruth, [this](const msgs::GroundTruth& m) {
      std::lock_guard<std::mutex> lock(rx_.mutex);
      rx_.truth = m;
      rx_.have_truth = true;
    });
    request_writer_ = participant_->create_writer(dds::topics::kResetRequest);
    control_writer_ = participant_->create_writer(dds::topics::kEpisodeControl);

    const auto start = [&](const std::string& name, const std::string& config) {
      procs_.push_back(testing::start_logged(
          {testing::bin("airhockey-" + name), "--config", config, "--domain", domain}, dir_, name));
    };
    start("simulator", dir_ + "/simulator.yaml");
    start("vision", src_ + "/configs/vision/vision.yaml");
    start("estimator", src_ + "/configs/estimator/estimator.yaml");
    start("safety", src_ + "/configs/safety/safety.yaml");
    start("reset", dir_ + "/reset.yaml");
  }

  std::string logs() const {
    std::string out;
    for (const auto& p : procs_) out += "---- " + p.log + "\n" + p.output().substr(p.output().size() > 6000 ? p.output().size() - 6000 : 0);
    return out;
  }

  /// Every service up, the vision calibrated, the estimator tracking, the request matched.
  void wait_ready() {
    ASSERT_TRUE(procs_[0].wait_for_output("simulator: profile", 60s)) << logs();
    ASSERT_TRUE(procs_[1].wait_for_output("table pose from", 60s)) << logs();
    ASSERT_TRUE(procs_[3].wait_for_output("READY", 60s)) << logs();
    ASSERT_TRUE(procs_[4].wait_for_output("READY", 60s)) << logs();
    ASSERT_TRUE(request_writer_->wait_for_readers(1, 30s)) << logs();
    ASSERT_TRUE(control_writer_->wait_for_readers(4, 30s)) << logs();  // simulator, estimator, safety, reset
    std::this_thread::sleep_for(2s);  // the puck track settles
  }

  void send_request(std::uint64_t id, double x, double y, double tol) {
    msgs::ResetRequest r;
    r.request_id(id);
    r.episode_id(1);
    r.puck_x_m(x);
    r.puck_y_m(y);
    r.tolerance_m(tol);
    r.header().stamp_ns(1);
    request_writer_->write(r);
  }

  void send_control(msgs::EpisodeCommand c, std::uint64_t episode) {
    msgs::EpisodeControl m;
    m.episode_id(episode);
    m.command(c);
    m.kind(msgs::EPISODE_TRAIN);
    m.header().stamp_ns(1);
    control_writer_->write(m);
  }

  /// Waits for a status of request `id` in `phase`; returns it.
  /// The first status of request `id` in `phase`; with `or_fault`, also its first RESET_FAULT
  /// (the caller tells them apart), so that a latched fault ends the wait at once.
  std::optional<msgs::ResetStatus> wait_status(std::uint64_t id, msgs::ResetPhase phase, std::chrono::seconds timeout,
                                               bool or_fault = false) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < deadline) {
      {
        std::lock_guard<std::mutex> lock(rx_.mutex);
        for (const auto& s : rx_.status)
          if (s.request_id() == id && (s.phase() == phase || (or_fault && s.phase() == msgs::RESET_FAULT))) return s;
      }
      std::this_thread::sleep_for(20ms);
    }
    return std::nullopt;
  }

  /// Stops every process (the reset sequencer first, the simulator last) and checks /dev/shm.
  void stop_all() {
    std::set<std::string> held = shm_held_by("self");
    for (auto& p : procs_)
      for (const auto& f : shm_held_by(std::to_string(p.process.pid()))) held.insert(f);
    for (auto it = procs_.rbegin(); it != procs_.rend(); ++it) {
      kill(it->process.pid(), SIGTERM);
      const auto exit = it->process.wait_for(20s);
      ASSERT_TRUE(exit.has_value()) << it->output();
      EXPECT_TRUE(exit->success()) << it->output();
    }
    status_reader_.reset();
    command_reader_.reset();
    pa10_reader_.reset();
    safety_reader_.reset();
    truth_reader_.reset();
    request_writer_.reset();
    control_writer_.reset();
    participant_.reset();
    std::this_thread::sleep_for(500ms);
    // As the launcher does after a stop: a port file a late send re-created without a listener
    // (Fast DDS 2.9; launcher/shm_cleanup.hpp) goes. Everything else held must be gone already.
    const auto lockless = launcher::remove_lockless_ports(domain_id_);
    if (!lockless.empty()) std::printf("removed %zu port files without a listener (a late send)\n", lockless.size());
    const auto after = testing::shm_files();
    for (const auto& f : held)
      EXPECT_EQ(after.count(f), 0u) << "/dev/shm/" << f << " left behind";
  }

  /// Restarts the reset service (SIGTERM, a clean exit, the same config started again) and waits
  /// until it is READY and its request reader matched.
  void restart_reset() {
    testing::ProcessLog& p = procs_[4];
    kill(p.process.pid(), SIGTERM);
    const auto exit = p.process.wait_for(20s);
    ASSERT_TRUE(exit.has_value()) << p.output();
    EXPECT_TRUE(exit->success()) << p.output();
    p = testing::start_logged({testing::bin("airhockey-reset"), "--config", dir_ + "/reset.yaml", "--domain",
                               std::to_string(domain_id_)},
                              dir_, "reset_restarted");
    ASSERT_TRUE(p.wait_for_output("READY", 60s)) << logs();
    ASSERT_TRUE(request_writer_->wait_for_readers(1, 30s)) << logs();
    std::this_thread::sleep_for(2s);  // the old reader's match is gone, the new one's settled
  }
  const testing::ProcessLog& reset_service() const { return procs_[4]; }

  Received& rx() { return rx_; }
  const testing::ProcessLog& simulator() const { return procs_[0]; }
  const std::string& dir() const { return dir_; }

 private:
  std::string src_, dir_;
  int domain_id_ = 0;
  Received rx_;
  std::unique_ptr<dds::Participant> participant_;
  std::unique_ptr<dds::Reader<msgs::ResetStatus>> status_reader_;
  std::unique_ptr<dds::Reader<msgs::Pa10Command>> command_reader_;
  std::unique_ptr<dds::Reader<msgs::Pa10State>> pa10_reader_;
  std::unique_ptr<dds::Reader<msgs::SafetyStatus>> safety_reader_;
  std::unique_ptr<dds::Reader<msgs::GroundTruth>> truth_reader_;
  std::unique_ptr<dds::Writer<msgs::ResetRequest>> request_writer_;
  std::unique_ptr<dds::Writer<msgs::EpisodeControl>> control_writer_;
  std::vector<testing::ProcessLog> procs_;
};

TEST(ResetIntegration, ResetPutsThePuckWithinTolerance) {
  ResetLoop loop;
  ASSERT_NO_FATAL_FAILURE(loop.wait_ready());
  // The puck starts at rest at (-0.5, 0) (configs/sim/service.yaml).
  const double x = -0.3, y = 0.15, tol = 0.02;
  loop.send_request(11, x, y, tol);
  const auto done = loop.wait_status(11, msgs::RESET_DONE, 60s);
  ASSERT_TRUE(done.has_value()) << loop.logs();
  std::this_thread::sleep_for(300ms);  // a ground truth after the verification

  std::vector<msgs::ResetPhase> phases;
  msgs::GroundTruth truth;
  {
    std::lock_guard<std::mutex> lock(loop.rx().mutex);
    for (const auto& s : loop.rx().status)
      if (s.request_id() == 11 && (phases.empty() || phases.back() != s.phase())) phases.push_back(s.phase());
    truth = loop.rx().truth;
    ASSERT_TRUE(loop.rx().have_truth);
    ASSERT_EQ(loop.rx().commands.size(), 1u);
    const auto& c = loop.rx().commands[0];
    EXPECT_EQ(c.kind(), msgs::PA10_PICK_AND_PLACE);
    EXPECT_NEAR(c.pick_x_m(), -0.5, 0.01);
    EXPECT_NEAR(c.pick_y_m(), 0.0, 0.01);
    EXPECT_DOUBLE_EQ(c.place_x_m(), x);
    EXPECT_DOUBLE_EQ(c.place_y_m(), y);
    EXPECT_TRUE(loop.rx().pa10_entered);
    // The other side of the interlock: the safety service saw the PA10 and never moved the arm.
    EXPECT_GT(loop.rx().safety_saw_pa10, 10u);
    EXPECT_EQ(loop.rx().safety_moved_with_pa10, 0u);
  }
  const std::vector<msgs::ResetPhase> expected{msgs::RESET_HOMING_ROBOT, msgs::RESET_WAITING_PUCK_REST,
                                               msgs::RESET_PICKING,      msgs::RESET_PLACING,
                                               msgs::RESET_RETRACTING,   msgs::RESET_VERIFYING,
                                               msgs::RESET_DONE};
  EXPECT_EQ(phases, expected);
  EXPECT_EQ(done->attempts(), 1u);
  EXPECT_EQ(done->fault_reason().size(), 0u);
  const double estimated = std::hypot(done->puck_x_m() - x, done->puck_y_m() - y);
  const double actual = std::hypot(truth.puck().x_m() - x, truth.puck().y_m() - y);
  std::printf("reset to (%.3f, %.3f): estimated %.1f mm, true %.1f mm from the target (tolerance %.0f mm)\n", x, y,
              estimated * 1e3, actual * 1e3, tol * 1e3);
  EXPECT_LE(estimated, tol);
  EXPECT_LE(actual, tol);
  EXPECT_TRUE(truth.puck_on_table());
  ASSERT_NO_FATAL_FAILURE(loop.stop_all());
  std::filesystem::remove_all(loop.dir());
}

TEST(ResetIntegration, InterlockBrokenThePa10IsNotSent) {
  ResetLoop loop("sequencer:\n  homing_timeout_s: 6.0\n");
  ASSERT_NO_FATAL_FAILURE(loop.wait_ready());
  // The iiwa is not homed and holding: the safety service runs an episode (no learner: it
  // commands drift compensation alone).
  loop.send_control(msgs::EPISODE_START, 5);
  std::this_thread::sleep_for(500ms);
  loop.send_request(21, -0.3, 0.15, 0.02);
  ASSERT_TRUE(loop.wait_status(21, msgs::RESET_HOMING_ROBOT, 10s).has_value()) << loop.logs();
  const auto fault = loop.wait_status(21, msgs::RESET_FAULT, 30s);
  ASSERT_TRUE(fault.has_value()) << loop.logs();
  EXPECT_NE(fault->fault_reason().to_string().find("homed and holding"), std::string::npos) << fault->fault_reason();
  {
    std::lock_guard<std::mutex> lock(loop.rx().mutex);
    EXPECT_TRUE(loop.rx().commands.empty()) << "no PA10 command while the iiwa is not homed";
    EXPECT_FALSE(loop.rx().pa10_entered);
    for (const auto& s : loop.rx().status)
      if (s.request_id() == 21) {
        EXPECT_NE(s.phase(), msgs::RESET_PICKING);
        EXPECT_NE(s.phase(), msgs::RESET_WAITING_PUCK_REST);
      }
  }
  std::printf("%s\n", fault->fault_reason().c_str());

  // Homed again, the operator clears the fault: the request restarts and completes.
  loop.send_control(msgs::EPISODE_STOP, 5);
  loop.send_control(msgs::EPISODE_HOME, 6);
  const auto homed_deadline = std::chrono::steady_clock::now() + 30s;
  std::uint64_t homed_before = 0;
  {
    std::lock_guard<std::mutex> lock(loop.rx().mutex);
    homed_before = loop.rx().safety_homed;
  }
  while (std::chrono::steady_clock::now() < homed_deadline) {
    {
      std::lock_guard<std::mutex> lock(loop.rx().mutex);
      if (loop.rx().safety_homed > homed_before + 10) break;
    }
    std::this_thread::sleep_for(20ms);
  }
  loop.send_control(msgs::EPISODE_CLEAR_FAULT, 6);
  const auto done = loop.wait_status(21, msgs::RESET_DONE, 60s);
  ASSERT_TRUE(done.has_value()) << loop.logs();
  {
    std::lock_guard<std::mutex> lock(loop.rx().mutex);
    ASSERT_EQ(loop.rx().commands.size(), 1u);
    EXPECT_EQ(loop.rx().commands[0].kind(), msgs::PA10_PICK_AND_PLACE);
  }
  ASSERT_NO_FATAL_FAILURE(loop.stop_all());
  std::filesystem::remove_all(loop.dir());
}

TEST(ResetIntegration, UnreachablePuckTheOperatorPutsItBack) {
  // A PA10 that picks only inside its place region (|y| <= 0.45): the puck beside the side rim
  // is on the table, out of its reach.
  std::string yaml = testing::read_file(std::string(std::getenv("AIRHOCKEY_SOURCE_DIR") ? std::getenv("AIRHOCKEY_SOURCE_DIR") : ".") +
                                        "/configs/reset/reset.yaml");
  const std::string key = "pick_half_width: 0.5";
  ASSERT_NE(yaml.find(key), std::string::npos);
  yaml.replace(yaml.find(key), key.size(), "pick_half_width: 0.45");
  ResetLoop loop(yaml, {0.2, 0.47});
  ASSERT_NO_FATAL_FAILURE(loop.wait_ready());
  loop.send_request(31, -0.3, -0.15, 0.02);
  const auto done = loop.wait_status(31, msgs::RESET_DONE, 60s);
  ASSERT_TRUE(done.has_value()) << loop.logs();
  bool waited = false;
  std::string reason;
  {
    std::lock_guard<std::mutex> lock(loop.rx().mutex);
    for (const auto& s : loop.rx().status)
      if (s.request_id() == 31 && s.waiting_for_operator()) {
        waited = true;
        reason = s.operator_reason().to_string();
        EXPECT_EQ(s.phase(), msgs::RESET_WAITING_PUCK_REST);
      }
    ASSERT_EQ(loop.rx().commands.size(), 1u) << loop.logs();
    EXPECT_NEAR(loop.rx().commands[0].pick_x_m(), -0.5, 0.01);  // where the operator put it
    EXPECT_NEAR(loop.rx().commands[0].pick_y_m(), 0.0, 0.01);
  }
  EXPECT_TRUE(waited);
  EXPECT_NE(reason.find("outside the PA10's reach"), std::string::npos) << reason;
  EXPECT_NE(loop.simulator().output().find("operator: puck put back"), std::string::npos) << loop.simulator().output();
  EXPECT_FALSE(done->waiting_for_operator());
  ASSERT_NO_FATAL_FAILURE(loop.stop_all());
  std::filesystem::remove_all(loop.dir());
}

TEST(ResetIntegration, ResetsInARowOnTheRealWorldProfileWithoutAnOperator) {
  SimOptions sim;
  sim.profile = "real_world";
  sim.lock_step = true;
  sim.operator_enabled = false;
  // Lock-step runs the plant several times faster than the wall clock: the shipped 0.5 s of plant
  // time for a stale PA10 or safety state is ~80 ms of wall time there, which a loaded machine's
  // DDS delivery can exceed (a pa10_stale fault beside the suite). 2 s of plant time keeps the
  // guard (the service's wall-clock guard, 2 s, stays as shipped).
  std::string yaml = testing::read_file(std::string(std::getenv("AIRHOCKEY_SOURCE_DIR") ? std::getenv("AIRHOCKEY_SOURCE_DIR") : ".") +
                                        "/configs/reset/reset.yaml");
  const std::string key = "state_stale_s: 0.5";
  ASSERT_NE(yaml.find(key), std::string::npos);
  yaml.replace(yaml.find(key), key.size(), "state_stale_s: 2.0");
  // What the drift map learns is kept in a state folder; halfway the service is restarted and must
  // read it back (docs/reset.md, "Kept across restarts").
  const std::string state_dir = testing::make_temp_dir();
  const std::string state_key = "state_dir: \"\"";
  ASSERT_NE(yaml.find(state_key), std::string::npos);
  yaml.replace(yaml.find(state_key), state_key.size(), "state_dir: " + state_dir);
  ResetLoop loop(yaml, {-0.5, -0.2}, sim);
  ASSERT_NO_FATAL_FAILURE(loop.wait_ready());
  const char* count = std::getenv("AIRHOCKEY_RESET_COUNT");  // fewer for a quick look
  const int n = count ? std::max(1, std::atoi(count)) : 200;
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> ux(-0.7, -0.2), uy(-0.39105, 0.39105);
  std::vector<double> elapsed, error;
  int attempts = 0, more_than_one = 0, off_target = 0, operator_calls = 0, faults = 0;
  for (int i = 1; i <= n; ++i) {
    if (i == n / 2 + 1 && n >= 2) {
      ASSERT_NO_FATAL_FAILURE(loop.restart_reset());
      EXPECT_NE(loop.reset_service().output().find("drift map restored from"), std::string::npos)
          << loop.reset_service().output();
    }
    const double x = ux(rng), y = uy(rng);
    loop.send_request(static_cast<std::uint64_t>(1000 + i), x, y, 0.06);
    const auto done = loop.wait_status(static_cast<std::uint64_t>(1000 + i), msgs::RESET_DONE, 120s, /*or_fault=*/true);
    ASSERT_TRUE(done.has_value()) << "reset " << i << " of " << n << " to (" << x << ", " << y
                                  << "): neither DONE nor a fault within 120 s\n" << loop.logs();
    ASSERT_EQ(done->phase(), msgs::RESET_DONE) << "reset " << i << " of " << n << " to (" << x << ", " << y
                                               << "): fault " << done->fault_reason().to_string() << "\n" << loop.logs();
    elapsed.push_back(done->elapsed_s());
    attempts += static_cast<int>(done->attempts());
    more_than_one += done->attempts() > 1;
    off_target += done->off_target();
    operator_calls += static_cast<int>(done->operator_calls());
    faults += static_cast<int>(done->faults());
    {
      std::lock_guard<std::mutex> lock(loop.rx().mutex);
      if (loop.rx().have_truth)
        error.push_back(std::hypot(loop.rx().truth.puck().x_m() - x, loop.rx().truth.puck().y_m() - y));
    }
  }
  auto pct = [](std::vector<double> v, double q) {
    std::sort(v.begin(), v.end());
    return v.empty() ? NAN : v[static_cast<std::size_t>(std::min<double>(v.size() - 1, std::ceil(q * v.size()) - 1))];
  };
  std::printf("real world, %d resets in a row, no operator: faults %d, operator calls %d, attempts %d (%d resets above "
              "one), off target %d; plant time per reset median %.1f s, p95 %.1f s; start error (ground truth) median "
              "%.3f m, p95 %.3f m\n",
              n, faults, operator_calls, attempts, more_than_one, off_target, pct(elapsed, 0.5), pct(elapsed, 0.95),
              pct(error, 0.5), pct(error, 0.95));
  EXPECT_EQ(faults, 0);
  EXPECT_EQ(operator_calls, 0);
  ASSERT_NO_FATAL_FAILURE(loop.stop_all());
  // The kept drift map: whole, and with the placements of the resets in it.
  const std::string kept = testing::read_file(state_dir + "/drift_map.txt");
  EXPECT_EQ(kept.rfind("airhockey-drift-map 1 ", 0), 0u) << kept.substr(0, 200);
  int cells = 0;
  for (std::size_t pos = kept.find("\ncell "); pos != std::string::npos; pos = kept.find("\ncell ", pos + 1)) ++cells;
  std::printf("drift map kept across the restart: %d cells\n", cells);
  EXPECT_GE(cells, std::min(n, 5));
  EXPECT_FALSE(std::filesystem::exists(state_dir + "/drift_map.txt.tmp"));
  std::filesystem::remove_all(loop.dir());
  std::filesystem::remove_all(state_dir);
}

}  // namespace
}  // namespace airhockey
