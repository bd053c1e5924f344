// Puck detection on frames rendered by the emulated camera (camera_model, in-process), with the
// simulator's camera calibration (configs/sim/camera.yaml: tilted, offset, barrel distortion):
// across the table at rest, moving up to 3 m/s with motion blur, under the nominal and a
// stronger noise / flicker; detection rate and errors against the ground truth, with the bounds
// stated here and the measured figures printed.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>

#include "camera_model/camera_model.hpp"
#include "vision/calibration.hpp"
#include "vision/detector.hpp"
#include "vision/simulated_camera.hpp"

namespace airhockey::vision {
namespace {

namespace cm = camera_model;

// Bounds (stated in docs/vision.md).
constexpr double kMinDetectionRate = 0.99;
constexpr double kMaxRestRmsM = 0.0010;    // at rest: RMS position error 1 mm
constexpr double kMaxRestErrM = 0.0030;    // and no single error above 3 mm
constexpr double kMaxMovingRmsM = 0.0020;  // moving up to 3 m/s: RMS 2 mm
constexpr double kMaxMovingErrM = 0.0060;  // and 6 mm at most
constexpr double kMaxYawRmsRad = 0.10;     // yaw from the mark, at rest

cm::CameraConfig sim_camera(double noise = 2.0, double flicker = 0.05) {
  auto c = cm::load_camera_config(std::string(AIRHOCKEY_SOURCE_DIR) + "/configs/sim/camera.yaml");
  c.noise_std = noise;
  c.lighting_variation = flicker;
  return c;
}

double wrap(double a) { return std::remainder(a, 2.0 * M_PI); }

struct Stats {
  int frames = 0, detected = 0, yaw_frames = 0;
  double sum_sq = 0, max_err = 0, yaw_sq = 0;
  void add(const Detection& d, double x, double y, double yaw) {
    ++frames;
    if (!d.detected) return;
    ++detected;
    const double e = std::hypot(d.x - x, d.y - y);
    sum_sq += e * e;
    max_err = std::max(max_err, e);
    if (d.yaw_valid) {
      ++yaw_frames;
      yaw_sq += wrap(d.yaw - yaw) * wrap(d.yaw - yaw);
    }
  }
  double rate() const { return frames ? static_cast<double>(detected) / frames : 0.0; }
  double rms() const { return detected ? std::sqrt(sum_sq / detected) : 1e9; }
  double yaw_rms() const { return yaw_frames ? std::sqrt(yaw_sq / yaw_frames) : 1e9; }
  void print(const char* what) const {
    std::printf("%-34s frames %4d  detected %6.2f %%  position RMS %.3f mm  max %.3f mm  yaw RMS %.4f rad (%d)\n",
                what, frames, 100.0 * rate(), 1e3 * rms(), 1e3 * max_err, yaw_rms(), yaw_frames);
  }
};

class DetectionAcrossTable : public ::testing::TestWithParam<double> {};

TEST_P(DetectionAcrossTable, AtRestOnAGrid) {
  const double noise = GetParam();
  const auto cam_cfg = sim_camera(noise, noise > 2.5 ? 0.06 : 0.05);
  cm::CameraModel camera(cam_cfg);
  PuckDetector detector(calibration_of(cam_cfg));
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> yaw_dist(-M_PI, M_PI);
  Stats stats;
  cv::Mat img;
  std::int64_t t = 0;
  // Every position the puck's centre can take, rims and corners included.
  const double hx = 0.974 - 0.03165, hy = 0.519 - 0.03165;
  for (int i = 0; i <= 12; ++i) {
    for (int j = 0; j <= 8; ++j) {
      cm::SceneState s;
      s.puck_x = -hx + 2 * hx * i / 12.0;
      s.puck_y = -hy + 2 * hy * j / 8.0;
      s.puck_yaw = yaw_dist(rng);
      s.mallet_x = -0.9;
      s.mallet_y = 0.3;
      camera.render(s, t, img);
      detector.reset_track();  // each position searched from scratch
      const Detection d = detector.detect(img, t + 2'000'000);
      stats.add(d, s.puck_x, s.puck_y, s.puck_yaw);
      EXPECT_TRUE(d.detected) << "at (" << s.puck_x << ", " << s.puck_y << ")";
      t += 8'333'333;
    }
  }
  char what[64];
  std::snprintf(what, sizeof what, "at rest, grid, noise %.1f", noise);
  stats.print(what);
  EXPECT_GE(stats.rate(), kMinDetectionRate);
  EXPECT_LE(stats.rms(), kMaxRestRmsM);
  EXPECT_LE(stats.max_err, kMaxRestErrM);
  EXPECT_LE(stats.yaw_rms(), kMaxYawRmsRad);
  EXPECT_GE(stats.yaw_frames, stats.detected * 9 / 10) << "the yaw mark is found at rest";
}

// Straight runs across the table at speeds up to 3 m/s (motion blur over the 4 ms exposure),
// spinning, bouncing off the rims as a mirror, tracked frame after frame with the window.
TEST_P(DetectionAcrossTable, MovingUpTo3MetresPerSecond) {
  const double noise = GetParam();
  const auto cam_cfg = sim_camera(noise, noise > 2.5 ? 0.06 : 0.05);
  cm::CameraModel camera(cam_cfg);
  PuckDetector detector(calibration_of(cam_cfg));
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  Stats stats;
  int windowed = 0;
  cv::Mat img;
  const double hx = 0.974 - 0.03165, hy = 0.519 - 0.03165;
  const std::int64_t period = 8'333'333;  // 120 Hz
  std::int64_t t = 0;
  for (int run = 0; run < 8; ++run) {
    const double speed = 0.5 + 2.5 * u01(rng);  // 0.5 .. 3 m/s
    const double dir = 2 * M_PI * u01(rng);
    double x = -0.6 + 1.2 * u01(rng), y = -0.3 + 0.6 * u01(rng), yaw = 0.0;
    double vx = speed * std::cos(dir), vy = speed * std::sin(dir);
    const double w = -20.0 + 40.0 * u01(rng);
    detector.reset_track();
    for (int k = 0; k < 60; ++k) {
      cm::SceneState s;
      s.puck_x = x;
      s.puck_y = y;
      s.puck_yaw = yaw;
      s.puck_vx = vx;
      s.puck_vy = vy;
      s.puck_yaw_rate = w;
      s.mallet_x = -0.9;
      camera.render(s, t, img);
      const Detection d = detector.detect(img, t + 2'000'000);
      stats.add(d, x, y, yaw);
      if (d.detected && !d.full_frame) ++windowed;
      t += period;
      const double dt = 1.0 / 120.0;
      x += vx * dt;
      y += vy * dt;
      yaw += w * dt;
      if (std::abs(x) > hx) { x = std::copysign(2 * hx, x) - x; vx = -vx; }
      if (std::abs(y) > hy) { y = std::copysign(2 * hy, y) - y; vy = -vy; }
    }
  }
  char what[64];
  std::snprintf(what, sizeof what, "moving <= 3 m/s, noise %.1f", noise);
  stats.print(what);
  std::printf("%-34s %d of %d detections found in the window\n", "", windowed, stats.detected);
  EXPECT_GE(stats.rate(), kMinDetectionRate);
  EXPECT_LE(stats.rms(), kMaxMovingRmsM);
  EXPECT_LE(stats.max_err, kMaxMovingErrM);
  EXPECT_GE(windowed, stats.detected * 9 / 10) << "the window finds the tracked puck";
}

INSTANTIATE_TEST_SUITE_P(Noise, DetectionAcrossTable, ::testing::Values(2.0, 4.0));

TEST(Detection, NothingWithoutAPuck) {
  const auto cam_cfg = sim_camera();
  cm::CameraModel camera(cam_cfg);
  PuckDetector detector(calibration_of(cam_cfg));
  cv::Mat img;
  // The red centre line, the mallet, the markers and the goals are all in view; no puck.
  for (int k = 0; k < 40; ++k) {
    cm::SceneState s;
    s.puck_visible = false;
    s.mallet_x = -0.8 + 0.04 * k;
    s.mallet_y = 0.01 * k - 0.2;
    s.mallet_vx = 1.0;
    camera.render(s, k * 8'333'333LL, img);
    const Detection d = detector.detect(img, k * 8'333'333LL);
    EXPECT_FALSE(d.detected) << "frame " << k << " at (" << d.x << ", " << d.y << ")";
  }
}

TEST(Detection, PuckOnTheCentreLineAndBesideTheMallet) {
  const auto cam_cfg = sim_camera();
  cm::CameraModel camera(cam_cfg);
  PuckDetector detector(calibration_of(cam_cfg));
  cv::Mat img;
  Stats stats;
  for (int k = 0; k < 20; ++k) {
    cm::SceneState s;
    s.puck_x = 0.0;  // on the red centre line
    s.puck_y = -0.45 + 0.045 * k;
    s.puck_yaw = 0.3 * k;
    s.mallet_x = -0.5;
    s.mallet_y = 0.0;
    camera.render(s, 0, img);
    detector.reset_track();
    stats.add(detector.detect(img, 0), s.puck_x, s.puck_y, s.puck_yaw);
    // Touching the mallet.
    s.puck_x = -0.5 + 0.03165 + 0.04815 + 0.001;
    s.puck_y = 0.0;
    s.mallet_y = -0.3 + 0.03 * k;
    s.puck_y = s.mallet_y + 0.01 * (k % 3);
    camera.render(s, 0, img);
    detector.reset_track();
    stats.add(detector.detect(img, 0), s.puck_x, s.puck_y, s.puck_yaw);
  }
  stats.print("on the centre line / at the mallet");
  EXPECT_EQ(stats.detected, stats.frames);
  EXPECT_LE(stats.max_err, kMaxRestErrM);
}

TEST(Detection, ProjectionRoundTripAndExpectedSize) {
  const auto cam_cfg = sim_camera();
  cm::CameraModel camera(cam_cfg);
  PuckDetector detector(calibration_of(cam_cfg));
  // project() agrees with the camera model's OpenCV projection; unproject() inverts it.
  double worst_px = 0, worst_m = 0;
  for (double x = -0.95; x <= 0.95; x += 0.19)
    for (double y = -0.5; y <= 0.5; y += 0.125) {
      const auto ref = camera.project({{x, y, 0.01}})[0];
      const auto p = detector.project(x, y, 0.01);
      worst_px = std::max(worst_px, std::hypot(ref.x - p.x, ref.y - p.y));
      double bx = 0, by = 0;
      ASSERT_TRUE(detector.unproject(p.x, p.y, 0.01, bx, by));
      worst_m = std::max(worst_m, std::hypot(bx - x, by - y));
    }
  std::printf("projection vs camera model: %.2e px; round trip %.2e m\n", worst_px, worst_m);
  EXPECT_LT(worst_px, 1e-6);
  EXPECT_LT(worst_m, 1e-6);
  const double r = detector.expected_radius_px(0, 0);
  EXPECT_NEAR(r, 530.0 * 0.03165 / 2.04, 0.3);
}

TEST(Detection, WrongImageSizeIsNotADetectionAndPoselessCalibrationIsRefused) {
  const auto cam_cfg = sim_camera();
  PuckDetector detector(calibration_of(cam_cfg));
  cv::Mat small(240, 320, CV_8UC3, cv::Scalar(40, 40, 220));
  EXPECT_FALSE(detector.detect(small, 0).detected);
  Calibration no_pose = calibration_of(cam_cfg);
  no_pose.table_pose.reset();
  EXPECT_THROW(PuckDetector{no_pose}, std::invalid_argument);
}

}  // namespace
}  // namespace airhockey::vision
