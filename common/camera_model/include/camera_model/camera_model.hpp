#pragma once
// An emulated, calibrated pinhole camera above the air hockey table, rendering BGR8 frames with
// OpenCV: table surface, rims, goals, ArUco markers at known table positions, the mallet, and
// the puck as a coloured disc with a white bar from its centre that shows its yaw.
// Effects: a static illumination gradient, a per-frame lighting flicker, Gaussian pixel noise,
// and motion blur of the puck and mallet over the exposure.
//
// Frames: the camera pose is given in the TABLE frame (origin at the table centre, x towards the
// opponent, z up, surface z = 0). The camera frame is OpenCV's: z along the optical axis, x to
// the right of the image, y down. Intrinsics in pixels (pixel centres at integer coordinates),
// distortion in OpenCV's (k1, k2, p1, p2, k3) model. Units: metres, radians, seconds,
// int64 nanoseconds for stamps.

#include <array>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

namespace airhockey::config {
class Node;
}

namespace airhockey::camera_model {

/// One fiducial marker lying on the table (or the rim tops), axis-aligned with the table.
struct MarkerConfig {
  int id = 0;                          ///< id in the dictionary
  std::array<double, 2> center{0, 0};  ///< marker centre in the table frame [m]
  double z = 0.0;                      ///< height of the marker plane [m]
};

struct CameraConfig {
  int width = 640;    ///< [px]
  int height = 480;   ///< [px]
  double fx = 530.0, fy = 530.0;  ///< focal lengths [px]
  double cx = 319.5, cy = 239.5;  ///< principal point [px]
  std::array<double, 5> distortion{-0.05, 0.01, 0.0, 0.0, 0.0};  ///< k1 k2 p1 p2 k3
  /// Camera centre in the table frame [m].
  std::array<double, 3> position{0.0, 0.0, 2.0};
  /// Orientation of the camera frame in the table frame, as roll-pitch-yaw (fixed axes x, y, z,
  /// R = Rz(yaw) Ry(pitch) Rx(roll)) [rad]. (pi, 0, 0): looking straight down, image x along +x.
  std::array<double, 3> rpy{M_PI, 0.0, 0.0};
  double rate_hz = 120.0;         ///< frame rate
  double exposure_s = 0.004;      ///< exposure time (motion blur window)
  double noise_std = 2.0;         ///< Gaussian pixel noise, grey levels
  double lighting_variation = 0.05;  ///< relative amplitude of the frame-to-frame flicker
  double lighting_gradient = 0.15;   ///< relative brightness drop from one table end to the other
  std::string aruco_dictionary = "DICT_4X4_50";
  double marker_size = 0.12;      ///< marker side, black border included [m]
  /// Markers on the board around the rims (outside the playing area).
  std::vector<MarkerConfig> markers{{0, {-0.85, 0.72}, 0.0}, {1, {0.85, 0.72}, 0.0},
                                    {2, {0.85, -0.72}, 0.0}, {3, {-0.85, -0.72}, 0.0}};
  std::array<int, 3> puck_bgr{40, 40, 220};     ///< puck colour (red)
  std::array<int, 3> mallet_bgr{160, 60, 20};   ///< mallet colour (blue)
  std::array<int, 3> table_bgr{235, 235, 230};  ///< surface colour
  double puck_top_z = 0.01;       ///< height at which the puck's top face is drawn [m]
  double mallet_top_z = 0.02;     ///< height at which the mallet disc is drawn [m]
  std::uint64_t seed = 7;
};

void read_config(config::Node& n, MarkerConfig& c);
void read_config(config::Node& n, CameraConfig& c);
/// Loads configs/sim/camera.yaml-style files; throws config::ConfigError.
CameraConfig load_camera_config(const std::string& path);

/// The moving objects at mid-exposure, in the table frame.
struct SceneState {
  double puck_x = 0.0, puck_y = 0.0, puck_yaw = 0.0;  ///< [m], [rad]
  double puck_vx = 0.0, puck_vy = 0.0, puck_yaw_rate = 0.0;  ///< [m/s], [rad/s]
  bool puck_visible = true;   ///< false while the PA10 holds it
  double mallet_x = -0.86, mallet_y = 0.0;   ///< mallet disc centre [m]
  double mallet_vx = 0.0, mallet_vy = 0.0;   ///< [m/s]
};

/// A rendered frame: BGR8, row-major, stride = 3 * width.
struct CameraFrame {
  int width = 0, height = 0;
  std::vector<std::uint8_t> bgr;
  std::int64_t exposure_start_ns = 0;  ///< exposure opens
  std::int64_t exposure_ns = 0;        ///< exposure length
  std::int64_t stamp_ns = 0;           ///< mid-exposure: the instant the image shows
  std::uint64_t sequence = 0;
};

class CameraModel {
 public:
  /// Throws std::invalid_argument for impossible configurations (sizes, focal lengths, unknown
  /// dictionary, marker ids outside it).
  explicit CameraModel(const CameraConfig& config = {});

  const CameraConfig& config() const { return config_; }
  cv::Matx33d camera_matrix() const;
  cv::Mat distortion() const;
  /// Rotation and translation from the table frame to the camera frame (x_cam = R x_table + t).
  cv::Matx33d rotation_table_to_camera() const { return R_; }
  cv::Vec3d translation_table_to_camera() const { return t_; }

  /// Pixel coordinates of table-frame points through the full calibration (with distortion).
  std::vector<cv::Point2d> project(const std::vector<cv::Point3d>& table_points) const;
  /// The four corners of a marker in the table frame, in ArUco's order (top-left, top-right,
  /// bottom-right, bottom-left of the marker image, which lies with its top towards +y and its
  /// right towards +x).
  std::array<cv::Point3d, 4> marker_corners(const MarkerConfig& marker) const;

  /// Renders one frame of `scene` into `out` (resized as needed). Deterministic for a given
  /// seed and call order.
  void render(const SceneState& scene, std::int64_t exposure_start_ns, CameraFrame& out);
  /// The same into a cv::Mat (CV_8UC3).
  void render(const SceneState& scene, std::int64_t exposure_start_ns, cv::Mat& out);

 private:
  void build_background();
  void draw_disc(cv::Mat& roi_img, const cv::Point2d& roi_origin, double x, double y, double z,
                 double radius, const cv::Scalar& colour, double yaw, bool mark) const;
  void draw_moving(cv::Mat& img, double x, double y, double vx, double vy, double yaw,
                   double yaw_rate, double z, double radius, const cv::Scalar& colour, bool mark,
                   double gain);

  CameraConfig config_;
  cv::Matx33d R_;
  cv::Vec3d t_;
  cv::Mat K_, dist_, rvec_, tvec_;
  cv::Mat background_;   // CV_8UC3, static scene with the illumination gradient
  cv::Mat noise_pool_;   // CV_16SC3, larger than a frame; a random window per frame
  cv::RNG rng_;
  std::uint64_t sequence_ = 0;
};

}  // namespace airhockey::camera_model
