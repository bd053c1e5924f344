#include "vision/detector.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <stdexcept>

#include <opencv2/imgproc.hpp>

#include "config/config.hpp"

namespace airhockey::vision {

using config::Range;

void read_config(config::Node& n, DetectorConfig& c) {
  n.optional("puck_radius", c.puck_radius, Range{0.005, 0.2});
  n.optional("puck_top_z", c.puck_top_z, Range{0.0, 0.1});
  n.optional("red_ratio", c.red_ratio, Range{0.05, 0.95});
  n.optional("min_red", c.min_red, Range{0, 254});
  n.optional("morphology_kernel", c.morphology_kernel, Range{1, 9});
  n.optional("min_circularity", c.min_circularity, Range{0.0, 1.0});
  n.optional("min_area_ratio", c.min_area_ratio, Range{0.01, 1.0});
  n.optional("max_area_ratio", c.max_area_ratio, Range{1.0, 20.0});
  n.optional("track_frames", c.track_frames, Range{0, 1000});
  n.optional("roi_margin_px", c.roi_margin_px, Range{1.0, 500.0});
  n.optional("roi_motion_gain", c.roi_motion_gain, Range{0.0, 10.0});
  n.optional("table_margin", c.table_margin, Range{0.0, 1.0});
  n.optional("table_half_length", c.table_half_length, Range{0.1, 5.0});
  n.optional("table_half_width", c.table_half_width, Range{0.1, 5.0});
  n.optional("min_mark_fraction", c.min_mark_fraction, Range{0.0, 1.0});
}

namespace {

// r - max(g, b) of a BGR pixel.
inline int redness(const std::uint8_t* p) { return static_cast<int>(p[2]) - std::max<int>(p[0], p[1]); }

inline bool is_puck(const std::uint8_t* p, int ratio_q8, int min_red) {
  const int r = p[2];
  return r > min_red && 256 * redness(p) > ratio_q8 * r;
}

double median_of(std::vector<int>& values) {
  if (values.empty()) return 0.0;
  const auto mid = values.begin() + static_cast<std::ptrdiff_t>(values.size() / 2);
  std::nth_element(values.begin(), mid, values.end());
  return *mid;
}

}  // namespace

PuckDetector::PuckDetector(const Calibration& calibration, const DetectorConfig& config)
    : calibration_(calibration), config_(config) {
  if (!calibration.table_pose) throw std::invalid_argument("PuckDetector: the calibration has no table pose");
  const auto& in = calibration.intrinsics;
  if (!(in.fx > 0 && in.fy > 0) || in.width <= 0 || in.height <= 0)
    throw std::invalid_argument("PuckDetector: invalid intrinsics");
  if (!(config.puck_radius > 0)) throw std::invalid_argument("PuckDetector: puck_radius must be > 0");
  K_ = in.camera_matrix();
  R_ = calibration.table_pose->rotation();
  t_ = calibration.table_pose->translation();
  camera_centre_ = calibration.table_pose->camera_position();
  K_mat_ = cv::Mat(K_).clone();
  dist_mat_ = in.distortion_mat();
  rvec_ = (cv::Mat_<double>(3, 1) << calibration.table_pose->rvec[0], calibration.table_pose->rvec[1],
           calibration.table_pose->rvec[2]);
  tvec_ = cv::Mat(t_).clone();
  ratio_q8_ = static_cast<int>(std::lround(config.red_ratio * 256.0));
  nominal_radius_px_ = expected_radius_px(0.0, 0.0);
  if (!(nominal_radius_px_ > 1.0)) throw std::invalid_argument("PuckDetector: the puck is under 1 px in the image");
}

cv::Point2d PuckDetector::project(double x, double y, double z) const {
  // Pinhole + OpenCV distortion, written out (no allocation).
  const cv::Vec3d pc = R_ * cv::Vec3d(x, y, z) + t_;
  const double xn = pc[0] / pc[2], yn = pc[1] / pc[2];
  const auto& d = calibration_.intrinsics.distortion;
  const double r2 = xn * xn + yn * yn;
  const double radial = 1.0 + r2 * (d[0] + r2 * (d[1] + r2 * d[4]));
  const double xd = xn * radial + 2 * d[2] * xn * yn + d[3] * (r2 + 2 * xn * xn);
  const double yd = yn * radial + d[2] * (r2 + 2 * yn * yn) + 2 * d[3] * xn * yn;
  return {K_(0, 0) * xd + K_(0, 2), K_(1, 1) * yd + K_(1, 2)};
}

bool PuckDetector::unproject(double u, double v, double z, double& x, double& y) const {
  // Undistort the point: fixed-point iteration of the distortion model (converges for the
  // moderate distortion of table cameras), then intersect the ray with the plane at height z.
  const auto& d = calibration_.intrinsics.distortion;
  const double xd = (u - K_(0, 2)) / K_(0, 0), yd = (v - K_(1, 2)) / K_(1, 1);
  double xn = xd, yn = yd;
  for (int i = 0; i < 30; ++i) {
    const double r2 = xn * xn + yn * yn;
    const double radial = 1.0 + r2 * (d[0] + r2 * (d[1] + r2 * d[4]));
    const double dx = 2 * d[2] * xn * yn + d[3] * (r2 + 2 * xn * xn);
    const double dy = d[2] * (r2 + 2 * yn * yn) + 2 * d[3] * xn * yn;
    const double nx = (xd - dx) / radial, ny = (yd - dy) / radial;
    const double change = std::abs(nx - xn) + std::abs(ny - yn);
    xn = nx;
    yn = ny;
    if (change < 1e-12) break;
  }
  const cv::Vec3d dir = R_.t() * cv::Vec3d(xn, yn, 1.0);
  if (std::abs(dir[2]) < 1e-12) return false;
  const double s = (z - camera_centre_[2]) / dir[2];
  if (!(s > 0.0)) return false;
  x = camera_centre_[0] + s * dir[0];
  y = camera_centre_[1] + s * dir[1];
  return std::isfinite(x) && std::isfinite(y);
}

double PuckDetector::expected_radius_px(double x, double y) const {
  const cv::Point2d c = project(x, y, config_.puck_top_z);
  const cv::Point2d a = project(x + config_.puck_radius, y, config_.puck_top_z);
  const cv::Point2d b = project(x, y + config_.puck_radius, config_.puck_top_z);
  return 0.5 * (std::hypot(a.x - c.x, a.y - c.y) + std::hypot(b.x - c.x, b.y - c.y));
}

void PuckDetector::reset_track() {
  last_.reset();
  previous_.reset();
  misses_ = 0;
}

PuckDetector::Candidate PuckDetector::examine(const cv::Mat& bgr, const cv::Rect& roi_in) {
  Candidate out;
  const cv::Rect roi = roi_in & cv::Rect(0, 0, bgr.cols, bgr.rows);
  if (roi.width < 5 || roi.height < 5) return out;

  // Colour: D = r - max(g, b) and the chromaticity mask.
  diff_.create(roi.size(), CV_16S);
  mask_.create(roi.size(), CV_8U);
  for (int v = 0; v < roi.height; ++v) {
    const std::uint8_t* p = bgr.ptr<std::uint8_t>(roi.y + v) + 3 * roi.x;
    std::int16_t* d = diff_.ptr<std::int16_t>(v);
    std::uint8_t* m = mask_.ptr<std::uint8_t>(v);
    for (int u = 0; u < roi.width; ++u, p += 3) {
      d[u] = static_cast<std::int16_t>(redness(p));
      m[u] = is_puck(p, ratio_q8_, config_.min_red) ? 255 : 0;
    }
  }
  if (config_.morphology_kernel > 1) {
    const cv::Mat k = cv::getStructuringElement(cv::MORPH_RECT, {config_.morphology_kernel, config_.morphology_kernel});
    cv::morphologyEx(mask_, mask_, cv::MORPH_OPEN, k);
  }

  // Shape: the best blob by size and circularity.
  std::vector<std::vector<cv::Point>> contours;
  cv::findContours(mask_, contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_NONE);
  std::vector<cv::Point> best_hull;
  double best_score = 0.0, best_circ = 0.0, best_ratio = 0.0;
  for (const auto& contour : contours) {
    if (contour.size() < 5) continue;
    std::vector<cv::Point> hull;
    cv::convexHull(contour, hull);
    const cv::Moments mo = cv::moments(hull);
    if (mo.m00 < 4.0) continue;
    const double perimeter = cv::arcLength(hull, true);
    const double circ = 4.0 * M_PI * mo.m00 / (perimeter * perimeter);
    double tx = 0, ty = 0;
    if (!unproject(roi.x + mo.m10 / mo.m00, roi.y + mo.m01 / mo.m00, config_.puck_top_z, tx, ty)) continue;
    // Hull through the centres of the boundary pixels: about half a pixel inside the edge.
    const double r_px = std::max(expected_radius_px(tx, ty) - 0.5, 1.0);
    const double ratio = mo.m00 / (M_PI * r_px * r_px);
    if (circ < config_.min_circularity || ratio < config_.min_area_ratio || ratio > config_.max_area_ratio) continue;
    const double score = circ * std::min(ratio, 1.0 / ratio);
    if (score > best_score) {
      best_score = score;
      best_hull = std::move(hull);
      best_circ = circ;
      best_ratio = ratio;
    }
  }
  if (best_hull.empty()) return out;

  // Regions: filled hull, its interior (core), the band around its edge, the background beyond.
  filled_ = cv::Mat::zeros(roi.size(), CV_8U);
  cv::fillConvexPoly(filled_, best_hull, cv::Scalar(255));
  const cv::Mat k3 = cv::getStructuringElement(cv::MORPH_RECT, {3, 3});
  const cv::Mat k7 = cv::getStructuringElement(cv::MORPH_RECT, {7, 7});
  cv::erode(filled_, core_, k3);
  cv::dilate(filled_, band_, k7);
  cv::dilate(band_, work_, k3);

  std::vector<int> inside, outside;
  inside.reserve(512);
  outside.reserve(2048);
  for (int v = 0; v < roi.height; ++v) {
    const std::int16_t* d = diff_.ptr<std::int16_t>(v);
    const std::uint8_t* m = mask_.ptr<std::uint8_t>(v);
    const std::uint8_t* c = core_.ptr<std::uint8_t>(v);
    const std::uint8_t* w = work_.ptr<std::uint8_t>(v);
    for (int u = 0; u < roi.width; ++u) {
      if (c[u] && m[u]) inside.push_back(d[u]);
      else if (!w[u]) outside.push_back(d[u]);
    }
  }
  if (inside.size() < 4) return out;
  const double d_puck = median_of(inside);
  const double d_bg = outside.size() >= 8 ? median_of(outside) : 0.0;
  const double contrast = d_puck - d_bg;
  if (contrast < 20.0) return out;

  // Sub-pixel centre from the coverage; the white mark inside the core counts as covered.
  double sw = 0, su = 0, sv = 0;
  double mw = 0, mu = 0, mv = 0;
  for (int v = 0; v < roi.height; ++v) {
    const std::int16_t* d = diff_.ptr<std::int16_t>(v);
    const std::uint8_t* c = core_.ptr<std::uint8_t>(v);
    const std::uint8_t* b = band_.ptr<std::uint8_t>(v);
    for (int u = 0; u < roi.width; ++u) {
      if (!b[u]) continue;
      double w = 1.0;
      if (c[u]) {
        const double mark = std::clamp((d_puck - d[u]) / contrast, 0.0, 1.0);
        if (mark > 0.25) {
          mw += mark;
          mu += mark * u;
          mv += mark * v;
        }
      } else {
        w = std::clamp((d[u] - d_bg) / contrast, 0.0, 1.0);
      }
      sw += w;
      su += w * u;
      sv += w * v;
    }
  }
  if (sw <= 0.0) return out;
  Detection& det = out.det;
  const double cu = su / sw, cv_ = sv / sw;
  det.u = roi.x + cu;
  det.v = roi.y + cv_;
  if (!unproject(det.u, det.v, config_.puck_top_z, det.x, det.y)) return out;
  if (std::abs(det.x) > config_.table_half_length + config_.table_margin ||
      std::abs(det.y) > config_.table_half_width + config_.table_margin)
    return out;

  // Yaw from the mark's centroid.
  const double r_px = expected_radius_px(det.x, det.y);
  if (mw > 0.0) {
    const double du = mu / mw - cu, dv = mv / mw - cv_;
    const double offset = std::hypot(du, dv);
    const double expected_mark = 0.24 * r_px * r_px;
    if (mw >= config_.min_mark_fraction * expected_mark && offset > 0.15 * r_px) {
      double x1 = 0, y1 = 0;
      const double s = 0.5 * r_px / offset;
      if (unproject(det.u + du * s, det.v + dv * s, config_.puck_top_z, x1, y1)) {
        det.yaw = std::atan2(y1 - det.y, x1 - det.x);
        det.yaw_valid = true;
      }
    }
  }
  det.circularity = best_circ;
  det.area_ratio = best_ratio;
  const double s_circ = std::clamp(best_circ / 0.85, 0.0, 1.0);
  const double s_size = std::clamp(std::min(best_ratio, 1.0 / best_ratio) / 0.8, 0.0, 1.0);
  const double s_contrast = std::clamp(contrast / 120.0, 0.0, 1.0);
  det.confidence = s_circ * s_size * s_contrast;
  det.detected = true;
  out.ok = true;
  return out;
}

bool PuckDetector::search_full(const cv::Mat& bgr, Detection& out) {
  // Coarse mask at every second pixel.
  const int W = bgr.cols / 2, H = bgr.rows / 2;
  coarse_mask_.create(H, W, CV_8U);
  for (int v = 0; v < H; ++v) {
    const std::uint8_t* row = bgr.ptr<std::uint8_t>(2 * v);
    std::uint8_t* m = coarse_mask_.ptr<std::uint8_t>(v);
    for (int u = 0; u < W; ++u) m[u] = is_puck(row + 6 * u, ratio_q8_, config_.min_red) ? 255 : 0;
  }
  std::vector<std::vector<cv::Point>> contours;
  cv::findContours(coarse_mask_, contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_SIMPLE);
  struct Blob {
    double u, v, badness;
  };
  std::vector<Blob> blobs;
  const double r_half = 0.5 * nominal_radius_px_;
  const double expected = M_PI * r_half * r_half;
  for (const auto& c : contours) {
    const cv::Rect box = cv::boundingRect(c);
    const double area = static_cast<double>(box.area());  // a coarse, blur-tolerant size
    if (area < 0.2 * expected || area > 6.0 * expected) continue;
    blobs.push_back({2.0 * (box.x + 0.5 * box.width), 2.0 * (box.y + 0.5 * box.height),
                     std::abs(std::log(area / (1.27 * expected)))});
  }
  std::sort(blobs.begin(), blobs.end(), [](const Blob& a, const Blob& b) { return a.badness < b.badness; });
  bool found = false;
  const int half = static_cast<int>(std::ceil(2.0 * nominal_radius_px_ + config_.roi_margin_px));
  for (std::size_t i = 0; i < blobs.size() && i < 6; ++i) {
    const cv::Rect roi(static_cast<int>(blobs[i].u) - half, static_cast<int>(blobs[i].v) - half, 2 * half + 1,
                       2 * half + 1);
    Candidate c = examine(bgr, roi);
    if (c.ok && (!found || c.det.confidence > out.confidence)) {
      out = c.det;
      found = true;
    }
  }
  return found;
}

Detection PuckDetector::detect(const cv::Mat& bgr, std::int64_t stamp_ns) {
  const auto t0 = std::chrono::steady_clock::now();
  Detection det;
  const auto& in = calibration_.intrinsics;
  if (bgr.type() == CV_8UC3 && bgr.cols == in.width && bgr.rows == in.height) {
    bool found = false;
    if (last_ && misses_ < config_.track_frames) {
      // Window around the predicted position.
      double pu = last_->u, pv = last_->v;
      if (previous_ && last_->stamp_ns > previous_->stamp_ns) {
        const double f = static_cast<double>(stamp_ns - last_->stamp_ns) /
                         static_cast<double>(last_->stamp_ns - previous_->stamp_ns);
        pu += (last_->u - previous_->u) * f;
        pv += (last_->v - previous_->v) * f;
      }
      const double motion = std::hypot(pu - last_->u, pv - last_->v);
      const double half = nominal_radius_px_ * 1.3 + config_.roi_motion_gain * motion + config_.roi_margin_px +
                          2.0 * misses_;
      const int h = static_cast<int>(std::ceil(half));
      const cv::Rect roi(static_cast<int>(std::lround(pu)) - h, static_cast<int>(std::lround(pv)) - h, 2 * h + 1,
                         2 * h + 1);
      Candidate c = examine(bgr, roi);
      if (c.ok) {
        det = c.det;
        found = true;
      }
    }
    if (!found) {
      found = search_full(bgr, det);
      det.full_frame = true;
    }
    if (found) {
      previous_ = last_;
      last_ = Seen{stamp_ns, det.u, det.v};
      misses_ = 0;
    } else {
      ++misses_;
      if (misses_ >= config_.track_frames) reset_track();
    }
  }
  det.processing_ns = std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now() - t0).count();
  return det;
}

}  // namespace airhockey::vision
