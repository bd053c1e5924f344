// bench_vision: timing and accuracy of the puck tracking chain, in one process, one thread.
//
//   bench_vision [--seconds 60] [--profile nominal|real_world] [--frames 2000]
//
// 1. Detection time per 640x480 frame (the simulator's camera, puck moving at 2 m/s across the
//    table): with the region of interest (tracking) and on the full frame (track reset before each
//    frame). Median and percentiles over every frame.
// 2. Filter update time (PuckFilter::update on a bouncing trajectory), median and percentiles of
//    batches of 100 updates.
// 3. A simulated minute of play (physics::Simulation with the camera at 120 Hz, 640x480): the
//    puck launched again every 3 s from a random place at 0.5..3 m/s (it bounces off the rims and
//    the mallet), every frame detected and filtered; position RMSE of the filter against the
//    ground truth at the frame's stamp (all frames), velocity RMSE away from impacts (from 10 ms
//    before a contact to 50 ms after it, and 0.1 s after each launch, excluded), detection rate.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <deque>
#include <random>
#include <string>
#include <vector>

#include "camera_model/camera_model.hpp"
#include "estimator/puck_filter.hpp"
#include "iiwa_kinematics/iiwa_kinematics.hpp"
#include "physics/simulation.hpp"
#include "vision/detector.hpp"
#include "vision/simulated_camera.hpp"

using namespace airhockey;

