// Another vendor on the wire. A running set (health monitor, simulator in real time with
// its camera, vision, estimator, safety) on a test domain, and airhockey-cyclone-probe, a Cyclone
// DDS program whose types idlc generated from our idl/, as another vendor's tool would be:
//  - it discovers every endpoint the services declare in their heartbeats, with the type names
//    and QoS classes of docs/interop.md, and Cyclone logs no invalid discovery data;
//  - it reads every topic that has a writer: joint states at >= 99 % of those published over 5 s,
//    world states, heartbeats, the episode control this test sends, camera frames;
//  - it plays the learner: its agent actions are matched by the safety service, which maps them
//    (safety status: mode EPISODE, fallback NONE, at the action's step) and commands the robot
//    with them; no action counted unknown, malformed or out of order.
// The set starts as shipped (AIRHOCKEY_DDS_TYPE_INFORMATION unset: no XTypes type information in
// discovery, the default since 2026-12-25): another vendor needs no switch.
// Every process is stopped and /dev/shm is left clean.
#include <gtest/gtest.h>

#include <signal.h>

#include <cstdlib>
#include <map>
#include <mutex>
#include <thread>

#include "dds/participant.hpp"
#include "launcher/shm_cleanup.hpp"
#include "test_env.hpp"

namespace airhockey {
namespace {

using namespace std::chrono_literals;

constexpr std::uint64_t kEpisodeId = 4242;
constexpr int kActions = 100;

TEST(CycloneInterop, CycloneDiscoversEveryEndpointReadsEveryTopicAndCommandsThroughSafety) {
  const char* source = std::getenv("AIRHOCKEY_SOURCE_DIR");
  ASSERT_NE(source, nullptr);
  const std::string src(source);
  const auto shm_before = testing::shm_files();
  const std::string dir = testing::make_temp_dir();
  const int domain_id = testing::unique_domain();
  ASSERT_GE(domain_id, 0);
  const std::string domain = std::to_string(domain_id);

  // A default start (docs/interop.md): nothing inherited may switch the type information on, for
  // this process or the services it starts.
  ASSERT_EQ(unsetenv("AIRHOCKEY_DDS_TYPE_INFORMATION"), 0);

  // This test's own participant: the services' heartbeats, and the coordinator's episode control.
  std::mutex mutex;
  std::map<std::string, msgs::Heartbeat> heartbeats;  // by service
  dds::ParticipantOptions opts;
  opts.domain_id = domain_id;
  opts.profiles_file = src + "/configs/dds/profiles.xml";
  opts.service_name = "cyclone_interop_test";
  auto participant = std::make_unique<dds::Participant>(opts);
  auto heartbeat_reader = participant->create_reader(dds::topics::kHeartbeat, [&](const msgs::Heartbeat& m) {
    std::lock_guard<std::mutex> lock(mutex);
    heartbeats[m.service().to_string()] = m;
  });
  auto control_writer = participant->create_writer(dds::topics::kEpisodeControl);

  const std::vector<std::string> services = {"health", "simulator", "vision", "estimator", "safety"};
  const std::map<std::string, std::pair<std::string, std::string>> executables = {
      {"health", {"airhockey-health", src + "/configs/health.yaml"}},
      {"simulator", {"airhockey-simulator", src + "/configs/sim/service.yaml"}},
      {"vision", {"airhockey-vision", src + "/configs/vision/vision.yaml"}},
      {"estimator", {"airhockey-estimator", src + "/configs/estimator/estimator.yaml"}},
      {"safety", {"airhockey-safety", src + "/configs/safety/safety.yaml"}},
  };
  std::vector<testing::ProcessLog> procs;
  for (const auto& s : services) {
    const auto& [exe, config] = executables.at(s);
    procs.push_back(testing::start_logged({testing::bin(exe), "--config", config, "--domain", domain}, dir, s));
  }
  auto all_logs = [&] {
    std::string out;
    for (std::size_t i = 0; i < procs.size(); ++i) out += "--- " + services[i] + ":\n" + procs[i].output();
    return out;
  };

  // Every service running (its heartbeat says so).
  const auto deadline = std::chrono::steady_clock::now() + 60s;
  bool all_running = false;
  while (!all_running && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(100ms);
    std::lock_guard<std::mutex> lock(mutex);
    all_running = true;
    for (const auto& s : services)
      if (!heartbeats.count(s) || heartbeats.at(s).state() != msgs::SERVICE_RUNNING) all_running = false;
  }
  ASSERT_TRUE(all_running) << all_logs();
  ASSERT_TRUE(procs[2].wait_for_output("table pose from", 30s)) << procs[2].output();

  std::string service_list;
  for (const auto& s : services) service_list += (service_list.empty() ? "" : ",") + s;
  auto probe = testing::start_logged({testing::bin("airhockey-cyclone-probe"), "--domain", domain, "--services",
                                      service_list, "--rate-window-s", "5", "--actions", std::to_string(kActions)},
                                     dir, "cyclone_probe");
  ASSERT_TRUE(probe.wait_for_output("WAITING_EPISODE", 90s)) << probe.output();

  // The coordinator's START, once every reader of the episode control is matched: the services'
  // (as their heartbeats declare them) and the Cyclone probe's.
  std::size_t control_readers = 1;
  {
    std::lock_guard<std::mutex> lock(mutex);
    for (const auto& [name, hb] : heartbeats)
      for (const auto& t : hb.topics())
        if (t.topic() == dds::topics::kEpisodeControl.name && !t.is_writer()) ++control_readers;
  }
  ASSERT_TRUE(control_writer->wait_for_readers(control_readers, 20s))
      << control_writer->matched_readers() << " of " << control_readers << " episode control readers matched\n"
      << probe.output();
  msgs::EpisodeControl start;
  start.header().stamp_ns(0);
  start.episode_id(kEpisodeId);
  start.command(msgs::EPISODE_START);
  start.kind(msgs::EPISODE_EVAL);
  start.horizon_steps(500);
  start.puck_start_x_m(-0.5);
  start.puck_start_y_m(0.0);
  start.termination(msgs::TERMINATION_NONE);
  ASSERT_TRUE(control_writer->write(start));

  const auto probe_exit = probe.process.wait_for(90s);
  ASSERT_TRUE(probe_exit.has_value()) << probe.output();
  EXPECT_TRUE(probe_exit->success()) << probe.output();
  const std::string out = probe.output();
  std::cout << out << std::flush;

  // The episode ends; the set stops. First the exited probe's reader leaves the match (Cyclone
  // announces its participant's end), so that the acknowledgments awaited are the services'.
  const auto unmatched_deadline = std::chrono::steady_clock::now() + 15s;
  while (control_writer->matched_readers() > control_readers - 1 &&
         std::chrono::steady_clock::now() < unmatched_deadline)
    std::this_thread::sleep_for(50ms);
  EXPECT_EQ(control_writer->matched_readers(), control_readers - 1) << "the exited probe's reader is still matched";
  msgs::EpisodeControl stop = start;
  stop.command(msgs::EPISODE_STOP);
  stop.termination(msgs::TERMINATION_HORIZON);
  EXPECT_TRUE(control_writer->write(stop));
  EXPECT_TRUE(control_writer->wait_for_acknowledgments(5s));

  // Discovery: every declared endpoint, with our type names and QoS classes; nothing rejected.
  const double declared = testing::result_value(out, "endpoints_declared");
  EXPECT_EQ(testing::result_value(out, "services_seen"), static_cast<double>(services.size())) << out;
  EXPECT_GE(declared, 20.0) << "the set's services declare their endpoints in the heartbeats";
  EXPECT_EQ(testing::result_value(out, "endpoints_discovered"), declared);
  EXPECT_EQ(testing::result_value(out, "endpoints_missing"), 0.0);
  EXPECT_EQ(testing::result_value(out, "type_mismatches"), 0.0);
  EXPECT_EQ(testing::result_value(out, "qos_mismatches"), 0.0);
  EXPECT_EQ(testing::result_value(out, "unknown_topics"), 0.0);
  for (const char* cyclone_complaint : {"TYPE_INFORMATION", "invalid parameter list", "BuiltinTopicData"})
    EXPECT_EQ(out.find(cyclone_complaint), std::string::npos) << "Cyclone logged: " << cyclone_complaint;

  // Reading: the 1 kHz stream nearly whole, the other streams there.
  EXPECT_GE(testing::result_value(out, "joint_states"), 4000.0) << "5 s of a 1 kHz stream";
  EXPECT_GE(testing::result_value(out, "joint_state_fraction"), 0.99);
  const double rate = testing::result_value(out, "joint_state_rate_hz");  // by the simulator's stamps
  EXPECT_GT(rate, 900.0);
  EXPECT_LT(rate, 1100.0);
  EXPECT_GE(testing::result_value(out, "world_states"), 100.0) << "5 s of a 50 Hz stream";
  EXPECT_GE(testing::result_value(out, "heartbeats"), 10.0) << "5 services, 1 Hz, 5 s";
  EXPECT_GE(testing::result_value(out, "camera_frame_writers"), 1.0);
  EXPECT_GE(testing::result_value(out, "camera_frames"), 1.0);
  const double written_topics = testing::result_value(out, "topics_with_writers");
  EXPECT_GE(written_topics, 9.0) << "joint states, commands, ground truth, frames, detections, puck and world "
                                    "states, safety status, episode control, PA10 state, heartbeats";
  EXPECT_EQ(testing::result_value(out, "topics_read"), written_topics);
  EXPECT_EQ(testing::result_value(out, "invalid"), 0.0);

  // Episode control and the learner's part: the safety service maps Cyclone's actions.
  EXPECT_GE(testing::result_value(out, "episode_controls"), 1.0);
  EXPECT_EQ(testing::result_value(out, "episode_id"), static_cast<double>(kEpisodeId));
  EXPECT_GE(testing::result_value(out, "action_writer_matched"), 1.0) << "the safety service's action reader";
  EXPECT_EQ(testing::result_value(out, "actions_sent"), static_cast<double>(kActions));
  EXPECT_EQ(testing::result_value(out, "write_failures"), 0.0);
  // Every action: the probe paces them on the joint clock, one per period, reliably written; a
  // lost or replaced one is a defect of the wire, not load.
  // (late_action: periods the safety service ran without an action in time, printed so that a
  // failure tells a late delivery from a lost one: 99 of 100 once, beside a heavy build.)
  EXPECT_EQ(testing::result_value(out, "actions_accepted"), static_cast<double>(kActions))
      << "late_action=" << testing::result_value(out, "late_action");
  EXPECT_EQ(testing::result_value(out, "commands_for_actions"), static_cast<double>(kActions));
  EXPECT_EQ(testing::result_value(out, "guards_seen"), 1.0);
  EXPECT_EQ(testing::result_value(out, "unknown_episode"), 0.0);
  EXPECT_EQ(testing::result_value(out, "malformed_action"), 0.0);
  EXPECT_EQ(testing::result_value(out, "out_of_order"), 0.0);

  // The safety service's own account: Cyclone's actions arrived valid (its 1 Hz heartbeat may
  // predate the last ones: wait for one that counts them all).
  const auto safety_counts_all = [&] {
    std::lock_guard<std::mutex> lock(mutex);
    if (!heartbeats.count("safety")) return false;
    for (const auto& t : heartbeats.at("safety").topics())
      if (t.topic() == dds::topics::kAgentAction.name && !t.is_writer() && t.messages() >= kActions) return true;
    return false;
  };
  for (int i = 0; i < 40 && !safety_counts_all(); ++i) std::this_thread::sleep_for(100ms);
  {
    std::lock_guard<std::mutex> lock(mutex);
    ASSERT_TRUE(heartbeats.count("safety"));
    bool found = false;
    for (const auto& t : heartbeats.at("safety").topics()) {
      if (t.topic() != dds::topics::kAgentAction.name || t.is_writer()) continue;
      found = true;
      EXPECT_EQ(t.messages(), static_cast<std::uint64_t>(kActions));
      EXPECT_EQ(t.rejected(), 0u);
    }
    EXPECT_TRUE(found) << "the safety heartbeat lists its action reader";
  }

  heartbeat_reader.reset();
  control_writer.reset();
  participant.reset();
  for (auto& p : procs) {
    const auto status = p.process.stop(10s);
    (void)status;
  }
  launcher::remove_lockless_ports(domain_id);
  const std::set<std::string> left = testing::shm_files_left(shm_before);
  std::string names;
  for (const auto& f : left) names += f + " ";
  EXPECT_TRUE(left.empty()) << "left in /dev/shm: " << names;
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace airhockey
