#include "vision/calibration.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include <opencv2/aruco.hpp>
#include <opencv2/aruco/charuco.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "config/config.hpp"

namespace airhockey::vision {

using config::Range;

namespace {

const std::map<std::string, int>& dictionaries() {
  static const std::map<std::string, int> d = {
      {"DICT_4X4_50", cv::aruco::DICT_4X4_50},     {"DICT_4X4_100", cv::aruco::DICT_4X4_100},
      {"DICT_4X4_250", cv::aruco::DICT_4X4_250},   {"DICT_5X5_50", cv::aruco::DICT_5X5_50},
      {"DICT_5X5_100", cv::aruco::DICT_5X5_100},   {"DICT_6X6_50", cv::aruco::DICT_6X6_50},
      {"DICT_6X6_250", cv::aruco::DICT_6X6_250},   {"DICT_ARUCO_ORIGINAL", cv::aruco::DICT_ARUCO_ORIGINAL}};
  return d;
}

std::vector<std::string> dictionary_names() {
  std::vector<std::string> names;
  for (const auto& d : dictionaries()) names.push_back(d.first);
  return names;
}

std::string fmt(double v, int precision = 3) {
  std::ostringstream s;
  s.precision(precision);
  s << std::fixed << v;
  return s.str();
}

std::string num(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

template <std::size_t N>
std::string list(const std::array<double, N>& a) {
  std::string s = "[";
  for (std::size_t i = 0; i < N; ++i) s += (i ? ", " : "") + num(a[i]);
  return s + "]";
}

// Reprojection errors of a pose over its correspondences.
void reprojection(const std::vector<cv::Point3d>& obj, const std::vector<cv::Point2d>& img,
                  const cv::Mat& rvec, const cv::Mat& tvec, const Intrinsics& in, double& rms, double& max) {
  std::vector<cv::Point2d> proj;
  cv::projectPoints(obj, rvec, tvec, cv::Mat(in.camera_matrix()), in.distortion_mat(), proj);
  double sum = 0.0;
  max = 0.0;
  for (std::size_t i = 0; i < obj.size(); ++i) {
    const double e = std::hypot(proj[i].x - img[i].x, proj[i].y - img[i].y);
    sum += e * e;
    max = std::max(max, e);
  }
  rms = obj.empty() ? 0.0 : std::sqrt(sum / static_cast<double>(obj.size()));
}

}  // namespace

int aruco_dictionary_id(const std::string& name) {
  const auto it = dictionaries().find(name);
  if (it == dictionaries().end()) throw std::invalid_argument("unknown ArUco dictionary '" + name + "'");
  return it->second;
}

cv::Mat Intrinsics::distortion_mat() const {
  cv::Mat d(1, 5, CV_64F);
  for (int i = 0; i < 5; ++i) d.at<double>(i) = distortion[static_cast<std::size_t>(i)];
  return d;
}

cv::Matx33d TablePose::rotation() const {
  cv::Matx33d R;
  cv::Rodrigues(cv::Vec3d(rvec[0], rvec[1], rvec[2]), R);
  return R;
}

cv::Vec3d TablePose::camera_position() const { return -(rotation().t() * translation()); }

std::array<double, 3> TablePose::camera_rpy() const {
  // R_table_cam = R^T = Rz(yaw) Ry(pitch) Rx(roll).
  const cv::Matx33d M = rotation().t();
  const double pitch = std::asin(std::clamp(-M(2, 0), -1.0, 1.0));
  const double roll = std::atan2(M(2, 1), M(2, 2));
  const double yaw = std::atan2(M(1, 0), M(0, 0));
  return {roll, pitch, yaw};
}

TablePose TablePose::from_camera_position_rpy(const std::array<double, 3>& p, const std::array<double, 3>& rpy) {
  const double cr = std::cos(rpy[0]), sr = std::sin(rpy[0]), cp = std::cos(rpy[1]), sp = std::sin(rpy[1]);
  const double cy = std::cos(rpy[2]), sy = std::sin(rpy[2]);
  const cv::Matx33d Rx(1, 0, 0, 0, cr, -sr, 0, sr, cr), Ry(cp, 0, sp, 0, 1, 0, -sp, 0, cp),
      Rz(cy, -sy, 0, sy, cy, 0, 0, 0, 1);
  const cv::Matx33d R = (Rz * Ry * Rx).t();
  const cv::Vec3d t = -(R * cv::Vec3d(p[0], p[1], p[2]));
  cv::Vec3d r;
  cv::Rodrigues(R, r);
  TablePose pose;
  pose.rvec = {r[0], r[1], r[2]};
  pose.tvec = {t[0], t[1], t[2]};
  return pose;
}

void read_config(config::Node& n, Intrinsics& c) {
  n.required("width", c.width, Range{16, 8192});
  n.required("height", c.height, Range{16, 8192});
  n.required("fx", c.fx, Range{1.0, 1e6});
  n.required("fy", c.fy, Range{1.0, 1e6});
  n.required("cx", c.cx, Range{-1e4, 1e4});
  n.required("cy", c.cy, Range{-1e4, 1e4});
  n.optional("distortion", c.distortion, Range{-100.0, 100.0});
}

void read_config(config::Node& n, TablePose& c) {
  n.required("rvec", c.rvec, Range{-7.0, 7.0});
  n.required("tvec", c.tvec, Range{-100.0, 100.0});
}

void read_config(config::Node& n, Calibration& c) {
  n.required("intrinsics", c.intrinsics);
  n.optional("table_pose", c.table_pose);
  n.optional("intrinsics_rms_px", c.intrinsics_rms_px, Range{0.0, 1e6});
  n.optional("pose_rms_px", c.pose_rms_px, Range{0.0, 1e6});
  n.optional("pose_points", c.pose_points, Range{0, 1e9});
  n.optional("method", c.method, config::OneOf{{"config", "chessboard", "charuco", "markers", "points"}});
}

Calibration load_calibration(const std::string& path) { return config::load_config_file<Calibration>(path); }

void save_calibration(const std::string& path, const Calibration& c) {
  std::ofstream out(path);
  if (!out) throw std::runtime_error("cannot write calibration file " + path);
  const auto& in = c.intrinsics;
  out << "# Camera calibration for airhockey-vision (written by airhockey-vision-calibrate).\n"
      << "# Table frame: origin at the table centre, x towards the opponent, z up.\n"
      << "# x_cam = R(rvec) x_table + tvec; pixels with centres at integers; distortion k1 k2 p1 p2 k3.\n"
      << "method: " << c.method << "\n"
      << "intrinsics:\n"
      << "  width: " << in.width << "\n  height: " << in.height << "\n"
      << "  fx: " << num(in.fx) << "\n  fy: " << num(in.fy) << "\n"
      << "  cx: " << num(in.cx) << "\n  cy: " << num(in.cy) << "\n"
      << "  distortion: " << list(in.distortion) << "\n"
      << "intrinsics_rms_px: " << num(c.intrinsics_rms_px) << "\n";
  if (c.table_pose) {
    const auto pos = c.table_pose->camera_position();
    const auto rpy = c.table_pose->camera_rpy();
    out << "# camera centre in the table frame: [" << fmt(pos[0], 4) << ", " << fmt(pos[1], 4) << ", "
        << fmt(pos[2], 4) << "] m, rpy [" << fmt(rpy[0], 5) << ", " << fmt(rpy[1], 5) << ", " << fmt(rpy[2], 5)
        << "] rad\n"
        << "table_pose:\n"
        << "  rvec: " << list(c.table_pose->rvec) << "\n"
        << "  tvec: " << list(c.table_pose->tvec) << "\n"
        << "pose_rms_px: " << num(c.pose_rms_px) << "\n"
        << "pose_points: " << c.pose_points << "\n";
  }
  if (!out) throw std::runtime_error("failed writing calibration file " + path);
}

void read_config(config::Node& n, BoardConfig& c) {
  n.optional("type", c.type, config::OneOf{{"chessboard", "charuco"}});
  n.optional("squares_x", c.squares_x, Range{3, 100});
  n.optional("squares_y", c.squares_y, Range{3, 100});
  n.optional("square_size", c.square_size, Range{1e-4, 10.0});
  n.optional("marker_size", c.marker_size, Range{1e-4, 10.0});
  n.optional("dictionary", c.dictionary, config::OneOf{dictionary_names()});
}

void read_config(config::Node& n, MarkerPlacement& c) {
  n.required("id", c.id, Range{0, 1000});
  n.required("center", c.center, Range{-10.0, 10.0});
  n.optional("z", c.z, Range{-1.0, 1.0});
}

void read_config(config::Node& n, MarkerLayout& c) {
  n.optional("dictionary", c.dictionary, config::OneOf{dictionary_names()});
  n.optional("marker_size", c.marker_size, Range{0.005, 2.0});
  n.optional("markers", c.markers);
  std::set<int> ids;
  for (const auto& m : c.markers)
    if (!ids.insert(m.id).second) n.fail("markers", "marker id " + std::to_string(m.id) + " appears twice");
}

std::array<cv::Point3d, 4> MarkerLayout::corners(const MarkerPlacement& m) const {
  const double h = 0.5 * marker_size, x = m.center[0], y = m.center[1];
  return {cv::Point3d(x - h, y + h, m.z), cv::Point3d(x + h, y + h, m.z), cv::Point3d(x + h, y - h, m.z),
          cv::Point3d(x - h, y - h, m.z)};
}

IntrinsicsResult calibrate_intrinsics(const std::vector<cv::Mat>& images, const BoardConfig& board,
                                      double max_rms_px, int min_views) {
  if (images.empty()) throw CalibrationError("intrinsic calibration: no images given");
  const cv::Size size = images.front().size();
  for (const auto& im : images)
    if (im.size() != size) throw CalibrationError("intrinsic calibration: the images differ in size");
  cv::Mat K = cv::Mat::eye(3, 3, CV_64F), dist = cv::Mat::zeros(1, 5, CV_64F);
  std::vector<cv::Mat> rvecs, tvecs;
  // k3 stays 0: with a few views of a flat board it is poorly observable and trades off with k1/k2.
  const int flags = cv::CALIB_FIX_K3;
  IntrinsicsResult result;
  double rms = 0.0;
  if (board.type == "chessboard") {
    const cv::Size inner(board.squares_x - 1, board.squares_y - 1);
    std::vector<cv::Point3f> grid;
    for (int r = 0; r < inner.height; ++r)
      for (int c = 0; c < inner.width; ++c)
        grid.emplace_back(static_cast<float>(c * board.square_size), static_cast<float>(r * board.square_size), 0.0f);
    std::vector<std::vector<cv::Point3f>> object_points;
    std::vector<std::vector<cv::Point2f>> image_points;
    for (const auto& im : images) {
      cv::Mat grey;
      if (im.channels() == 3) cv::cvtColor(im, grey, cv::COLOR_BGR2GRAY);
      else grey = im;
      std::vector<cv::Point2f> corners;
      if (!cv::findChessboardCorners(grey, inner, corners,
                                     cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE))
        continue;
      cv::cornerSubPix(grey, corners, cv::Size(5, 5), cv::Size(-1, -1),
                       cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 50, 1e-3));
      image_points.push_back(corners);
      object_points.push_back(grid);
      result.points_used += static_cast<int>(corners.size());
    }
    result.views_used = static_cast<int>(image_points.size());
    if (result.views_used < min_views)
      throw CalibrationError("intrinsic calibration: the " + std::to_string(inner.width) + "x" +
                             std::to_string(inner.height) + " chessboard was found in " +
                             std::to_string(result.views_used) + " of " + std::to_string(images.size()) +
                             " images; at least " + std::to_string(min_views) + " are needed");
    rms = cv::calibrateCamera(object_points, image_points, size, K, dist, rvecs, tvecs, flags);
  } else if (board.type == "charuco") {
    const auto dict = cv::aruco::getPredefinedDictionary(aruco_dictionary_id(board.dictionary));
    const auto charuco = cv::aruco::CharucoBoard::create(board.squares_x, board.squares_y,
                                                         static_cast<float>(board.square_size),
                                                         static_cast<float>(board.marker_size), dict);
    std::vector<cv::Mat> all_corners, all_ids;
    for (const auto& im : images) {
      std::vector<std::vector<cv::Point2f>> corners;
      std::vector<int> ids;
      cv::aruco::detectMarkers(im, dict, corners, ids);
      if (ids.size() < 4) continue;
      cv::Mat ch_corners, ch_ids;
      const int n = cv::aruco::interpolateCornersCharuco(corners, ids, im, charuco, ch_corners, ch_ids);
      if (n < 6) continue;
      all_corners.push_back(ch_corners);
      all_ids.push_back(ch_ids);
      result.points_used += n;
    }
    result.views_used = static_cast<int>(all_corners.size());
    if (result.views_used < min_views)
      throw CalibrationError("intrinsic calibration: the ChArUco board was found in " +
                             std::to_string(result.views_used) + " of " + std::to_string(images.size()) +
                             " images; at least " + std::to_string(min_views) + " are needed");
    rms = cv::aruco::calibrateCameraCharuco(all_corners, all_ids, charuco, size, K, dist, rvecs, tvecs, flags);
  } else {
    throw CalibrationError("intrinsic calibration: unknown board type '" + board.type + "'");
  }
  if (!std::isfinite(rms) || rms > max_rms_px)
    throw CalibrationError("intrinsic calibration refused: RMS reprojection error " + fmt(rms) +
                           " px exceeds the bound of " + fmt(max_rms_px) + " px (" +
                           std::to_string(result.views_used) + " views); check the board size and the images");
  result.rms_px = rms;
  auto& in = result.intrinsics;
  in.width = size.width;
  in.height = size.height;
  in.fx = K.at<double>(0, 0);
  in.fy = K.at<double>(1, 1);
  in.cx = K.at<double>(0, 2);
  in.cy = K.at<double>(1, 2);
  for (int i = 0; i < 5; ++i) in.distortion[static_cast<std::size_t>(i)] = dist.at<double>(i);
  return result;
}

PoseResult calibrate_table_pose_points(const std::vector<cv::Point3d>& table_points,
                                       const std::vector<cv::Point2d>& pixels, const Intrinsics& intrinsics,
                                       double max_rms_px) {
  if (table_points.size() != pixels.size())
    throw CalibrationError("table pose: " + std::to_string(table_points.size()) + " table points but " +
                           std::to_string(pixels.size()) + " pixels");
  if (table_points.size() < 4)
    throw CalibrationError("table pose: at least 4 correspondences are needed, got " +
                           std::to_string(table_points.size()));
  for (std::size_t i = 0; i < pixels.size(); ++i)
    if (!std::isfinite(pixels[i].x) || !std::isfinite(pixels[i].y) || !std::isfinite(table_points[i].x) ||
        !std::isfinite(table_points[i].y) || !std::isfinite(table_points[i].z))
      throw CalibrationError("table pose: correspondence " + std::to_string(i) + " is not finite");
  const cv::Mat K(intrinsics.camera_matrix());
  const cv::Mat dist = intrinsics.distortion_mat();
  cv::Mat rvec, tvec;
  // A planar target (every point at one height) has a closed-form start (IPPE); refine with
  // Levenberg-Marquardt over all points.
  bool planar = true;
  for (const auto& p : table_points) planar = planar && std::abs(p.z - table_points.front().z) < 1e-9;
  bool ok = false;
  try {
    ok = cv::solvePnP(table_points, pixels, K, dist, rvec, tvec, false,
                      planar ? cv::SOLVEPNP_IPPE : cv::SOLVEPNP_ITERATIVE);
    if (ok) cv::solvePnPRefineLM(table_points, pixels, K, dist, rvec, tvec);
  } catch (const cv::Exception& e) {
    throw CalibrationError(std::string("table pose: OpenCV could not solve the pose: ") + e.what());
  }
  if (!ok) throw CalibrationError("table pose: no pose fits the correspondences (collinear points?)");
  PoseResult r;
  reprojection(table_points, pixels, rvec, tvec, intrinsics, r.rms_px, r.max_px);
  r.points = static_cast<int>(table_points.size());
  for (int i = 0; i < 3; ++i) {
    r.pose.rvec[static_cast<std::size_t>(i)] = rvec.at<double>(i);
    r.pose.tvec[static_cast<std::size_t>(i)] = tvec.at<double>(i);
  }
  // The table must lie in front of the camera.
  if (!(r.pose.tvec[2] > 0.0))
    throw CalibrationError("table pose: the solved table lies behind the camera (tz = " + fmt(r.pose.tvec[2]) + " m)");
  if (!std::isfinite(r.rms_px) || r.rms_px > max_rms_px)
    throw CalibrationError("table pose refused: RMS reprojection error " + fmt(r.rms_px) + " px (largest " +
                           fmt(r.max_px) + " px over " + std::to_string(r.points) +
                           " points) exceeds the bound of " + fmt(max_rms_px) +
                           " px; check the measured corners or the marker layout");
  return r;
}

PoseResult calibrate_table_pose_markers(const std::vector<cv::Mat>& images, const MarkerLayout& layout,
                                        const Intrinsics& intrinsics, double max_rms_px, int min_markers) {
  if (images.empty()) throw CalibrationError("table pose: no images given");
  const auto dict = cv::aruco::getPredefinedDictionary(aruco_dictionary_id(layout.dictionary));
  auto params = cv::aruco::DetectorParameters::create();
  params->cornerRefinementMethod = cv::aruco::CORNER_REFINE_SUBPIX;
  params->cornerRefinementWinSize = 4;
  params->cornerRefinementMinAccuracy = 0.01;
  std::map<int, const MarkerPlacement*> by_id;
  for (const auto& m : layout.markers) by_id[m.id] = &m;
  std::vector<cv::Point3d> obj;
  std::vector<cv::Point2d> img;
  std::set<int> found;
  for (const auto& im : images) {
    if (im.cols != intrinsics.width || im.rows != intrinsics.height)
      throw CalibrationError("table pose: image " + std::to_string(im.cols) + "x" + std::to_string(im.rows) +
                             " does not match the intrinsics' " + std::to_string(intrinsics.width) + "x" +
                             std::to_string(intrinsics.height));
    std::vector<std::vector<cv::Point2f>> corners;
    std::vector<int> ids;
    cv::aruco::detectMarkers(im, dict, corners, ids, params);
    for (std::size_t i = 0; i < ids.size(); ++i) {
      const auto it = by_id.find(ids[i]);
      if (it == by_id.end()) continue;
      const auto c3 = layout.corners(*it->second);
      for (int k = 0; k < 4; ++k) {
        obj.push_back(c3[static_cast<std::size_t>(k)]);
        img.emplace_back(corners[i][static_cast<std::size_t>(k)].x, corners[i][static_cast<std::size_t>(k)].y);
      }
      found.insert(ids[i]);
    }
  }
  if (static_cast<int>(found.size()) < min_markers)
    throw CalibrationError("table pose: found " + std::to_string(found.size()) + " of the layout's " +
                           std::to_string(layout.markers.size()) + " markers (" + layout.dictionary +
                           "); at least " + std::to_string(min_markers) + " are needed");
  PoseResult r = calibrate_table_pose_points(obj, img, intrinsics, max_rms_px);
  r.marker_ids.assign(found.begin(), found.end());
  return r;
}

}  // namespace airhockey::vision
