// Simulator, vision and estimator as separate processes over DDS (airhockey-simulator in real
// time with the nominal profile, airhockey-vision finding the table pose from the markers at
// start, airhockey-estimator), observed by this test's own participant: the world state arrives
// at the control rate (stamps 20 ms apart on the simulator's clock, about 50 per wall second),
// its puck position matches the simulator's ground truth at the same stamp within 3 mm with the
// puck at rest, its mallet position matches within 1 mm, its flags say fresh, and the
// observation carries the same numbers. Then the test turns joint 1 so that the mallet pushes the
// puck across the table into the rim: while the puck slides free (and bounces off the rim) the
// world-state puck follows the moving ground truth within 3 mm RMS and 10 mm at most; while the
// mallet pushes it and for 60 ms after (the filter restarts the track at each hit with the
// mallet impact model, the mallet from forward kinematics) within 25 mm. Every world state names
// the newest detection in its puck (puck_measurement_ns, at most puck_stale_s old when fresh). The
// pipeline's latency, stage by stage (health::PipelineLatency, as `airhockey latency` measures it),
// is printed. Every process is stopped and /dev/shm is left clean.
#include <gtest/gtest.h>

#include <signal.h>

#include <algorithm>
#include <atomic>
#include <fstream>
#include <map>
#include <mutex>
#include <sstream>

#include <opencv2/videoio.hpp>

#include "camera_model/camera_model.hpp"
#include "health/pipeline_latency.hpp"
#include "launcher/shm_cleanup.hpp"
#include "dds/participant.hpp"
#include "runtime/time.hpp"
#include "test_env.hpp"

