#include "camera_model/camera_model.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <stdexcept>

#include <opencv2/aruco.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "config/config.hpp"

namespace airhockey::camera_model {

using config::Range;

namespace {

const std::map<std::string, int>& dictionaries() {
  static const std::map<std::string, int> d = {
      {"DICT_4X4_50", cv::aruco::DICT_4X4_50},   {"DICT_4X4_100", cv::aruco::DICT_4X4_100},
      {"DICT_5X5_50", cv::aruco::DICT_5X5_50},   {"DICT_6X6_50", cv::aruco::DICT_6X6_50},
      {"DICT_ARUCO_ORIGINAL", cv::aruco::DICT_ARUCO_ORIGINAL}};
  return d;
}

constexpr int kSuper = 4;        // supersampling of the static background
constexpr int kSubpixelBits = 4; // fixed-point fraction bits for OpenCV's polygon fill
constexpr double kSubpixelScale = 1 << kSubpixelBits;

// Table geometry drawn by the camera (matches the physics model).
constexpr double kHalfLength = 0.974, kHalfWidth = 0.519, kRim = 0.1, kRimTop = 0.04;
constexpr double kGoalHalfWidth = 0.125;
constexpr double kPuckRadius = 0.03165, kMalletRadius = 0.04815;

cv::Matx33d rpy_matrix(double r, double p, double y) {
  const double cr = std::cos(r), sr = std::sin(r), cp = std::cos(p), sp = std::sin(p);
  const double cy = std::cos(y), sy = std::sin(y);
  const cv::Matx33d Rx(1, 0, 0, 0, cr, -sr, 0, sr, cr);
  const cv::Matx33d Ry(cp, 0, sp, 0, 1, 0, -sp, 0, cp);
  const cv::Matx33d Rz(cy, -sy, 0, sy, cy, 0, 0, 0, 1);
  return Rz * Ry * Rx;
}

std::vector<cv::Point> to_fixed(const std::vector<cv::Point2d>& pts, double scale, double offset_x,
                                double offset_y) {
  // Pixel (u, v) of the target image -> fixed-point coordinates in an image `scale` times
  // larger whose pixel centres sit at integers: u' = (u + 0.5) scale - 0.5.
  std::vector<cv::Point> out;
  out.reserve(pts.size());
  for (const auto& p : pts)
    out.emplace_back(static_cast<int>(std::lround(((p.x + 0.5) * scale - 0.5 - offset_x) * kSubpixelScale)),
                     static_cast<int>(std::lround(((p.y + 0.5) * scale - 0.5 - offset_y) * kSubpixelScale)));
  return out;
}

}  // namespace

void read_config(config::Node& n, MarkerConfig& c) {
  n.required("id", c.id, Range{0, 1000});
  n.required("center", c.center, Range{-5.0, 5.0});
  n.optional("z", c.z, Range{-1.0, 1.0});
}

void read_config(config::Node& n, CameraConfig& c) {
  n.optional("width", c.width, Range{64, 4096});
  n.optional("height", c.height, Range{48, 4096});
  n.optional("fx", c.fx, Range{10.0, 1e5});
  n.optional("fy", c.fy, Range{10.0, 1e5});
  n.optional("cx", c.cx);
  n.optional("cy", c.cy);
  n.optional("distortion", c.distortion, Range{-5.0, 5.0});
  n.optional("position", c.position, Range{-10.0, 10.0});
  n.optional("rpy", c.rpy, Range{-7.0, 7.0});
  n.optional("rate_hz", c.rate_hz, Range{1.0, 1000.0});
  n.optional("exposure_s", c.exposure_s, Range{0.0, 0.1});
  n.optional("noise_std", c.noise_std, Range{0.0, 50.0});
  n.optional("lighting_variation", c.lighting_variation, Range{0.0, 0.5});
  n.optional("lighting_gradient", c.lighting_gradient, Range{0.0, 0.8});
  std::vector<std::string> names;
  for (const auto& d : dictionaries()) names.push_back(d.first);
  n.optional("aruco_dictionary", c.aruco_dictionary, config::OneOf{names});
  n.optional("marker_size", c.marker_size, Range{0.01, 1.0});
  n.optional("markers", c.markers);
  n.optional("puck_bgr", c.puck_bgr, Range{0, 255});
  n.optional("mallet_bgr", c.mallet_bgr, Range{0, 255});
  n.optional("table_bgr", c.table_bgr, Range{0, 255});
  n.optional("puck_top_z", c.puck_top_z, Range{0.0, 0.1});
  n.optional("mallet_top_z", c.mallet_top_z, Range{0.0, 0.2});
  std::int64_t seed = static_cast<std::int64_t>(c.seed);
  n.optional("seed", seed, Range{0.0, 9e15});
  c.seed = static_cast<std::uint64_t>(seed);
}

CameraConfig load_camera_config(const std::string& path) {
  return config::load_config_file<CameraConfig>(path);
}

CameraModel::CameraModel(const CameraConfig& config) : config_(config), rng_(config.seed) {
  if (config.width < 64 || config.height < 48 || !(config.fx > 0) || !(config.fy > 0))
    throw std::invalid_argument("CameraModel: invalid image size or focal length");
  const auto dict_it = dictionaries().find(config.aruco_dictionary);
  if (dict_it == dictionaries().end())
    throw std::invalid_argument("CameraModel: unknown ArUco dictionary " + config.aruco_dictionary);
  const auto dict = cv::aruco::getPredefinedDictionary(dict_it->second);
  for (const auto& m : config.markers)
    if (m.id < 0 || m.id >= dict->bytesList.rows)
      throw std::invalid_argument("CameraModel: marker id " + std::to_string(m.id) +
                                  " is not in " + config.aruco_dictionary);

  // Extrinsics: camera-in-table rotation from rpy; x_cam = R^T (x_table - c).
  const cv::Matx33d R_table_cam = rpy_matrix(config.rpy[0], config.rpy[1], config.rpy[2]);
  R_ = R_table_cam.t();
  const cv::Vec3d c(config.position[0], config.position[1], config.position[2]);
  t_ = -(R_ * c);
  K_ = cv::Mat(camera_matrix());
  dist_ = distortion();
  cv::Rodrigues(cv::Mat(R_), rvec_);
  tvec_ = cv::Mat(t_).clone();
  build_background();

  // Noise pool: a window of it at a random offset per frame.
  noise_pool_.create(config.height + 64, config.width + 64, CV_16SC3);
  cv::RNG noise_rng(config.seed * 7919 + 17);
  noise_rng.fill(noise_pool_, cv::RNG::NORMAL, 0.0, std::max(config.noise_std, 0.0));
}

cv::Matx33d CameraModel::camera_matrix() const {
  return {config_.fx, 0, config_.cx, 0, config_.fy, config_.cy, 0, 0, 1};
}

cv::Mat CameraModel::distortion() const {
  cv::Mat d(1, 5, CV_64F);
  for (int i = 0; i < 5; ++i) d.at<double>(i) = config_.distortion[static_cast<std::size_t>(i)];
  return d;
}

std::vector<cv::Point2d> CameraModel::project(const std::vector<cv::Point3d>& pts) const {
  std::vector<cv::Point2d> out;
  if (pts.empty()) return out;
  cv::projectPoints(pts, rvec_, tvec_, K_, dist_, out);
  return out;
}

std::array<cv::Point3d, 4> CameraModel::marker_corners(const MarkerConfig& m) const {
  const double h = 0.5 * config_.marker_size;
  const double x = m.center[0], y = m.center[1];
  return {cv::Point3d(x - h, y + h, m.z), cv::Point3d(x + h, y + h, m.z),
          cv::Point3d(x + h, y - h, m.z), cv::Point3d(x - h, y - h, m.z)};
}

namespace {
// A rectangle [x0, x1] x [y0, y1] at height z, its edges subdivided so that lens distortion
// bends them.
std::vector<cv::Point3d> rect(double x0, double y0, double x1, double y1, double z, int n = 24) {
  std::vector<cv::Point3d> p;
  for (int i = 0; i < n; ++i) p.emplace_back(x0 + (x1 - x0) * i / n, y0, z);
  for (int i = 0; i < n; ++i) p.emplace_back(x1, y0 + (y1 - y0) * i / n, z);
  for (int i = 0; i < n; ++i) p.emplace_back(x1 - (x1 - x0) * i / n, y1, z);
  for (int i = 0; i < n; ++i) p.emplace_back(x0, y1 - (y1 - y0) * i / n, z);
  return p;
}
}  // namespace

void CameraModel::build_background() {
  const int W = config_.width * kSuper, H = config_.height * kSuper;
  cv::Mat hi(H, W, CV_8UC3, cv::Scalar(70, 75, 80));  // floor / frame around the table
  auto fill = [&](const std::vector<cv::Point3d>& poly, const cv::Scalar& colour) {
    const auto px = project(poly);
    std::vector<std::vector<cv::Point>> polys{to_fixed(px, kSuper, 0, 0)};
    cv::fillPoly(hi, polys, colour, cv::LINE_8, kSubpixelBits);
  };
  const auto& tb = config_.table_bgr;
  // Table board, rims (top faces), goal mouths, surface, centre line.
  fill(rect(-kHalfLength - kRim - 0.05, -kHalfWidth - kRim - 0.25, kHalfLength + kRim + 0.05,
            kHalfWidth + kRim + 0.25, 0.0),
       cv::Scalar(110, 110, 105));
  fill(rect(-kHalfLength - kRim, -kHalfWidth - kRim, kHalfLength + kRim, kHalfWidth + kRim, kRimTop),
       cv::Scalar(50, 50, 50));
  for (double s : {-1.0, 1.0}) {
    const double x0 = s > 0 ? kHalfLength : -kHalfLength - kRim;
    fill(rect(x0, -kGoalHalfWidth, x0 + kRim, kGoalHalfWidth, 0.0), cv::Scalar(15, 15, 15));
  }
  fill(rect(-kHalfLength, -kHalfWidth, kHalfLength, kHalfWidth, 0.0), cv::Scalar(tb[0], tb[1], tb[2]));
  fill(rect(-0.004, -kHalfWidth, 0.004, kHalfWidth, 0.0), cv::Scalar(90, 90, 200));
  for (double s : {-1.0, 1.0})
    fill(rect(s * kHalfLength - 0.004, -kGoalHalfWidth, s * kHalfLength + 0.004, kGoalHalfWidth, 0.0),
         cv::Scalar(200, 120, 90));

  // Markers: white quiet zone, then the marker image warped onto its projected corners.
  const auto dict = cv::aruco::getPredefinedDictionary(dictionaries().at(config_.aruco_dictionary));
  const int cells = dict->markerSize + 2;
  const int tex = cells * 24;
  for (const auto& m : config_.markers) {
    const double q = 0.5 * config_.marker_size * 1.35;
    fill(rect(m.center[0] - q, m.center[1] - q, m.center[0] + q, m.center[1] + q, m.z, 4),
         cv::Scalar(255, 255, 255));
    cv::Mat marker;
    cv::aruco::drawMarker(dict, m.id, tex, marker, 1);
    const auto corners3 = marker_corners(m);
    const auto corners = project({corners3.begin(), corners3.end()});
    std::vector<cv::Point2f> dst, src{{-0.5f, -0.5f}, {tex - 0.5f, -0.5f}, {tex - 0.5f, tex - 0.5f}, {-0.5f, tex - 0.5f}};
    for (const auto& p : corners)
      dst.emplace_back(static_cast<float>((p.x + 0.5) * kSuper - 0.5), static_cast<float>((p.y + 0.5) * kSuper - 0.5));
    // Warp into the marker's bounding box only (a translated homography).
    cv::Rect box = cv::boundingRect(dst);
    box.x -= 2; box.y -= 2; box.width += 4; box.height += 4;
    box &= cv::Rect(0, 0, hi.cols, hi.rows);
    if (box.area() <= 0) continue;
    for (auto& p : dst) p -= cv::Point2f(static_cast<float>(box.x), static_cast<float>(box.y));
    const cv::Mat Hm = cv::getPerspectiveTransform(src, dst);
    cv::Mat warped, mask;
    cv::warpPerspective(marker, warped, Hm, box.size(), cv::INTER_LINEAR, cv::BORDER_CONSTANT, 0);
    cv::warpPerspective(cv::Mat(tex, tex, CV_8U, cv::Scalar(255)), mask, Hm, box.size(),
                        cv::INTER_LINEAR, cv::BORDER_CONSTANT, 0);
    cv::Mat region = hi(box);
    for (int v = 0; v < box.height; ++v)
      for (int u = 0; u < box.width; ++u) {
        const double a = mask.at<std::uint8_t>(v, u) / 255.0;
        if (a <= 0.0) continue;
        cv::Vec3b& px = region.at<cv::Vec3b>(v, u);
        const double w = warped.at<std::uint8_t>(v, u);
        for (int ch = 0; ch < 3; ++ch)
          px[ch] = cv::saturate_cast<std::uint8_t>(px[ch] * (1.0 - a) + w * a);
      }
  }

  // Down-sample (area average: anti-aliased edges) and bake the illumination gradient.
  cv::resize(hi, background_, cv::Size(config_.width, config_.height), 0, 0, cv::INTER_AREA);
  for (int u = 0; u < config_.width; ++u) {
    const double g = 1.0 - config_.lighting_gradient * u / config_.width;
    cv::Mat col = background_.col(u);
    col.convertTo(col, CV_8UC3, g);
  }
}

void CameraModel::draw_disc(cv::Mat& img, const cv::Point2d& origin, double x, double y, double z,
                            double radius, const cv::Scalar& colour, double yaw, bool mark) const {
  std::vector<cv::Point3d> circle;
  constexpr int kN = 48;
  for (int i = 0; i < kN; ++i) {
    const double a = 2.0 * M_PI * i / kN;
    circle.emplace_back(x + radius * std::cos(a), y + radius * std::sin(a), z);
  }
  std::vector<std::vector<cv::Point>> polys{to_fixed(project(circle), 1.0, origin.x, origin.y)};
  cv::fillPoly(img, polys, colour, cv::LINE_AA, kSubpixelBits);
  if (mark) {
    // Yaw mark: a white bar from the centre to 0.8 r along the puck's x axis.
    const double c = std::cos(yaw), s = std::sin(yaw), w = 0.15 * radius, l = 0.8 * radius;
    const std::vector<cv::Point3d> bar{{x - w * s, y + w * c, z}, {x + l * c - w * s, y + l * s + w * c, z},
                                       {x + l * c + w * s, y + l * s - w * c, z}, {x + w * s, y - w * c, z}};
    std::vector<std::vector<cv::Point>> b{to_fixed(project(bar), 1.0, origin.x, origin.y)};
    cv::fillPoly(img, b, cv::Scalar(245, 245, 245), cv::LINE_AA, kSubpixelBits);
  }
}

void CameraModel::draw_moving(cv::Mat& img, double x, double y, double vx, double vy, double yaw,
                              double yaw_rate, double z, double radius, const cv::Scalar& colour,
                              bool mark, double gain) {
  const double T = config_.exposure_s;
  // Pixels per metre near the object, for the number of blur samples.
  const auto c = project({{x, y, z}, {x + 0.01, y, z}});
  const double px_per_m = std::hypot(c[1].x - c[0].x, c[1].y - c[0].y) / 0.01;
  const double blur_px = std::hypot(vx, vy) * T * px_per_m;
  const int K = std::clamp(static_cast<int>(std::ceil(blur_px)), 1, 16);
  // Region covering the whole path of the object during the exposure.
  const double reach = (radius + 0.5 * std::hypot(vx, vy) * T) * px_per_m + 4.0;
  cv::Rect roi(static_cast<int>(std::floor(c[0].x - reach)), static_cast<int>(std::floor(c[0].y - reach)),
               static_cast<int>(std::ceil(2 * reach)) + 1, static_cast<int>(std::ceil(2 * reach)) + 1);
  roi &= cv::Rect(0, 0, img.cols, img.rows);
  if (roi.area() <= 0) return;
  const cv::Scalar lit = colour * gain;
  cv::Mat patch = img(roi);
  if (K == 1) {
    draw_disc(patch, {static_cast<double>(roi.x), static_cast<double>(roi.y)}, x, y, z, radius, lit, yaw, mark);
    return;
  }
  cv::Mat acc = cv::Mat::zeros(patch.size(), CV_32FC3), sample, sample_f;
  for (int k = 0; k < K; ++k) {
    const double s = (static_cast<double>(k) / (K - 1) - 0.5) * T;
    patch.copyTo(sample);
    draw_disc(sample, {static_cast<double>(roi.x), static_cast<double>(roi.y)}, x + vx * s, y + vy * s, z,
              radius, lit, yaw + yaw_rate * s, mark);
    sample.convertTo(sample_f, CV_32FC3);
    acc += sample_f;
  }
  acc.convertTo(patch, CV_8UC3, 1.0 / K);
}

void CameraModel::render(const SceneState& scene, std::int64_t exposure_start_ns, cv::Mat& out) {
  background_.copyTo(out);
  const double t = exposure_start_ns * 1e-9;
  auto gradient = [&](double px) { return 1.0 - config_.lighting_gradient * px / config_.width; };
  const auto& mb = config_.mallet_bgr;
  const auto mp = project({{scene.mallet_x, scene.mallet_y, config_.mallet_top_z}});
  draw_moving(out, scene.mallet_x, scene.mallet_y, scene.mallet_vx, scene.mallet_vy, 0.0, 0.0,
              config_.mallet_top_z, kMalletRadius, cv::Scalar(mb[0], mb[1], mb[2]), false,
              gradient(mp[0].x));
  if (scene.puck_visible) {
    const auto& pb = config_.puck_bgr;
    const auto pp = project({{scene.puck_x, scene.puck_y, config_.puck_top_z}});
    draw_moving(out, scene.puck_x, scene.puck_y, scene.puck_vx, scene.puck_vy, scene.puck_yaw,
                scene.puck_yaw_rate, config_.puck_top_z, kPuckRadius, cv::Scalar(pb[0], pb[1], pb[2]),
                true, gradient(pp[0].x));
  }
  // Lighting flicker (slow sinusoid plus a random part), then sensor noise.
  const double gain = 1.0 + config_.lighting_variation *
                                (0.7 * std::sin(2.0 * M_PI * 0.5 * t) + 0.3 * rng_.gaussian(1.0));
  cv::Mat wide;
  out.convertTo(wide, CV_16SC3, gain);
  if (config_.noise_std > 0.0) {
    const int ox = rng_.uniform(0, 64), oy = rng_.uniform(0, 64);
    wide += noise_pool_(cv::Rect(ox, oy, config_.width, config_.height));
  }
  wide.convertTo(out, CV_8UC3);
  ++sequence_;
}

void CameraModel::render(const SceneState& scene, std::int64_t exposure_start_ns, CameraFrame& out) {
  out.width = config_.width;
  out.height = config_.height;
  out.bgr.resize(static_cast<std::size_t>(config_.width) * static_cast<std::size_t>(config_.height) * 3);
  cv::Mat view(config_.height, config_.width, CV_8UC3, out.bgr.data());
  cv::Mat rendered;
  render(scene, exposure_start_ns, rendered);
  rendered.copyTo(view);
  out.exposure_start_ns = exposure_start_ns;
  out.exposure_ns = static_cast<std::int64_t>(std::llround(config_.exposure_s * 1e9));
  out.stamp_ns = exposure_start_ns + out.exposure_ns / 2;
  out.sequence = sequence_;
}

}  // namespace airhockey::camera_model
