// The emulated camera: rendered markers and puck land where the configured calibration projects
// them, to sub-pixel accuracy; blur, noise and stamps behave as configured.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>

#include <opencv2/aruco.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "camera_model/camera_model.hpp"
#include "config/config.hpp"

namespace cm = airhockey::camera_model;

namespace {
// A tilted, offset, distorted calibration (not the trivial nadir view).
cm::CameraConfig tilted() {
  cm::CameraConfig c;
  c.position = {0.03, -0.02, 2.05};
  c.rpy = {M_PI - 0.03, 0.02, 0.015};
  c.cx = 322.0;
  c.cy = 236.5;
  c.distortion = {-0.08, 0.02, 0.001, -0.0005, 0.0};
  return c;
}

// Intensity-weighted centroid of the pixels that look like the puck colour (red dominant).
cv::Point2d puck_centroid(const cv::Mat& img, const cv::Rect& roi) {
  double sw = 0, sx = 0, sy = 0;
  for (int v = roi.y; v < roi.y + roi.height; ++v)
    for (int u = roi.x; u < roi.x + roi.width; ++u) {
      const cv::Vec3b p = img.at<cv::Vec3b>(v, u);
      // Redness: how far the pixel moved from the table colour towards the puck colour (the
      // white yaw mark is excluded by the second term and breaks symmetry, so no mark here).
      const double w = std::max(0.0, (static_cast<double>(p[2]) - p[1]) / (220.0 - 40.0) - 0.0);
      sw += w; sx += w * u; sy += w * v;
    }
  return {sx / sw, sy / sw};
}
}  // namespace

TEST(CameraModel, MarkerCornersMatchTheCalibrationToSubPixel) {
  cm::CameraConfig c = tilted();
  c.noise_std = 1.0;
  cm::CameraModel cam(c);
  cv::Mat img;
  cam.render(cm::SceneState{}, 0, img);
  auto params = cv::aruco::DetectorParameters::create();
  params->cornerRefinementMethod = cv::aruco::CORNER_REFINE_SUBPIX;
  params->cornerRefinementWinSize = 3;
  std::vector<std::vector<cv::Point2f>> corners;
  std::vector<int> ids;
  cv::aruco::detectMarkers(img, cv::aruco::getPredefinedDictionary(cv::aruco::DICT_4X4_50), corners, ids, params);
  ASSERT_EQ(ids.size(), c.markers.size());
  double worst = 0.0;
  for (std::size_t k = 0; k < ids.size(); ++k) {
    const auto it = std::find_if(c.markers.begin(), c.markers.end(), [&](const cm::MarkerConfig& m) { return m.id == ids[k]; });
    ASSERT_NE(it, c.markers.end());
    const auto table = cam.marker_corners(*it);
    const auto expected = cam.project({table.begin(), table.end()});
    for (int i = 0; i < 4; ++i)
      worst = std::max(worst, std::hypot(corners[k][static_cast<std::size_t>(i)].x - expected[static_cast<std::size_t>(i)].x,
                                         corners[k][static_cast<std::size_t>(i)].y - expected[static_cast<std::size_t>(i)].y));
  }
  EXPECT_LT(worst, 0.5) << "px";
}

TEST(CameraModel, PuckCentreProjectsWhereTheCalibrationSays) {
  cm::CameraConfig c = tilted();
  c.noise_std = 0.0;
  c.lighting_variation = 0.0;
  cm::CameraModel cam(c);
  double worst = 0.0;
  for (const auto& p : {cv::Point2d(0.0, 0.0), cv::Point2d(0.61, -0.33), cv::Point2d(-0.7, 0.4), cv::Point2d(0.3, 0.45)}) {
    cm::SceneState s;
    s.puck_x = p.x;
    s.puck_y = p.y;
    s.puck_yaw = 0.0;
    s.mallet_x = -2.0;  // out of the way
    cv::Mat img;
    cam.render(s, 0, img);
    const auto e = cam.project({{p.x, p.y, c.puck_top_z}})[0];
    // Exclude the yaw mark by rendering it twice with opposite yaws and averaging the centroids.
    const cv::Rect roi(static_cast<int>(e.x) - 20, static_cast<int>(e.y) - 20, 41, 41);
    const cv::Point2d a = puck_centroid(img, roi);
    s.puck_yaw = M_PI;
    cam.render(s, 0, img);
    const cv::Point2d b = puck_centroid(img, roi);
    const cv::Point2d m = 0.5 * (a + b);
    worst = std::max(worst, std::hypot(m.x - e.x, m.y - e.y));
  }
  EXPECT_LT(worst, 0.25) << "px";
}