namespace airhockey {
namespace {

using namespace std::chrono_literals;

constexpr double kPuckBoundM = 0.003;    // world-state puck vs ground truth
constexpr double kMalletBoundM = 0.001;  // forward kinematics vs the simulator's mallet
constexpr double kMovingRmsM = 0.003;    // moving puck, sliding free: RMS
constexpr double kMovingMaxM = 0.010;    // and the largest error (rim bounces included)
constexpr double kPushMaxM = 0.025;      // while the mallet pushes and 60 ms after

// The /dev/shm files a process has mapped or open. Other engineers' processes may run beside
// this test, so "left behind" means: held by one of this test's processes while they ran, and
// still there after all of them stopped.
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
  std::vector<msgs::WorldState> world;
  std::vector<std::int64_t> world_wall;
  std::map<std::int64_t, msgs::GroundTruth> truth;       // by stamp
  health::PipelineLatency latency;
  std::atomic<std::int64_t> joint_stamp{-1};
};

TEST(VisionEstimator, WorldStateAtTheControlRateMatchesTheGroundTruth) {
  const char* source = std::getenv("AIRHOCKEY_SOURCE_DIR");
  ASSERT_NE(source, nullptr);
  const std::string src(source);
  const std::string dir = testing::make_temp_dir();
  const int domain_id = testing::unique_domain();
  const std::string domain = std::to_string(domain_id);

  // The simulator's shipped service.yaml with absolute config_dir and constraints_file, and the
  // puck off-centre.
  // Beside the mallet (home: (-0.86, 0)), where turning joint 1 pushes it towards +y.
  const double puck_x = -0.86, puck_y = 0.14;
  {
    std::istringstream in(testing::read_file(src + "/configs/sim/service.yaml"));
    std::string line, yaml;
    while (std::getline(in, line))
      if (line.rfind("config_dir:", 0) != 0 && line.rfind("constraints_file:", 0) != 0 &&
          line.rfind("initial_puck:", 0) != 0)
        yaml += line + "\n";
    yaml += "config_dir: " + src + "/configs/sim\n";
    yaml += "constraints_file: " + src + "/configs/atacom/airhockey_constraints.yaml\n";
    yaml += "initial_puck: [" + std::to_string(puck_x) + ", " + std::to_string(puck_y) + "]\n";
    std::ofstream(dir + "/service.yaml") << yaml;
  }

  // This test's participant: world states, ground truth, camera frames, puck states.
  Received rx;
  dds::ParticipantOptions opts;
  opts.domain_id = domain_id;
  opts.profiles_file = src + "/configs/dds/profiles.xml";
  opts.service_name = "vision_estimator_test";
  auto participant = std::make_unique<dds::Participant>(opts);
  auto world_reader = participant->create_reader(dds::topics::kWorldState, [&](const msgs::WorldState& m) {
    std::lock_guard<std::mutex> lock(rx.mutex);
    const std::int64_t now = runtime::monotonic_ns();
    rx.world.push_back(m);
    rx.world_wall.push_back(now);
    rx.latency.on_world_state(m.header().stamp_ns(), m.puck_measurement_ns(), now);
  });
  auto truth_reader = participant->create_reader(dds::topics::kGroundTruth, [&](const msgs::GroundTruth& m) {
    std::lock_guard<std::mutex> lock(rx.mutex);
    rx.truth[m.header().stamp_ns()] = m;
  });
  auto frame_reader = participant->create_reader(dds::topics::kCameraFrame, [&](const msgs::CameraFrame& m) {
    const std::int64_t now = runtime::monotonic_ns();
    std::lock_guard<std::mutex> lock(rx.mutex);
    rx.latency.on_frame(m.header().stamp_ns(), m.exposure_start_ns() + m.exposure_duration_ns(), now);
  });
  auto joint_reader = participant->create_reader(dds::topics::kJointState, [&](const msgs::JointState& m) {
    const std::int64_t now = runtime::monotonic_ns();
    rx.joint_stamp = m.header().stamp_ns();
    std::lock_guard<std::mutex> lock(rx.mutex);
    rx.latency.on_joint_state(m.header().stamp_ns(), now);
  });
  auto detection_reader = participant->create_reader(dds::topics::kPuckDetection, [&](const msgs::PuckDetection& m) {
    const std::int64_t now = runtime::monotonic_ns();
    if (!m.detected()) return;
    std::lock_guard<std::mutex> lock(rx.mutex);
    rx.latency.on_detection(m.header().stamp_ns(), m.processing_ns(), now);
  });
  auto command_writer = participant->create_writer(dds::topics::kJointVelocityCommand);
  auto puck_reader = participant->create_reader(dds::topics::kPuckState, [&](const msgs::PuckState& m) {
    const std::int64_t now = runtime::monotonic_ns();
    std::lock_guard<std::mutex> lock(rx.mutex);
    rx.latency.on_puck_state(m.last_measurement_ns(), now);
  });

  auto sim = testing::start_logged(
      {testing::bin("airhockey-simulator"), "--config", dir + "/service.yaml", "--domain", domain}, dir, "simulator");
  auto vision = testing::start_logged(
      {testing::bin("airhockey-vision"), "--config", src + "/configs/vision/vision.yaml", "--domain", domain}, dir,
      "vision");
  auto estimator = testing::start_logged(
      {testing::bin("airhockey-estimator"), "--config", src + "/configs/estimator/estimator.yaml", "--domain", domain},
      dir, "estimator");
  ASSERT_TRUE(sim.wait_for_output("simulator: profile", 30s)) << sim.output();
  ASSERT_TRUE(vision.wait_for_output("table pose from", 30s)) << vision.output();

  // Warm-up, then 5 s of observation.
  std::this_thread::sleep_for(2s);
  {
    std::lock_guard<std::mutex> lock(rx.mutex);
    rx.world.clear();
    rx.world_wall.clear();
  }
  const std::int64_t wall0 = runtime::monotonic_ns();
  std::this_thread::sleep_for(5s);
  const double wall_s = static_cast<double>(runtime::monotonic_ns() - wall0) * 1e-9;

  std::vector<msgs::WorldState> world, moving;
  std::string latency_table;
  std::size_t world_timed = 0;
  std::map<std::int64_t, msgs::GroundTruth> truth;
  {
    std::lock_guard<std::mutex> lock(rx.mutex);
    world = rx.world;
    rx.world.clear();
  }
  // The push: joint 1 at 0.6 rad/s for 0.5 s (the mallet sweeps ~0.2 m towards +y), then held.
  {
    msgs::JointVelocityCommand cmd;
    cmd.period_s(0.02);
    for (int k = 0; k < 100; ++k) {
      cmd.header().stamp_ns(rx.joint_stamp.load());
      cmd.step(static_cast<std::uint32_t>(k));
      cmd.velocity_rad_s()[0] = k < 25 ? 0.6 : 0.0;
      command_writer->write(cmd);
      std::this_thread::sleep_for(20ms);
    }
  }
  {
    std::lock_guard<std::mutex> lock(rx.mutex);
    moving = rx.world;
    truth = rx.truth;
    latency_table = rx.latency.format();
    world_timed = rx.latency.summary(health::PipelineLatency::kExposureToWorldState).count;
  }

  // What this test's processes hold in /dev/shm.
  std::set<std::string> held = shm_held_by("self");
  for (auto* p : {&estimator, &vision, &sim})
    for (const auto& f : shm_held_by(std::to_string(p->process.pid()))) held.insert(f);
  EXPECT_FALSE(held.empty()) << "the processes talk through shared memory";

  // Stop everything (the estimator and vision first: they follow the simulator's data).
  for (auto* p : {&estimator, &vision, &sim}) {
    kill(p->process.pid(), SIGTERM);
    const auto exit = p->process.wait_for(20s);
    ASSERT_TRUE(exit.has_value()) << p->output();
    EXPECT_TRUE(exit->success()) << p->output();
  }
  world_reader.reset();
  joint_reader.reset();
  command_writer.reset();
  truth_reader.reset();
  frame_reader.reset();
  detection_reader.reset();
  puck_reader.reset();
  participant.reset();

  // The control rate: stamps 20 ms apart on the simulator's clock, ~50 per wall second.
  ASSERT_GT(world.size(), 100u) << estimator.output();
  const double rate = static_cast<double>(world.size()) / wall_s;
  std::size_t exact = 0;
  for (std::size_t i = 1; i < world.size(); ++i)
    if (world[i].header().stamp_ns() - world[i - 1].header().stamp_ns() == 20'000'000) ++exact;
  std::printf("world states: %zu in %.2f s (%.1f Hz), %zu of %zu stamp steps exactly 20 ms\n", world.size(), wall_s,
              rate, exact, world.size() - 1);
  EXPECT_GT(rate, 45.0);
  EXPECT_LT(rate, 55.0);
  EXPECT_GE(exact, (world.size() - 1) * 95 / 100);

  // Against the ground truth at the same stamps.
  double max_puck = 0, sum_sq = 0, max_mallet = 0;
  std::size_t matched = 0, fresh = 0, puck_stale = 0, puck_lost = 0, joints_stale = 0;
  for (const auto& w : world) {
    const auto it = truth.find(w.header().stamp_ns());
    if (it == truth.end()) continue;
    ++matched;
    const auto& gt = it->second;
    const double e = std::hypot(w.puck().x_m() - gt.puck().x_m(), w.puck().y_m() - gt.puck().y_m());
    max_puck = std::max(max_puck, e);
    sum_sq += e * e;
    max_mallet = std::max({max_mallet, std::abs(w.mallet_position_m().x() - gt.mallet_position_m().x()),
                           std::abs(w.mallet_position_m().y() - gt.mallet_position_m().y()),
                           std::abs(w.mallet_position_m().z() - gt.mallet_position_m().z())});
    if (!w.puck_stale() && !w.puck_lost() && !w.joints_stale()) {
      ++fresh;
      // A fresh puck holds a detection at most puck_stale_s (0.05 s) old, not from the future.
      EXPECT_LE(w.puck_measurement_ns(), w.header().stamp_ns());
      EXPECT_GE(w.puck_measurement_ns(), w.header().stamp_ns() - 50'000'000);
    }
    puck_stale += w.puck_stale();
    puck_lost += w.puck_lost();
    joints_stale += w.joints_stale();
    EXPECT_EQ(w.observation()[0], w.puck().x_m());
    EXPECT_EQ(w.observation()[1], w.puck().y_m());
    for (std::size_t j = 0; j < 7; ++j) EXPECT_EQ(w.observation()[6 + j], w.position_rad()[j]);
  }
  std::printf("puck vs ground truth over %zu world states: RMS %.3f mm, max %.3f mm (bound %.1f mm); "
              "mallet max %.2e m; %zu fresh (puck stale %zu, lost %zu, joints stale %zu)\n",
              matched, 1e3 * std::sqrt(sum_sq / std::max<std::size_t>(matched, 1)), 1e3 * max_puck, 1e3 * kPuckBoundM,
              max_mallet, fresh, puck_stale, puck_lost, joints_stale);
  EXPECT_GE(matched, world.size() * 9 / 10) << "world states and ground truth share the control ticks";
  EXPECT_LE(max_puck, kPuckBoundM);
  EXPECT_LE(max_mallet, kMalletBoundM);
  // A loaded machine drops camera frames now and then (puck_stale for a tick): most ticks are fresh.
  EXPECT_GE(fresh, matched * 80 / 100);
  EXPECT_NEAR(world.back().puck().x_m(), puck_x, kPuckBoundM) << "at rest where it was put";
  EXPECT_NEAR(world.back().puck().y_m(), puck_y, kPuckBoundM);

  // The moving phase: the world-state puck against the ground truth while it moves, apart from
  // the mallet's push (contact and the 60 ms after it).
  double mov_sq = 0, mov_max = 0, top_speed = 0, push_max = 0;
  std::size_t mov_n = 0, push_n = 0, starved = 0;
  std::int64_t last_contact = -1'000'000'000;
  for (const auto& w : moving) {
    const auto it = truth.find(w.header().stamp_ns());
    if (it == truth.end()) continue;
    const auto& gt = it->second;
    const double gap = std::hypot(gt.puck().x_m() - gt.mallet_position_m().x(), gt.puck().y_m() - gt.mallet_position_m().y());
    if (gap < 0.03165 + 0.04815 + 0.005) last_contact = w.header().stamp_ns();
    const double speed = std::hypot(gt.puck().vx_m_s(), gt.puck().vy_m_s());
    top_speed = std::max(top_speed, speed);
    if (speed < 0.05) continue;
    // A loaded host starves the simulator's camera now and then: judged are the fresh ticks.
    if (w.puck_stale()) {
      ++starved;
      continue;
    }
    const double e = std::hypot(w.puck().x_m() - gt.puck().x_m(), w.puck().y_m() - gt.puck().y_m());
    if (w.header().stamp_ns() - last_contact < 60'000'000) {
      push_max = std::max(push_max, e);
      ++push_n;
      continue;
    }
    mov_sq += e * e;
    mov_max = std::max(mov_max, e);
    ++mov_n;
  }
  const double mov_rms = std::sqrt(mov_sq / std::max<std::size_t>(mov_n, 1));
  std::printf("moving puck (top speed %.2f m/s): sliding free %zu world states, RMS %.3f mm, max %.2f mm (bounds "
              "%.1f / %.1f mm); pushed by the mallet %zu, max %.1f mm; %zu stale ticks left out\n",
              top_speed, mov_n, 1e3 * mov_rms, 1e3 * mov_max, 1e3 * kMovingRmsM, 1e3 * kMovingMaxM, push_n,
              1e3 * push_max, starved);
  EXPECT_GT(top_speed, 0.3) << "the mallet pushed the puck";
  EXPECT_GE(mov_n, 25u);
  EXPECT_LE(mov_rms, kMovingRmsM);
  EXPECT_LE(mov_max, kMovingMaxM);
  EXPECT_LE(push_max, kPushMaxM);

  std::printf("pipeline latency (this test's participant; the simulator in real time):\n%s", latency_table.c_str());
  EXPECT_GT(world_timed, 100u) << "world states name the detections they hold";

  // The services' own accounts (diagnostics, input counters).
  for (auto* p : {&vision, &estimator}) {
    const std::string out = p->output();
    const auto pos = out.find("final:");
    EXPECT_NE(pos, std::string::npos) << out;
    if (pos != std::string::npos) std::printf("%s", out.substr(pos, out.find('\n', pos) - pos + 1).c_str());
  }

  // A participant that sends to a peer's port just after the peer stopped re-creates that port
  // file with no listener (Fast DDS 2.9); the launcher removes such files after a stop, and so
  // does this test, with the same function. Segments and locked ports must be gone by themselves.
  launcher::remove_lockless_ports(domain_id);
  std::string left;
  for (const auto& f : held)
    if (std::filesystem::exists("/dev/shm/" + f)) left += f + " ";
  EXPECT_TRUE(left.empty()) << "left in /dev/shm: " << left;
  std::filesystem::remove_all(dir);
}

// The cv::VideoCapture source: a video file (MJPG in AVI) of the emulated camera's frames, the
// puck moving at 1.5 m/s, read by airhockey-vision with a calibration file: one detection per
// frame on DDS, in order, matching the rendered positions (the file loops).
TEST(VisionEstimator, VideoFileSourceGivesADetectionPerFrame) {
  const char* source = std::getenv("AIRHOCKEY_SOURCE_DIR");
  ASSERT_NE(source, nullptr);
  const std::string src(source);
  const std::string dir = testing::make_temp_dir();
  const int domain_id = testing::unique_domain();
  auto cam_cfg = camera_model::load_camera_config(src + "/configs/sim/camera.yaml");
  camera_model::CameraModel camera(cam_cfg);
  const std::string video = dir + "/table.avi";
  std::vector<std::pair<double, double>> truth;
  {
    cv::VideoWriter writer(video, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 120.0, cv::Size(640, 480));
    ASSERT_TRUE(writer.isOpened()) << "no MJPG writer";
    for (int k = 0; k < 120; ++k) {
      camera_model::SceneState s;
      s.puck_x = -0.7 + 1.2 * k / 120.0;
      s.puck_y = 0.3 - 0.6 * k / 120.0;
      s.puck_vx = 1.2;
      s.puck_vy = -0.6;
      cv::Mat img;
      camera.render(s, k * 8'333'333LL, img);
      writer.write(img);
      truth.emplace_back(s.puck_x, s.puck_y);
    }
  }
  std::ofstream(dir + "/vision.yaml") << "source: video\n"
                                        "camera_id: file_camera\n"
                                        "video: {path: " << video << ", realtime: true, loop: true}\n"
                                        "calibration_file: " << src << "/configs/vision/calibration_sim.yaml\n";

  std::mutex mutex;
  std::vector<msgs::PuckDetection> detections;
  dds::ParticipantOptions opts;
  opts.domain_id = domain_id;
  opts.profiles_file = src + "/configs/dds/profiles.xml";
  opts.service_name = "vision_video_test";
  auto participant = std::make_unique<dds::Participant>(opts);
  auto reader = participant->create_reader(dds::topics::kPuckDetection, [&](const msgs::PuckDetection& m) {
    std::lock_guard<std::mutex> lock(mutex);
    detections.push_back(m);
  });
  // Wait for the reader to be discovered before the 1 s video plays.
  auto vision = testing::start_logged(
      {testing::bin("airhockey-vision"), "--config", dir + "/vision.yaml", "--domain", std::to_string(domain_id)},
      dir, "vision");
  const auto deadline = std::chrono::steady_clock::now() + 30s;
  while (reader->matched_writers() == 0 && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(10ms);
  // The file loops: collect 1.5 plays after discovery.
  const std::size_t wanted = truth.size() * 3 / 2;
  while (std::chrono::steady_clock::now() < deadline) {
    {
      std::lock_guard<std::mutex> lock(mutex);
      if (detections.size() >= wanted) break;
    }
    std::this_thread::sleep_for(20ms);
  }
  kill(vision.process.pid(), SIGTERM);
  const auto exit = vision.process.wait_for(20s);
  ASSERT_TRUE(exit.has_value()) << vision.output();
  EXPECT_TRUE(exit->success()) << vision.output();
  reader.reset();
  participant.reset();

  // Frames read before the reader matched may be missed; the rest arrive in order, the file
  // played again and again (stamps go on from the frame count).
  std::size_t found = 0;
  double sum_sq = 0, worst = 0;
  std::uint64_t last_seq = 0;
  for (const auto& d : detections) {
    EXPECT_EQ(d.camera_id().to_string(), "file_camera");
    EXPECT_GT(d.frame_seq(), last_seq);
    last_seq = d.frame_seq();
    ASSERT_GE(d.frame_seq(), 1u);
    // File stamps from the frame index at the file's rate.
    EXPECT_EQ(d.header().stamp_ns(), static_cast<std::int64_t>((d.frame_seq() - 1) * 1e9 / 120.0));
    if (!d.detected()) continue;
    ++found;
    const auto& t = truth[(d.frame_seq() - 1) % truth.size()];
    const double e = std::hypot(d.x_m() - t.first, d.y_m() - t.second);
    sum_sq += e * e;
    worst = std::max(worst, e);
  }
  std::printf("video file of %zu frames, looped: %zu detections, %zu with the puck; position RMS %.3f mm, max %.3f mm\n",
              truth.size(), detections.size(), found, 1e3 * std::sqrt(sum_sq / std::max<std::size_t>(found, 1)),
              1e3 * worst);
  EXPECT_GE(detections.size(), wanted);
  EXPECT_GE(found, detections.size() * 99 / 100);
  EXPECT_LE(std::sqrt(sum_sq / std::max<std::size_t>(found, 1)), 0.003);
  EXPECT_LE(worst, 0.006);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace airhockey
