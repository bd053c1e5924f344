#pragma once
// Puck detection in BGR8 camera frames: colour and shape, sub-pixel centre, yaw from the white
// mark, projection to table coordinates, a region of interest around the predicted position with
// a full-frame search when the track is lost.
//
// Pipeline (per frame):
//  1. Region: if the puck was seen in one of the last `track_frames` frames, a square window
//     around its position predicted from the last two detections (constant image velocity);
//     otherwise (or when the window holds no puck) a full-frame search: a coarse mask at every
//     second pixel finds candidates, each is then examined at full resolution like a window.
//  2. Colour: a pixel is "puck" when r - max(g, b) > red_ratio * r and r > min_red: a
//     chromaticity test, independent of the illumination gradient and flicker, that keeps the
//     red centre line (ratio about 0.55) out and the puck (about 0.82) in.
//  3. Shape: morphological opening, external contours, filled convex hull (closes the notch of
//     the white mark); size (area against the puck's expected image area at that place) and
//     circularity (4 pi A / P^2) checks.
//  4. Sub-pixel centre: centroid of the coverage, 1 in the hull's interior and
//     (D - D_bg) / (D_puck - D_bg) on a 2-pixel band around its edge, where D = r - max(g, b)
//     (anti-aliasing and motion blur make D linear in coverage). Motion blur is symmetric, so the
//     centroid is the mid-exposure position.
//  5. Yaw: direction from the centre to the centroid of the white mark's pixels inside the puck,
//     projected to the table; valid when enough mark is seen.
//  6. Table coordinates: the centre is undistorted (the point only, not the image) and its ray
//     intersected with the plane of the puck's top face, z = puck_top_z.
// Confidence in [0, 1]: product of circularity, size agreement and colour contrast scores.
//
// Frames and units as in vision/calibration.hpp. The detector is single-threaded and does not
// allocate in steady state except inside OpenCV's contour search.

#include <array>
#include <cstdint>
#include <optional>
#include <vector>

#include <opencv2/core.hpp>

#include "vision/calibration.hpp"

namespace airhockey::config {
class Node;
}

namespace airhockey::vision {

struct DetectorConfig {
  double puck_radius = 0.03165;  ///< [m]
  double puck_top_z = 0.01;      ///< height of the puck's top face (what the camera sees) [m]
  double red_ratio = 0.62;       ///< puck pixel: r - max(g, b) > red_ratio * r
  int min_red = 60;              ///< and r > min_red (dark pixels carry no colour)
  int morphology_kernel = 3;     ///< opening kernel side [px] (1: no opening)
  double min_circularity = 0.6;  ///< 4 pi A / P^2 of the filled hull
  double min_area_ratio = 0.35;  ///< hull area / expected puck area, lower bound
  double max_area_ratio = 2.2;   ///< upper bound (motion blur stretches the blob)
  int track_frames = 3;          ///< frames without a detection before the full-frame search
  double roi_margin_px = 8.0;    ///< window half-size = puck radius + motion + margin [px]
  double roi_motion_gain = 0.5;  ///< extra half-size per pixel of predicted motion
  double table_margin = 0.05;    ///< detections beyond the rims by more than this are rejected [m]
  double table_half_length = 0.974;  ///< inner rim faces [m]
  double table_half_width = 0.519;
  double min_mark_fraction = 0.3;    ///< yaw valid when the mark's weight >= this x its expected area
};
void read_config(config::Node& n, DetectorConfig& c);

struct Detection {
  bool detected = false;
  double u = 0.0, v = 0.0;      ///< sub-pixel centre in the distorted image [px]
  double x = 0.0, y = 0.0;      ///< table frame [m]
  double yaw = 0.0;             ///< [rad], in (-pi, pi]
  bool yaw_valid = false;
  double confidence = 0.0;      ///< 0..1
  bool full_frame = false;      ///< found by the full-frame search (not in the window)
  double area_ratio = 0.0;      ///< hull area / expected area
  double circularity = 0.0;
  std::int64_t processing_ns = 0;  ///< wall time spent on this frame
};

class PuckDetector {
 public:
  /// Throws std::invalid_argument when the calibration has no table pose or impossible values.
  PuckDetector(const Calibration& calibration, const DetectorConfig& config = {});

  const DetectorConfig& config() const { return config_; }
  const Calibration& calibration() const { return calibration_; }

  /// Detects the puck in a BGR8 image of the calibration's size (other sizes: not detected).
  /// `stamp_ns` (the frame's exposure stamp) is used for the window prediction only.
  Detection detect(const cv::Mat& bgr, std::int64_t stamp_ns);
  /// Forgets the track: the next frame is searched in full.
  void reset_track();

  /// Distorted pixel of a table point [m] -> [px].
  cv::Point2d project(double x, double y, double z) const;
  /// Table point on the plane at height z seen at distorted pixel (u, v); false if the ray does
  /// not meet the plane in front of the camera.
  bool unproject(double u, double v, double z, double& x, double& y) const;
  /// Expected image radius of the puck at table position (x, y) [px].
  double expected_radius_px(double x, double y) const;

 private:
  struct Candidate {
    bool ok = false;
    Detection det;
  };
  Candidate examine(const cv::Mat& bgr, const cv::Rect& roi);
  bool search_full(const cv::Mat& bgr, Detection& out);

  Calibration calibration_;
  DetectorConfig config_;
  cv::Matx33d K_, R_;
  cv::Vec3d t_, camera_centre_;
  cv::Mat K_mat_, dist_mat_, rvec_, tvec_;
  int ratio_q8_ = 0;  // red_ratio in 1/256 units for the integer pixel test
  double nominal_radius_px_ = 0.0;
  // Track for the window prediction (image coordinates).
  struct Seen {
    std::int64_t stamp_ns;
    double u, v;
  };
  std::optional<Seen> last_, previous_;
  int misses_ = 0;
  // Scratch buffers reused from frame to frame.
  cv::Mat coarse_mask_, mask_, work_, filled_, core_, band_;
  cv::Mat diff_;
};

}  // namespace airhockey::vision
