// airhockey record / replay. A set (simulator in real time with its camera at 30 Hz, vision,
// estimator) on one domain; the arm pushes the puck; `airhockey record` takes the camera frames,
// joint states and puck states. Then a fresh vision + estimator pair on another domain gets the
// recorded camera frames and joint states from `airhockey replay`: its puck states agree with
// the recorded ones (matched by the measurement stamp: the frame's exposure), every state within
// 1 mm, during the mallet contact as away from it, compared at the measurement (see below).
// Every process is stopped and /dev/shm is left clean.
#include <gtest/gtest.h>

#include <signal.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <map>
#include <mutex>
#include <set>
#include <sstream>

#include <yaml-cpp/yaml.h>

#include "dds/participant.hpp"
#include "test_env.hpp"

namespace airhockey {
namespace {

using namespace std::chrono_literals;

struct PuckStates {
  std::mutex mutex;
  std::map<std::int64_t, msgs::PuckState> by_measurement;  // last_measurement_ns -> state
};

std::unique_ptr<dds::Participant> make_participant(int domain_id, const std::string& src, const std::string& name) {
  dds::ParticipantOptions opts;
  opts.domain_id = domain_id;
  opts.profiles_file = src + "/configs/dds/profiles.xml";
  opts.service_name = name;
  return std::make_unique<dds::Participant>(opts);
}

// The line of a log that holds `what` (empty if none).
std::string line_with(const std::string& log, const std::string& what) {
  const auto at = log.find(what);
  if (at == std::string::npos) return {};
  const auto begin = log.rfind('\n', at), end = log.find('\n', at);
  return log.substr(begin == std::string::npos ? 0 : begin + 1, end == std::string::npos ? std::string::npos : end - begin - 1);
}

void stop(testing::ProcessLog& p) {
  kill(p.process.pid(), SIGTERM);
  const auto exit = p.process.wait_for(20s);
  ASSERT_TRUE(exit.has_value()) << p.output();
  EXPECT_TRUE(exit->success()) << p.output();
}

TEST(RecordReplay, ReplayedCameraFramesGiveTheRecordedPuckStates) {
  const char* source = std::getenv("AIRHOCKEY_SOURCE_DIR");
  ASSERT_NE(source, nullptr);
  const std::string src(source);
  const auto shm_before = testing::shm_files();
  const std::string dir = testing::make_temp_dir();
  const int domain_a = testing::unique_domain();
  // A second domain of this test's own, reserved like the first (the lock is kept for life).
  const int domain_b = testing::reserve_domain(domain_a).id;
  ASSERT_GE(domain_a, 0);
  ASSERT_GE(domain_b, 0);
  ASSERT_NE(domain_a, domain_b);
  const std::string recording = dir + "/run.db";

  // The simulator's shipped configs with the camera at 30 frames per second (so that on a loaded
  // machine the recorder keeps every frame the vision processed, and the replayed vision every
  // replayed one: the comparison is then of the same measurements), the puck beside the mallet
  // (home (-0.86, 0)), where turning joint 1 pushes it towards +y (as in vision_estimator_test).
  std::filesystem::create_directories(dir + "/sim");
  for (const auto& e : std::filesystem::directory_iterator(src + "/configs/sim"))
    if (e.path().extension() == ".yaml") std::filesystem::copy_file(e.path(), dir + "/sim/" + e.path().filename().string());
  {
    std::string camera = testing::read_file(dir + "/sim/camera.yaml");
    const auto at = camera.find("rate_hz: 120.0");
    ASSERT_NE(at, std::string::npos) << "configs/sim/camera.yaml changed: rate_hz";
    camera.replace(at, 14, "rate_hz: 30.0");
    std::ofstream(dir + "/sim/camera.yaml") << camera;
  }
  {
    std::istringstream in(testing::read_file(src + "/configs/sim/service.yaml"));
    std::string line, yaml;
    while (std::getline(in, line))
      if (line.rfind("config_dir:", 0) != 0 && line.rfind("constraints_file:", 0) != 0 &&
          line.rfind("initial_puck:", 0) != 0)
        yaml += line + "\n";
    yaml += "config_dir: " + dir + "/sim\n";
    yaml += "constraints_file: " + src + "/configs/atacom/airhockey_constraints.yaml\n";
    yaml += "initial_puck: [-0.86, 0.14]\n";
    std::ofstream(dir + "/service.yaml") << yaml;
  }

  // --- The recorded run (domain A).
  PuckStates recorded;
  std::atomic<std::int64_t> joint_stamp{-1};
  std::int64_t push_start_ns = 0, push_end_ns = 0;  // joint-state stamps: the mallet moves in between
  {
    auto participant = make_participant(domain_a, src, "record_replay_test");
    auto puck_reader = participant->create_reader(dds::topics::kPuckState, [&](const msgs::PuckState& m) {
      std::lock_guard<std::mutex> lock(recorded.mutex);
      recorded.by_measurement[m.last_measurement_ns()] = m;
    });
    auto joint_reader = participant->create_reader(dds::topics::kJointState,
                                                   [&](const msgs::JointState& m) { joint_stamp = m.header().stamp_ns(); });
    auto command_writer = participant->create_writer(dds::topics::kJointVelocityCommand);
    const std::string a = std::to_string(domain_a);
    auto sim = testing::start_logged(
        {testing::bin("airhockey-simulator"), "--config", dir + "/service.yaml", "--domain", a}, dir, "simulator_a");
    auto vision = testing::start_logged(
        {testing::bin("airhockey-vision"), "--config", src + "/configs/vision/vision.yaml", "--domain", a}, dir, "vision_a");
    auto estimator = testing::start_logged(
        {testing::bin("airhockey-estimator"), "--config", src + "/configs/estimator/estimator.yaml", "--domain", a}, dir,
        "estimator_a");
    ASSERT_TRUE(vision.wait_for_output("table pose from", 30s)) << vision.output() << sim.output();
    auto recorder = testing::start_logged({testing::bin("airhockey-record"), "--out", recording, "--domain", a, "--topics",
                                           "camera_frame,joint_state,puck_state", "--duration-s", "8"},
                                          dir, "record");
    ASSERT_TRUE(recorder.wait_for_output("first samples after", 20s)) << recorder.output();
    std::this_thread::sleep_for(1500ms);
    {
      std::lock_guard<std::mutex> lock(recorded.mutex);
      recorded.by_measurement.clear();  // from the recorder's start on
    }
    // The push: joint 1 at 0.6 rad/s for 0.5 s, then held (the puck slides off towards +y).
    msgs::JointVelocityCommand cmd;
    cmd.period_s(0.02);
    push_start_ns = joint_stamp.load();
    for (int k = 0; k < 60; ++k) {
      if (k == 25) push_end_ns = joint_stamp.load();
      cmd.header().stamp_ns(joint_stamp.load());
      cmd.step(static_cast<std::uint32_t>(k));
      cmd.velocity_rad_s()[0] = k < 25 ? 0.6 : 0.0;
      command_writer->write(cmd);
      std::this_thread::sleep_for(20ms);
    }
    const auto rec_exit = recorder.process.wait_for(30s);
    ASSERT_TRUE(rec_exit.has_value()) << recorder.output();
    EXPECT_TRUE(rec_exit->success()) << recorder.output();
    const std::string out = recorder.output();
    std::cout << out.substr(out.find("RESULT")) << std::flush;
    EXPECT_GT(testing::result_value(out, "vision/camera_frame"), 140.0);  // 30 per second, >= 5 s of the 8
    EXPECT_GT(testing::result_value(out, "robot/joint_state"), 4000.0);
    EXPECT_GT(testing::result_value(out, "estimation/puck_state"), 140.0);
    EXPECT_EQ(testing::result_value(out, "serialize_failures"), 0.0);
    EXPECT_EQ(testing::result_value(out, "rejected"), 0.0);
    for (auto* p : {&estimator, &vision, &sim}) stop(*p);
    std::printf("recorded run's vision: %s\n", line_with(vision.output(), "table pose from").c_str());
  }
  std::map<std::int64_t, msgs::PuckState> original;
  {
    std::lock_guard<std::mutex> lock(recorded.mutex);
    original = recorded.by_measurement;
  }
  double top_speed = 0;
  for (const auto& [t, s] : original) top_speed = std::max(top_speed, std::hypot(s.puck().vx_m_s(), s.puck().vy_m_s()));
  EXPECT_GT(top_speed, 0.2) << "the puck must move, or agreement proves little";

  // --- The replay into a fresh vision + estimator (domain B).
  PuckStates replayed;
  std::set<std::int64_t> replay_detections;  // the frames the replay's vision detected the puck in (stamps)
  std::string vision_b_output;
  {
    auto participant = make_participant(domain_b, src, "record_replay_test");
    auto puck_reader = participant->create_reader(dds::topics::kPuckState, [&](const msgs::PuckState& m) {
      std::lock_guard<std::mutex> lock(replayed.mutex);
      replayed.by_measurement[m.last_measurement_ns()] = m;
    });
    auto detection_reader = participant->create_reader(dds::topics::kPuckDetection, [&](const msgs::PuckDetection& m) {
      std::lock_guard<std::mutex> lock(replayed.mutex);
      if (m.detected()) replay_detections.insert(m.header().stamp_ns());
    });
    const std::string b = std::to_string(domain_b);
    auto vision = testing::start_logged(
        {testing::bin("airhockey-vision"), "--config", src + "/configs/vision/vision.yaml", "--domain", b}, dir, "vision_b");
    auto estimator = testing::start_logged(
        {testing::bin("airhockey-estimator"), "--config", src + "/configs/estimator/estimator.yaml", "--domain", b}, dir,
        "estimator_b");
    // The estimator hears the fresh vision before the replay starts (a late match loses the first
    // second of detections, and with it the push, on a loaded machine).
    ASSERT_TRUE(estimator.wait_for_output("puck detections: 1 writers matched", 30s)) << estimator.output() << vision.output();
    auto player = testing::start_logged({testing::bin("airhockey-replay"), recording, "--domain", b, "--topics",
                                         "camera_frame,joint_state", "--wait-readers-s", "30"},
                                        dir, "replay");
    const auto play_exit = player.process.wait_for(60s);
    ASSERT_TRUE(play_exit.has_value()) << player.output();
    EXPECT_TRUE(play_exit->success()) << player.output();
    const std::string out = player.output();
    std::cout << out.substr(out.find("RESULT")) << std::flush;
    EXPECT_EQ(testing::result_value(out, "failed"), 0.0);
    EXPECT_GT(testing::result_value(out, "vision/camera_frame"), 140.0);
    std::this_thread::sleep_for(500ms);
    for (auto* p : {&estimator, &vision}) stop(*p);
    vision_b_output = vision.output();
    std::printf("replay's vision: %s\n%s\n", line_with(vision_b_output, "table pose from").c_str(),
                line_with(vision_b_output, "final:").c_str());
  }

  // The replayed puck states against the recorded ones, by measurement stamp, from 0.5 s after
  // the first common one (the fresh filter starts from its first detection).
  std::map<std::int64_t, msgs::PuckState> again;
  std::set<std::int64_t> detected_again;
  {
    std::lock_guard<std::mutex> lock(replayed.mutex);
    again = replayed.by_measurement;
    detected_again = replay_detections;
  }
  std::int64_t first_common = -1;
  for (const auto& [t, s] : again)
    if (original.count(t)) {
      first_common = t;
      break;
    }
  ASSERT_GE(first_common, 0) << original.size() << " recorded and " << again.size() << " replayed puck states share no stamp";
  // Each state is published predicted to the estimator's present: the newest joint stamp when its
  // detection was processed (estimator_main.cpp), which depends on when joint states and
  // detections arrived in each run (a puck at 0.7 m/s moves 0.7 mm in a millisecond of it). The
  // estimate is the filter's at the measurement: both runs' states are compared there, each taken
  // back to its measurement stamp with its own velocity (the filter's constant-velocity
  // prediction over the few to some tens of milliseconds in between). The published positions'
  // difference is printed beside; what is bounded of the published states is their agreement at
  // one time: the replayed state predicted to the recorded one's present with its own velocity
  // (so that the velocity estimates are compared too). The mallet contact (push start to 0.6 s
  // after it ended: the filter restarts its track from the mallet's state at the detection's
  // stamp) is reported on its own and held to the same bounds.
  // A recorded state without a replayed one is either a frame the replay's vision never detected
  // (skipped, processing behind under load, or its detection not seen by this test's best-effort
  // reader): printed and counted; or a frame it detected whose state did not come: a disagreement,
  // of which there must be none.
  const std::int64_t contact_from = push_start_ns, contact_to = push_end_ns + 600'000'000;
  // The puck centre's rim limits of the estimator's filter (configs/estimator/estimator.yaml): a
  // state predicted from its measurement to its present across a rim impact (the filter reflects
  // it there) cannot be taken back to the measurement along its velocity; such a state is one whose
  // straight-line way back leaves the table, or whose run's velocity points the other way from the
  // other run's (one bounced within its prediction, the other not). Counted and printed, not
  // compared; a few per push at most.
  const YAML::Node table = YAML::LoadFile(src + "/configs/estimator/estimator.yaml")["world_state"]["filter"]["table"];
  const double x_limit = table["half_length"].as<double>() - table["puck_radius"].as<double>();
  const double y_limit = table["half_width"].as<double>() - table["puck_radius"].as<double>();
  auto at_measurement = [](const msgs::PuckState& m) {
    const double dt = 1e-9 * static_cast<double>(m.header().stamp_ns() - m.last_measurement_ns());
    return std::pair<double, double>{m.puck().x_m() - m.puck().vx_m_s() * dt, m.puck().y_m() - m.puck().vy_m_s() * dt};
  };
  struct Figures {
    std::size_t compared = 0, expected = 0;
    double largest_m = 0, sum_sq = 0, largest_published_m = 0, largest_aligned_m = 0, largest_dv_m_s = 0;
    std::size_t not_detected = 0, detected_without_state = 0, across_rim = 0;
    std::size_t compared_or_across = 0;
    long long present_shift_ns = 0;
    std::vector<double> d;
  } free_puck, contact;
  for (const auto& [t, s] : original) {
    if (t < first_common + 500'000'000) continue;
    Figures& f = (t >= contact_from && t <= contact_to) ? contact : free_puck;
    ++f.expected;
    const auto it = again.find(t);
    if (it == again.end()) {
      ++(detected_again.count(t) ? f.detected_without_state : f.not_detected);
      continue;
    }
    const auto [xa, ya] = at_measurement(s);
    const auto [xb, yb] = at_measurement(it->second);
    const auto off_table = [&](double x, double y) { return std::abs(x) > x_limit || std::abs(y) > y_limit; };
    const auto& r = it->second.puck();
    if (off_table(xa, ya) || off_table(xb, yb) || s.puck().vx_m_s() * r.vx_m_s() < -1e-4 ||
        s.puck().vy_m_s() * r.vy_m_s() < -1e-4) {
      ++f.across_rim;
      continue;
    }
    const double d = std::hypot(xb - xa, yb - ya);
    f.largest_m = std::max(f.largest_m, d);
    f.sum_sq += d * d;
    f.d.push_back(d);
    f.largest_published_m = std::max(
        f.largest_published_m, std::hypot(it->second.puck().x_m() - s.puck().x_m(), it->second.puck().y_m() - s.puck().y_m()));
    f.present_shift_ns = std::max(f.present_shift_ns, std::llabs(it->second.header().stamp_ns() - s.header().stamp_ns()));
    const auto& b = it->second;
    const double shift_s = 1e-9 * static_cast<double>(s.header().stamp_ns() - b.header().stamp_ns());
    f.largest_aligned_m = std::max(f.largest_aligned_m, std::hypot(b.puck().x_m() + b.puck().vx_m_s() * shift_s - s.puck().x_m(),
                                                                   b.puck().y_m() + b.puck().vy_m_s() * shift_s - s.puck().y_m()));
    f.largest_dv_m_s = std::max(f.largest_dv_m_s,
                                std::hypot(b.puck().vx_m_s() - s.puck().vx_m_s(), b.puck().vy_m_s() - s.puck().vy_m_s()));
    ++f.compared;
  }
  // A state not compared for a rim impact counts as compared for the share matched.
  for (Figures* f : {&free_puck, &contact}) f->compared_or_across = f->compared + f->across_rim;
  auto print = [](const char* what, Figures& f) {
    std::sort(f.d.begin(), f.d.end());
    std::printf("%s: %zu of %zu recorded puck states compared; at the measurement RMS %.4f mm, p50 %.4f mm, "
                "largest %.4f mm (bound 1 mm); as published (presents up to %.1f ms apart) largest %.4f mm, "
                "at one present largest %.4f mm (bound 1 mm); velocity largest difference %.4f m/s; not compared: "
                "%zu frames the replay's vision did not detect, %zu detected without a state, %zu predicted across a rim impact\n",
                what, f.compared, f.expected,
                f.compared ? 1e3 * std::sqrt(f.sum_sq / static_cast<double>(f.compared)) : 0.0,
                f.d.empty() ? 0.0 : 1e3 * f.d[f.d.size() / 2], 1e3 * f.largest_m,
                1e-6 * static_cast<double>(f.present_shift_ns), 1e3 * f.largest_published_m, 1e3 * f.largest_aligned_m,
                f.largest_dv_m_s, f.not_detected, f.detected_without_state, f.across_rim);
  };
  std::printf("puck states: %zu recorded (top speed %.2f m/s), %zu replayed\n", original.size(), top_speed, again.size());
  print("at rest and sliding free", free_puck);
  print("mallet contact", contact);
  EXPECT_GE(free_puck.compared_or_across, free_puck.expected * 9 / 10) << "the replayed frames reached the fresh vision";
  EXPECT_GT(free_puck.compared, 40u);
  EXPECT_GE(contact.compared_or_across, contact.expected * 9 / 10) << "the replayed frames of the contact reached the fresh vision";
  EXPECT_GT(contact.compared, 5u);
  // Every replayed state within 1 mm of the recorded one.
  EXPECT_LE(free_puck.largest_m, 1e-3);
  EXPECT_LE(contact.largest_m, 1e-3);
  // The published states agree at one present, and every frame the replay's vision detected gave
  // its state.
  EXPECT_LE(free_puck.largest_aligned_m, 1e-3);
  EXPECT_LE(contact.largest_aligned_m, 1e-3);
  EXPECT_EQ(free_puck.detected_without_state, 0u);
  EXPECT_EQ(contact.detected_without_state, 0u);
  EXPECT_LE(free_puck.across_rim + contact.across_rim, 4u) << "one rim impact after the push, a state or two on either side";

  EXPECT_TRUE(testing::shm_files_left(shm_before, domain_a).empty());
  EXPECT_TRUE(testing::shm_files_left(shm_before, domain_b).empty());
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace airhockey
