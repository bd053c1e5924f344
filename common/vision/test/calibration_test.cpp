// Calibration: the table pose from the ArUco markers in a frame rendered by the emulated camera
// recovers the camera pose of configs/sim/camera.yaml; measured corners do too; a calibration
// that does not fit is refused with a clear message; intrinsics from synthetic chessboard views;
// calibration files round-trip.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <random>

#include <functional>

#include <opencv2/aruco.hpp>
#include <opencv2/aruco/charuco.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "camera_model/camera_model.hpp"
#include "config/config.hpp"
#include "vision/calibration.hpp"
#include "vision/simulated_camera.hpp"

namespace airhockey::vision {
namespace {

namespace cm = camera_model;

// Tolerances of the recovered camera pose (stated in docs/vision.md).
constexpr double kPositionTolM = 0.005;   // camera centre within 5 mm
constexpr double kAngleTolRad = 0.002;    // roll, pitch, yaw within 2 mrad

cm::CameraConfig sim_camera() {
  return cm::load_camera_config(std::string(AIRHOCKEY_SOURCE_DIR) + "/configs/sim/camera.yaml");
}

MarkerLayout layout_of(const cm::CameraConfig& c) {
  MarkerLayout l;
  l.dictionary = c.aruco_dictionary;
  l.marker_size = c.marker_size;
  l.markers.clear();
  for (const auto& m : c.markers) l.markers.push_back({m.id, m.center, m.z});
  return l;
}

void expect_pose_near(const TablePose& pose, const cm::CameraConfig& c, const char* what) {
  const auto p = pose.camera_position();
  const auto rpy = pose.camera_rpy();
  const double dp = std::sqrt(std::pow(p[0] - c.position[0], 2) + std::pow(p[1] - c.position[1], 2) +
                              std::pow(p[2] - c.position[2], 2));
  double da = 0;
  for (int i = 0; i < 3; ++i)
    da = std::max(da, std::abs(std::remainder(rpy[static_cast<std::size_t>(i)] - c.rpy[static_cast<std::size_t>(i)], 2 * M_PI)));
  std::printf("%-28s camera at (%.4f, %.4f, %.4f) m [true (%.4f, %.4f, %.4f)]: error %.2f mm, angles %.3f mrad\n",
              what, p[0], p[1], p[2], c.position[0], c.position[1], c.position[2], 1e3 * dp, 1e3 * da);
  EXPECT_LT(dp, kPositionTolM);
  EXPECT_LT(da, kAngleTolRad);
}

TEST(Calibration, TablePoseFromTheMarkersRecoversTheCameraPose) {
  const auto cfg = sim_camera();
  cm::CameraModel camera(cfg);
  std::vector<cv::Mat> frames;
  for (int k = 0; k < 3; ++k) {
    cm::SceneState s;
    s.puck_x = -0.4 + 0.3 * k;
    cv::Mat img;
    camera.render(s, k * 8'333'333LL, img);
    frames.push_back(img);
  }
  // One frame alone, and three frames together (noise averages out).
  const auto one = calibrate_table_pose_markers({frames[0]}, layout_of(cfg), calibration_of(cfg).intrinsics, 1.0);
  std::printf("markers (1 frame): %zu markers, %d points, RMS %.3f px, max %.3f px\n", one.marker_ids.size(),
              one.points, one.rms_px, one.max_px);
  EXPECT_EQ(one.marker_ids.size(), 4u);
  expect_pose_near(one.pose, cfg, "markers, 1 frame:");
  const auto three = calibrate_table_pose_markers(frames, layout_of(cfg), calibration_of(cfg).intrinsics, 1.0);
  EXPECT_EQ(three.points, 48);
  expect_pose_near(three.pose, cfg, "markers, 3 frames:");
}

// Markers that lie e off their surveyed places (a profile's camera_calibration_error_m, as the
// simulator draws them) give a pose from the surveyed layout that is the true one moved by +e:
// every table point the vision reports is then off by e.
TEST(Calibration, MarkersOffTheirSurveyedPlacesMoveThePoseFoundFromThem) {
  auto cfg = sim_camera();
  const auto surveyed = layout_of(cfg);
  const double ex = 0.02, ey = -0.012;
  for (auto& m : cfg.markers) {
    m.center[0] -= ex;
    m.center[1] -= ey;
  }
  cm::CameraModel camera(cfg);
  std::vector<cv::Mat> frames;
  for (int k = 0; k < 3; ++k) {
    cv::Mat img;
    camera.render(cm::SceneState{}, k * 8'333'333LL, img);
    frames.push_back(img);
  }
  const auto r = calibrate_table_pose_markers(frames, surveyed, calibration_of(cfg).intrinsics, 1.0);
  auto moved = cfg;
  moved.position[0] += ex;
  moved.position[1] += ey;
  expect_pose_near(r.pose, moved, "markers off by -e:");
}

TEST(Calibration, TablePoseFromMeasuredCorners) {
  const auto cfg = sim_camera();
  cm::CameraModel camera(cfg);
  // The four inner rim corners and the goal posts, "measured" in the image with 0.3 px noise.
  std::vector<cv::Point3d> pts{{-0.974, -0.519, 0}, {0.974, -0.519, 0}, {0.974, 0.519, 0}, {-0.974, 0.519, 0},
                               {-0.974, -0.125, 0}, {-0.974, 0.125, 0}, {0.974, -0.125, 0}, {0.974, 0.125, 0}};
  auto px = camera.project(pts);
  std::mt19937 rng(3);
  std::normal_distribution<double> n(0.0, 0.3);
  for (auto& p : px) p += cv::Point2d(n(rng), n(rng));
  const auto r = calibrate_table_pose_points(pts, px, calibration_of(cfg).intrinsics, 1.0);
  std::printf("measured corners: %d points, RMS %.3f px\n", r.points, r.rms_px);
  expect_pose_near(r.pose, cfg, "measured corners:");
}

TEST(Calibration, APoseThatDoesNotFitIsRefusedWithAClearMessage) {
  const auto cfg = sim_camera();
  cm::CameraModel camera(cfg);
  cv::Mat img;
  camera.render(cm::SceneState{}, 0, img);
  // The layout says marker 1 sits 6 cm from where it really is.
  MarkerLayout wrong = layout_of(cfg);
  wrong.markers[1].center[0] -= 0.06;
  try {
    calibrate_table_pose_markers({img}, wrong, calibration_of(cfg).intrinsics, 1.0);
    FAIL() << "a wrong marker layout was accepted";
  } catch (const CalibrationError& e) {
    const std::string what = e.what();
    std::printf("refused: %s\n", what.c_str());
    EXPECT_NE(what.find("refused"), std::string::npos);
    EXPECT_NE(what.find("exceeds the bound of 1.000 px"), std::string::npos);
  }
  // Too few markers in view: markers hidden one by one (a grey box over each one's projected
  // corners), the rest of the frame untouched. Three of four still give the pose; two are refused
  // with the count (at least 3 are needed).
  const MarkerLayout layout = layout_of(cfg);
  cv::Mat hidden = img.clone();
  auto hide = [&](std::size_t k) {
    const auto c3 = layout.corners(layout.markers[k]);
    const auto px = camera.project({c3.begin(), c3.end()});
    std::vector<cv::Point> pts;
    for (const auto& p : px) pts.emplace_back(static_cast<int>(std::lround(p.x)), static_cast<int>(std::lround(p.y)));
    const cv::Rect box = cv::boundingRect(pts);
    const cv::Rect grown(box.x - 8, box.y - 8, box.width + 16, box.height + 16);
    hidden(grown & cv::Rect(0, 0, hidden.cols, hidden.rows)).setTo(cv::Scalar(128, 128, 128));
  };
  hide(0);
  const auto three = calibrate_table_pose_markers({hidden}, layout, calibration_of(cfg).intrinsics, 1.0);
  EXPECT_EQ(three.marker_ids, (std::vector<int>{layout.markers[1].id, layout.markers[2].id, layout.markers[3].id}));
  hide(1);
  try {
    calibrate_table_pose_markers({hidden}, layout, calibration_of(cfg).intrinsics, 1.0);
    FAIL() << "two markers of four were accepted";
  } catch (const CalibrationError& e) {
    const std::string what = e.what();
    std::printf("refused: %s\n", what.c_str());
    EXPECT_NE(what.find("found 2 of the layout's 4 markers"), std::string::npos) << what;
    EXPECT_NE(what.find("at least 3 are needed"), std::string::npos) << what;
  }
  // Correspondences that cannot fit one pose.
  std::vector<cv::Point3d> pts{{-0.9, -0.5, 0}, {0.9, -0.5, 0}, {0.9, 0.5, 0}, {-0.9, 0.5, 0}, {0, 0, 0}};
  auto px = camera.project(pts);
  px[4] += cv::Point2d(25, -20);
  EXPECT_THROW(calibrate_table_pose_points(pts, px, calibration_of(cfg).intrinsics, 1.0), CalibrationError);
  EXPECT_THROW(calibrate_table_pose_points({pts.begin(), pts.begin() + 3}, {px.begin(), px.begin() + 3},
                                           calibration_of(cfg).intrinsics),
               CalibrationError);
}

// A synthetic chessboard view through a distorted pinhole camera: every pixel's ray (undistorted
// point by point) meets the board plane; 3x3 supersampling anti-aliases the edges.
// The board's grey level at board coordinates (bx, by) [m].
using BoardTexture = std::function<double(double bx, double by)>;

cv::Mat render_board(const Intrinsics& in, const cv::Vec3d& rvec, const cv::Vec3d& tvec, const BoardTexture& texture) {
  constexpr int kS = 3;
  // The rays of every sub-pixel, computed once (same intrinsics for every view).
  static std::vector<cv::Point2d> norm;
  if (norm.empty()) {
    std::vector<cv::Point2d> px;
    px.reserve(static_cast<std::size_t>(in.width * in.height * kS * kS));
    for (int v = 0; v < in.height; ++v)
      for (int u = 0; u < in.width; ++u)
        for (int a = 0; a < kS; ++a)
          for (int b = 0; b < kS; ++b) px.emplace_back(u + (b + 0.5) / kS - 0.5, v + (a + 0.5) / kS - 0.5);
    cv::undistortPoints(px, norm, cv::Mat(in.camera_matrix()), in.distortion_mat(), cv::noArray(), cv::noArray(),
                        cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 40, 1e-12));
  }
  cv::Matx33d R;
  cv::Rodrigues(rvec, R);
  const cv::Vec3d n(R(0, 2), R(1, 2), R(2, 2));
  cv::Mat img(in.height, in.width, CV_8U);
  std::size_t i = 0;
  for (int v = 0; v < in.height; ++v)
    for (int u = 0; u < in.width; ++u) {
      double sum = 0;
      for (int k = 0; k < kS * kS; ++k, ++i) {
        const cv::Vec3d d(norm[i].x, norm[i].y, 1.0);
        const double s = n.dot(tvec) / n.dot(d);
        const cv::Vec3d b = R.t() * (s * d - tvec);
        sum += texture(b[0], b[1]);
      }
      img.at<std::uint8_t>(v, u) = cv::saturate_cast<std::uint8_t>(sum / (kS * kS));
    }
  return img;
}

cv::Mat render_chessboard(const Intrinsics& in, const cv::Vec3d& rvec, const cv::Vec3d& tvec, int sq_x, int sq_y,
                          double square) {
  // sq_x x sq_y squares, the inner corner (0, 0) at the origin, a white margin of one square.
  return render_board(in, rvec, tvec, [=](double bx, double by) {
    const int cx = static_cast<int>(std::floor(bx / square)), cy = static_cast<int>(std::floor(by / square));
    if (cx >= -1 && cy >= -1 && cx <= sq_x - 2 && cy <= sq_y - 2) return ((cx + cy) & 1) ? 200.0 : 30.0;
    if (cx < -2 || cy < -2 || cx > sq_x - 1 || cy > sq_y - 1) return 110.0;
    return 200.0;
  });
}

// Views tilted around a board centre (cx, cy) [m] at 0.75 m: rx, ry, rz, offset x, y.
const std::vector<std::array<double, 5>> kViews{
    {0.0, 0.0, 0.0, 0.0, 0.0},     {0.45, 0.0, 0.1, -0.1, 0.05}, {-0.45, 0.1, -0.1, 0.1, -0.05},
    {0.0, 0.5, 0.2, 0.12, 0.08},   {0.1, -0.5, -0.2, -0.12, -0.08}, {0.35, 0.35, 0.5, 0.0, 0.1},
    {-0.35, -0.3, -0.4, 0.05, -0.1}, {0.2, -0.25, 1.2, -0.15, 0.1},
    {0.3, 0.2, 0.0, 0.2, 0.15},    {-0.3, 0.2, 0.1, -0.2, 0.15}, {0.3, -0.2, -0.1, 0.2, -0.15},
    {-0.3, -0.2, 0.0, -0.2, -0.15}};

void view_pose(const std::array<double, 5>& p, double bx, double by, cv::Vec3d& rvec, cv::Vec3d& tvec) {
  cv::Matx33d R;
  rvec = cv::Vec3d(p[0], p[1], p[2]);
  cv::Rodrigues(rvec, R);
  tvec = cv::Vec3d(p[3], p[4], 0.75) - R * cv::Vec3d(bx, by, 0.0);
}

TEST(Calibration, IntrinsicsFromChArUcoViews) {
  const auto cfg = sim_camera();
  const Intrinsics truth = calibration_of(cfg).intrinsics;
  BoardConfig board;
  board.type = "charuco";
  board.squares_x = 9;
  board.squares_y = 7;
  board.square_size = 0.04;
  board.marker_size = 0.03;
  // The board's own picture at 4000 px/m, looked up in board coordinates.
  const auto dict = cv::aruco::getPredefinedDictionary(aruco_dictionary_id(board.dictionary));
  const auto charuco = cv::aruco::CharucoBoard::create(board.squares_x, board.squares_y, 0.04f, 0.03f, dict);
  // 9 x 7 squares of 4 cm: the same extent as the chessboard above.
  constexpr double kPpm = 4000.0;
  cv::Mat picture;
  charuco->draw(cv::Size(static_cast<int>(9 * 0.04 * kPpm), static_cast<int>(7 * 0.04 * kPpm)), picture, 0, 1);
  const BoardTexture texture = [&](double bx, double by) {
    const int u = static_cast<int>(std::floor(bx * kPpm)), v = static_cast<int>(std::floor(by * kPpm));
    if (u < 0 || v < 0 || u >= picture.cols || v >= picture.rows) return 230.0;
    return 20.0 + 0.8 * picture.at<std::uint8_t>(v, u);
  };
  std::vector<cv::Mat> views;
  for (const auto& p : kViews) {
    cv::Vec3d rvec, tvec;
    view_pose(p, 0.18, 0.14, rvec, tvec);
    cv::Mat grey = render_board(truth, rvec, tvec, texture), bgr;
    cv::cvtColor(grey, bgr, cv::COLOR_GRAY2BGR);
    views.push_back(bgr);
  }
  const auto r = calibrate_intrinsics(views, board, 1.0);
  const auto& in = r.intrinsics;
  std::printf("ChArUco intrinsics from %d views (%d corners): RMS %.3f px; fx %.2f [%.2f] fy %.2f [%.2f] cx %.2f "
              "[%.2f] cy %.2f [%.2f] k1 %.4f [%.4f]\n",
              r.views_used, r.points_used, r.rms_px, in.fx, truth.fx, in.fy, truth.fy, in.cx, truth.cx, in.cy,
              truth.cy, in.distortion[0], truth.distortion[0]);
  EXPECT_GE(r.views_used, 10);
  EXPECT_LT(r.rms_px, 0.3);
  EXPECT_NEAR(in.fx, truth.fx, 0.01 * truth.fx);
  EXPECT_NEAR(in.fy, truth.fy, 0.01 * truth.fy);
  EXPECT_NEAR(in.cx, truth.cx, 3.0);
  EXPECT_NEAR(in.cy, truth.cy, 3.0);
  EXPECT_NEAR(in.distortion[0], truth.distortion[0], 0.02);
}

TEST(Calibration, IntrinsicsFromChessboardViews) {
  const auto cfg = sim_camera();
  const Intrinsics truth = calibration_of(cfg).intrinsics;
  BoardConfig board;
  board.squares_x = 9;
  board.squares_y = 7;
  board.square_size = 0.04;
  // Inner corners run from (0, 0) to (7, 5) squares; views tilted around the board's centre.
  std::vector<cv::Mat> views;
  for (const auto& p : kViews) {
    cv::Vec3d rvec, tvec;
    view_pose(p, 0.5 * 7 * 0.04, 0.5 * 5 * 0.04, rvec, tvec);
    views.push_back(render_chessboard(truth, rvec, tvec, board.squares_x, board.squares_y, board.square_size));
  }
  const auto r = calibrate_intrinsics(views, board, 0.5);
  const auto& in = r.intrinsics;
  std::printf("intrinsics from %d views (%d corners): RMS %.3f px; fx %.2f [%.2f] fy %.2f [%.2f] cx %.2f [%.2f] "
              "cy %.2f [%.2f] k1 %.4f [%.4f] k2 %.4f [%.4f]\n",
              r.views_used, r.points_used, r.rms_px, in.fx, truth.fx, in.fy, truth.fy, in.cx, truth.cx, in.cy,
              truth.cy, in.distortion[0], truth.distortion[0], in.distortion[1], truth.distortion[1]);
  EXPECT_EQ(r.views_used, static_cast<int>(kViews.size()));
  EXPECT_LT(r.rms_px, 0.2);
  EXPECT_NEAR(in.fx, truth.fx, 0.01 * truth.fx);
  EXPECT_NEAR(in.fy, truth.fy, 0.01 * truth.fy);
  EXPECT_NEAR(in.cx, truth.cx, 3.0);
  EXPECT_NEAR(in.cy, truth.cy, 3.0);
  EXPECT_NEAR(in.distortion[0], truth.distortion[0], 0.02);
  // Projections with the recovered intrinsics agree over the image (what matters for tracking).
  std::vector<cv::Point3d> rays;
  for (double x = -0.5; x <= 0.5; x += 0.1)
    for (double y = -0.38; y <= 0.38; y += 0.095) rays.emplace_back(x, y, 1.0);
  std::vector<cv::Point2d> a, b;
  const cv::Vec3d zero(0, 0, 0);
  cv::projectPoints(rays, zero, zero, cv::Mat(truth.camera_matrix()), truth.distortion_mat(), a);
  cv::projectPoints(rays, zero, zero, cv::Mat(in.camera_matrix()), in.distortion_mat(), b);
  double worst = 0;
  for (std::size_t i = 0; i < a.size(); ++i) worst = std::max(worst, std::hypot(a[i].x - b[i].x, a[i].y - b[i].y));
  std::printf("largest projection difference over the image: %.3f px\n", worst);
  EXPECT_LT(worst, 1.0);
  // A bound the data cannot meet is refused, and too few views are refused.
  try {
    calibrate_intrinsics(views, board, 0.05);
    FAIL() << "an RMS above the bound was accepted";
  } catch (const CalibrationError& e) {
    std::printf("refused: %s\n", e.what());
    EXPECT_NE(std::string(e.what()).find("exceeds the bound"), std::string::npos);
  }
  EXPECT_THROW(calibrate_intrinsics({views[0], views[1]}, board, 1.0), CalibrationError);
}

TEST(Calibration, FileRoundTripAndErrors) {
  const auto cfg = sim_camera();
  Calibration c;
  c = calibration_of(cfg);
  c.pose_rms_px = 0.123;
  c.pose_points = 16;
  c.method = "markers";
  const std::string path = std::filesystem::temp_directory_path() / "vision_calibration_roundtrip.yaml";
  save_calibration(path, c);
  const Calibration back = load_calibration(path);
  EXPECT_EQ(back.method, "markers");
  EXPECT_EQ(back.intrinsics.width, 640);
  EXPECT_DOUBLE_EQ(back.intrinsics.fy, cfg.fy);
  EXPECT_DOUBLE_EQ(back.intrinsics.distortion[2], cfg.distortion[2]);
  ASSERT_TRUE(back.table_pose.has_value());
  for (int i = 0; i < 3; ++i) {
    EXPECT_DOUBLE_EQ(back.table_pose->rvec[static_cast<std::size_t>(i)], c.table_pose->rvec[static_cast<std::size_t>(i)]);
    EXPECT_DOUBLE_EQ(back.table_pose->tvec[static_cast<std::size_t>(i)], c.table_pose->tvec[static_cast<std::size_t>(i)]);
    EXPECT_NEAR(back.table_pose->camera_position()[i], cfg.position[static_cast<std::size_t>(i)], 1e-12);
  }
  std::filesystem::remove(path);
  // Without a pose (to be found from the markers at start); unknown keys name the file and key.
  const auto no_pose = config::load_config_string<Calibration>(
      "intrinsics: {width: 640, height: 480, fx: 530, fy: 531, cx: 320, cy: 240}\n", "cal.yaml");
  EXPECT_FALSE(no_pose.table_pose.has_value());
  try {
    config::load_config_string<Calibration>(
        "intrinsics: {width: 640, height: 480, fx: 530, fy: 531, cx: 320, cy: 240, fz: 1}\n", "cal.yaml");
    FAIL();
  } catch (const config::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("cal.yaml"), std::string::npos);
    EXPECT_EQ(e.key(), "intrinsics.fz");
  }
}

}  // namespace
}  // namespace airhockey::vision