namespace {

using Clock = std::chrono::steady_clock;

struct Percentiles {
  double p50, p90, p99, max;
};
Percentiles percentiles(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  auto at = [&](double p) { return v[std::min(v.size() - 1, static_cast<std::size_t>(p * static_cast<double>(v.size())))]; };
  return {at(0.5), at(0.9), at(0.99), v.back()};
}

void bench_detection(const camera_model::CameraConfig& cam_cfg, int frames) {
  camera_model::CameraModel camera(cam_cfg);
  std::vector<cv::Mat> imgs;
  std::vector<std::int64_t> stamps;
  double x = -0.6, y = -0.2, vx = 1.6, vy = 1.2;
  const double hx = 0.974 - 0.03165, hy = 0.519 - 0.03165;
  for (int k = 0; k < std::min(frames, 600); ++k) {
    camera_model::SceneState s;
    s.puck_x = x;
    s.puck_y = y;
    s.puck_vx = vx;
    s.puck_vy = vy;
    s.puck_yaw = 0.1 * k;
    cv::Mat img;
    const std::int64_t t = k * 8'333'333LL;
    camera.render(s, t, img);
    imgs.push_back(img);
    stamps.push_back(t + 2'000'000);
    x += vx / 120.0;
    y += vy / 120.0;
    if (std::abs(x) > hx) { x = std::copysign(2 * hx, x) - x; vx = -vx; }
    if (std::abs(y) > hy) { y = std::copysign(2 * hy, y) - y; vy = -vy; }
  }
  vision::PuckDetector det(vision::calibration_of(cam_cfg));
  for (const bool full : {false, true}) {
    std::vector<double> ms;
    int found = 0, windowed = 0;
    det.reset_track();
    for (int k = 0; k < frames; ++k) {
      const std::size_t i = static_cast<std::size_t>(k) % imgs.size();
      if (i == 0 || full) det.reset_track();
      const auto t0 = Clock::now();
      const auto d = det.detect(imgs[i], stamps[i] + (k / static_cast<int>(imgs.size())) * 10'000'000'000LL);
      ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
      found += d.detected;
      windowed += d.detected && !d.full_frame;
    }
    const auto p = percentiles(ms);
    std::printf("detection %-10s 640x480: median %.3f ms  p90 %.3f  p99 %.3f  max %.3f ms  (%d frames, %d found, "
                "%d in the window)  goal median <= %s\n",
                full ? "full frame" : "with ROI", p.p50, p.p90, p.p99, p.max, frames, found, windowed,
                full ? "3 ms" : "1 ms");
  }
}

void bench_filter() {
  // The synthetic trajectory below bounces off ideal rigid rims.
  estimator::PuckFilterConfig fc;
  fc.impact_delay_s = 0.0;
  estimator::PuckFilter f(fc);
  std::vector<estimator::PuckMeasurement> ms;
  double x = 0, y = 0, vx = 2.0, vy = 1.3;
  std::mt19937 rng(1);
  std::normal_distribution<double> n(0.0, 0.0008);
  const double hx = 0.974 - 0.03165, hy = 0.519 - 0.03165;
  for (int k = 0; k < 120 * 60; ++k) {
    x += vx / 120.0;
    y += vy / 120.0;
    if (std::abs(x) > hx) { x = std::copysign(2 * hx, x) - x; vx = -0.74 * vx; }
    if (std::abs(y) > hy) { y = std::copysign(2 * hy, y) - y; vy = -0.74 * vy; }
    if (std::hypot(vx, vy) < 0.5) { vx = 2.0; vy = -1.3; }
    ms.push_back({k * 8'333'333LL, x + n(rng), y + n(rng), 0.01 * k, true});
  }
  std::vector<double> us;
  constexpr int kBatch = 100;
  for (std::size_t b = 0; b + kBatch <= ms.size(); b += kBatch) {
    const auto t0 = Clock::now();
    for (int i = 0; i < kBatch; ++i) f.update(ms[b + static_cast<std::size_t>(i)]);
    us.push_back(std::chrono::duration<double, std::micro>(Clock::now() - t0).count() / kBatch);
  }
  const auto p = percentiles(us);
  std::vector<double> pred;
  for (int b = 0; b < 200; ++b) {
    const auto t0 = Clock::now();
    double sink = 0;
    for (int i = 0; i < kBatch; ++i) sink += f.predict(ms.back().stamp_ns + 1'000'000LL * (i % 40)).state[0];
    pred.push_back(std::chrono::duration<double, std::micro>(Clock::now() - t0).count() / kBatch);
    if (sink == 12345.678) std::printf(" ");
  }
  const auto q = percentiles(pred);
  std::printf("filter update: median %.3f us  p90 %.3f  p99 %.3f  max %.3f us (batches of %d, %zu updates)  goal "
              "median <= 10 us\n",
              p.p50, p.p90, p.p99, p.max, kBatch, ms.size());
  std::printf("filter predict (0..40 ms ahead): median %.3f us  p99 %.3f us\n", q.p50, q.p99);
  std::printf("  counters: accepted %llu, outliers %llu, impacts %llu\n",
              static_cast<unsigned long long>(f.counters().accepted),
              static_cast<unsigned long long>(f.counters().rejected_outliers),
              static_cast<unsigned long long>(f.counters().impacts));
}

void bench_play(const std::string& profile, double seconds) {
  auto cfg = physics::load_default_simulation_config(profile);
  physics::Simulation sim(cfg);
  sim.reset(-0.5, 0.0);
  vision::PuckDetector det(vision::calibration_of(sim.config().camera));
  estimator::PuckFilter filter;
  const kinematics::IiwaKinematics kin;
  std::mt19937 rng(2024);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  // Ground truth per tick (1 ms), kept for 100 ms, and the contact / launch instants.
  std::deque<physics::GroundTruth> history;
  std::vector<std::int64_t> disturb;  // contacts and launches
  std::vector<std::int64_t> launches;
  struct FrameResult {
    std::int64_t stamp;
    bool on_table, detected;
    double ex, ey, evx, evy;
  };
  std::vector<FrameResult> results;
  camera_model::CameraFrame frame;
  physics::PuckState prev{};
  std::int64_t next_launch = 0;
  std::vector<double> detect_ms;
  const std::int64_t end = static_cast<std::int64_t>(seconds * 1e9);
  while (sim.time_ns() < end) {
    if (sim.time_ns() >= next_launch || sim.ground_truth().events.outcome != physics::Outcome::kNone) {
      sim.physics().clear_events();
      physics::PuckState p;
      p.x = -0.6 + 1.3 * u01(rng);
      p.y = -0.4 + 0.8 * u01(rng);
      const double speed = 0.5 + 2.5 * u01(rng), dir = 2 * M_PI * u01(rng);
      p.vx = speed * std::cos(dir);
      p.vy = speed * std::sin(dir);
      p.yaw = 2 * M_PI * u01(rng);
      p.yaw_rate = -15 + 30 * u01(rng);
      sim.set_puck_state(p);
      launches.push_back(sim.time_ns());
      next_launch = sim.time_ns() + 3'000'000'000LL;
      prev = p;
    }
    sim.step();
    // The mallet from the published joint state through forward kinematics, as the estimator does.
    {
      const auto& js = sim.joint_state();
      const kinematics::JointVector q = Eigen::Map<const kinematics::JointVector>(js.q.data());
      const kinematics::JointVector qd = Eigen::Map<const kinematics::JointVector>(js.qd.data());
      const Eigen::Vector3d m = kinematics::robot_to_table(kin.mallet_position(q));
      const Eigen::Vector3d mv = kin.mallet_jacobian(q) * qd;
      filter.set_mallet(js.stamp_ns, m[0], m[1], mv[0], mv[1]);
    }
    auto gt = sim.ground_truth();
    if (std::hypot(gt.puck.vx - prev.vx, gt.puck.vy - prev.vy) > 0.01) disturb.push_back(gt.stamp_ns);
    prev = gt.puck;
    history.push_back(gt);
    while (history.size() > 100) history.pop_front();
    while (sim.take_camera_frame(frame)) {
      const cv::Mat img(frame.height, frame.width, CV_8UC3, frame.bgr.data());
      const auto d = det.detect(img, frame.stamp_ns);
      detect_ms.push_back(static_cast<double>(d.processing_ns) * 1e-6);
      if (d.detected) filter.update({frame.stamp_ns, d.x, d.y, d.yaw, d.yaw_valid});
      // The truth at the frame's stamp: linear between the ticks around it.
      const physics::GroundTruth* a = nullptr;
      const physics::GroundTruth* b = nullptr;
      for (std::size_t i = 1; i < history.size(); ++i)
        if (history[i - 1].stamp_ns <= frame.stamp_ns && history[i].stamp_ns >= frame.stamp_ns) {
          a = &history[i - 1];
          b = &history[i];
        }
      if (!a) continue;
      const double w = static_cast<double>(frame.stamp_ns - a->stamp_ns) / static_cast<double>(b->stamp_ns - a->stamp_ns);
      auto lerp = [&](double p, double q) { return p + w * (q - p); };
      const double tx = lerp(a->puck.x, b->puck.x), ty = lerp(a->puck.y, b->puck.y);
      const double tvx = lerp(a->puck.vx, b->puck.vx), tvy = lerp(a->puck.vy, b->puck.vy);
      const bool on_table = std::abs(tx) < 0.974 && std::abs(ty) < 0.519 && !b->puck_held;
      FrameResult r{frame.stamp_ns, on_table, d.detected, 0, 0, 0, 0};
      if (filter.has_track()) {
        const auto e = filter.predict(frame.stamp_ns);
        r.ex = e.state[0] - tx;
        r.ey = e.state[1] - ty;
        r.evx = e.state[3] - tvx;
        r.evy = e.state[4] - tvy;
      } else {
        r.detected = false;
      }
      results.push_back(r);
    }
  }
  // Statistics.
  std::size_t on = 0, det_n = 0, n_pos = 0, n_vel = 0;
  double pos_sq = 0, vel_sq = 0, max_pos = 0, vel_sq_all = 0;
  std::size_t di = 0, li = 0;
  std::sort(disturb.begin(), disturb.end());
  for (const auto& r : results) {
    if (!r.on_table) continue;
    ++on;
    if (!r.detected) continue;
    ++det_n;
    const double ep = std::hypot(r.ex, r.ey), ev = std::hypot(r.evx, r.evy);
    // Skip the first 0.1 s after a launch (a new track settles) for both figures.
    while (li + 1 < launches.size() && launches[li + 1] <= r.stamp) ++li;
    if (r.stamp - launches[li] < 100'000'000) continue;
    pos_sq += ep * ep;
    max_pos = std::max(max_pos, ep);
    ++n_pos;
    vel_sq_all += ev * ev;
    while (di < disturb.size() && disturb[di] < r.stamp - 50'000'000) ++di;
    const bool near = di < disturb.size() && disturb[di] < r.stamp + 10'000'000;
    if (near) continue;
    vel_sq += ev * ev;
    ++n_vel;
  }
  const auto p = percentiles(detect_ms);
  std::printf("play, %s profile, %.0f s simulated, %zu frames with the puck on the table:\n", profile.c_str(), seconds, on);
  std::printf("  detection rate %.2f %% (goal >= 99 %%); detection median %.3f ms, p99 %.3f ms\n",
              100.0 * static_cast<double>(det_n) / static_cast<double>(on), p.p50, p.p99);
  std::printf("  position RMSE %.3f mm (goal <= 3 mm), max %.2f mm, over %zu frames\n",
              1e3 * std::sqrt(pos_sq / static_cast<double>(n_pos)), 1e3 * max_pos, n_pos);
  std::printf("  velocity RMSE %.4f m/s away from impacts (goal <= 0.1 m/s) over %zu frames; %.4f m/s over all\n",
              std::sqrt(vel_sq / static_cast<double>(n_vel)), n_vel, std::sqrt(vel_sq_all / static_cast<double>(n_pos)));
  std::printf("  filter: %llu accepted, %llu outliers rejected, %llu track starts, %llu restarts, %llu mallet hits, "
              "%zu contacts seen\n",
              static_cast<unsigned long long>(filter.counters().accepted),
              static_cast<unsigned long long>(filter.counters().rejected_outliers),
              static_cast<unsigned long long>(filter.counters().track_starts),
              static_cast<unsigned long long>(filter.counters().reinitializations),
              static_cast<unsigned long long>(filter.counters().mallet_hits), disturb.size());
}

}  // namespace

int main(int argc, char** argv) {
  double seconds = 60.0;
  int frames = 2000;
  std::string profile = "nominal";
  for (int i = 1; i + 1 < argc; i += 2) {
    if (!std::strcmp(argv[i], "--seconds")) seconds = std::atof(argv[i + 1]);
    else if (!std::strcmp(argv[i], "--frames")) frames = std::atoi(argv[i + 1]);
    else if (!std::strcmp(argv[i], "--profile")) profile = argv[i + 1];
    else {
      std::fprintf(stderr, "usage: bench_vision [--seconds S] [--frames N] [--profile nominal|real_world]\n");
      return 2;
    }
  }
  auto cfg = physics::load_default_simulation_config(profile);
  bench_detection(cfg.camera, frames);
  bench_filter();
  bench_play(profile, seconds);
  return 0;
}