TEST(CameraModel, YawMarkPointsAlongThePuckYaw) {
  cm::CameraConfig c;
  c.noise_std = 0.0;
  cm::CameraModel cam(c);
  cm::SceneState s;
  s.puck_yaw = 0.0;  // mark towards +x: image +u in the default nadir view
  cv::Mat img;
  cam.render(s, 0, img);
  const auto e = cam.project({{0.0, 0.0, c.puck_top_z}})[0];
  const cv::Vec3b ahead = img.at<cv::Vec3b>(static_cast<int>(std::lround(e.y)), static_cast<int>(std::lround(e.x + 5)));
  const cv::Vec3b behind = img.at<cv::Vec3b>(static_cast<int>(std::lround(e.y)), static_cast<int>(std::lround(e.x - 5)));
  EXPECT_GT(ahead[1], 200);   // white mark
  EXPECT_LT(behind[1], 100);  // red puck
}

TEST(CameraModel, MotionBlurStretchesAFastPuckAlongItsVelocity) {
  cm::CameraConfig c;
  c.noise_std = 0.0;
  c.lighting_variation = 0.0;
  cm::CameraModel cam(c);
  auto red_extent = [&](double vx) {
    cm::SceneState s;
    s.puck_vx = vx;
    cv::Mat img;
    cam.render(s, 0, img);
    const auto e = cam.project({{0.0, 0.0, c.puck_top_z}})[0];
    const int v = static_cast<int>(std::lround(e.y)) + 4;  // below the mark
    int n = 0;
    for (int u = 0; u < img.cols; ++u) {
      const cv::Vec3b p = img.at<cv::Vec3b>(v, u);
      if (p[2] - p[1] > 30) ++n;
    }
    return n;
  };
  const int still = red_extent(0.0);
  const int fast = red_extent(3.0);  // 3 m/s x 4 ms = 12 mm, about 3 px
  EXPECT_GE(fast, still + 2);
}

TEST(CameraModel, FramesCarryTheirExposureStampAndNoise) {
  cm::CameraConfig c;
  c.noise_std = 3.0;
  cm::CameraModel cam(c);
  cm::CameraFrame f1, f2;
  cam.render(cm::SceneState{}, 1000000, f1);
  cam.render(cm::SceneState{}, 1000000 + 8333333, f2);
  EXPECT_EQ(f1.width, 640);
  EXPECT_EQ(f1.bgr.size(), 640u * 480u * 3u);
  EXPECT_EQ(f1.exposure_start_ns, 1000000);
  EXPECT_EQ(f1.stamp_ns, 1000000 + 2000000);
  EXPECT_EQ(f2.sequence, f1.sequence + 1);
  // Temporal noise: the two frames differ, by about the configured sigma.
  double diff2 = 0;
  for (std::size_t i = 0; i < f1.bgr.size(); i += 97) diff2 += std::pow(double(f1.bgr[i]) - f2.bgr[i], 2);
  const double sigma = std::sqrt(diff2 / (f1.bgr.size() / 97) / 2.0);
  EXPECT_GT(sigma, 1.5);
  EXPECT_LT(sigma, 6.0);
  // Write the picture for the docs when asked to.
  if (const char* out = std::getenv("AIRHOCKEY_CAMERA_FRAME_PNG")) {
    cm::CameraConfig d = tilted();
    cm::CameraModel doc(d);
    cm::SceneState s;
    s.puck_x = 0.25; s.puck_y = -0.15; s.puck_yaw = 0.6; s.puck_vx = 2.5; s.puck_vy = 1.0;
    s.mallet_x = -0.62; s.mallet_y = 0.05; s.mallet_vx = 1.0;
    cv::Mat img;
    doc.render(s, 0, img);
    cv::imwrite(out, img);
  }
}

TEST(CameraModel, ConfigRejectsUnknownDictionaryAndKeys) {
  EXPECT_THROW(airhockey::config::load_config_string<cm::CameraConfig>("aruco_dictionary: DICT_9X9\n", "camera.yaml"),
               airhockey::config::ConfigError);
  EXPECT_THROW(airhockey::config::load_config_string<cm::CameraConfig>("focal: 3\n", "camera.yaml"),
               airhockey::config::ConfigError);
  cm::CameraConfig c;
  c.markers.push_back({99, {0, 0}, 0});
  EXPECT_THROW(cm::CameraModel{c}, std::invalid_argument);
}
