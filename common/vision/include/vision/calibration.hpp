#pragma once
// Camera calibration for puck tracking: intrinsics and distortion, and the pose of the table in
// the camera frame.
//
// Frames: the TABLE frame (origin at the table centre, x towards the opponent, z up, playing
// surface at z = 0) and OpenCV's camera frame (z along the optical axis, x right, y down).
// The pose maps table points into the camera: x_cam = R x_table + t (R from the Rodrigues vector
// rvec). Intrinsics in pixels, pixel centres at integer coordinates, distortion in OpenCV's
// (k1, k2, p1, p2, k3) model. Units: metres, radians, pixels.
//
// Sources of a calibration:
//  - intrinsics from a file (a lab's datasheet or a previous calibration), or computed by
//    calibrate_intrinsics() from several images of a chessboard or a ChArUco board;
//  - the table pose from the ArUco markers in view (calibrate_table_pose_markers(), marker
//    positions in the table frame from a MarkerLayout) or from measured correspondences of table
//    points and pixels (calibrate_table_pose_points()).
// Every calibration computes its RMS reprojection error and is refused with a CalibrationError
// when that error exceeds the caller's bound. Calibrations are stored as YAML files
// (save_calibration / load_calibration).

#include <array>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

namespace airhockey::config {
class Node;
}

namespace airhockey::vision {

/// Thrown when a calibration cannot be computed or does not fit its bound; what() says why and
/// by how much.
class CalibrationError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct Intrinsics {
  int width = 640, height = 480;  ///< image size the intrinsics belong to [px]
  double fx = 530.0, fy = 530.0;  ///< [px]
  double cx = 319.5, cy = 239.5;  ///< [px]
  std::array<double, 5> distortion{0, 0, 0, 0, 0};  ///< k1 k2 p1 p2 k3

  cv::Matx33d camera_matrix() const { return {fx, 0, cx, 0, fy, cy, 0, 0, 1}; }
  cv::Mat distortion_mat() const;  ///< 1x5 CV_64F
};

/// Pose of the table in the camera frame: x_cam = R(rvec) x_table + tvec.
struct TablePose {
  std::array<double, 3> rvec{0, 0, 0};  ///< Rodrigues rotation vector [rad]
  std::array<double, 3> tvec{0, 0, 0};  ///< [m]

  cv::Matx33d rotation() const;
  cv::Vec3d translation() const { return {tvec[0], tvec[1], tvec[2]}; }
  /// Camera centre in the table frame [m].
  cv::Vec3d camera_position() const;
  /// Camera orientation in the table frame as roll-pitch-yaw (R_table_cam = Rz Ry Rx) [rad],
  /// the convention of camera_model::CameraConfig::rpy.
  std::array<double, 3> camera_rpy() const;
  static TablePose from_camera_position_rpy(const std::array<double, 3>& position,
                                            const std::array<double, 3>& rpy);
};

/// A complete calibration as stored in a file.
struct Calibration {
  Intrinsics intrinsics;
  std::optional<TablePose> table_pose;  ///< absent: to be found from the markers at start
  double intrinsics_rms_px = 0.0;       ///< reprojection RMS of the intrinsic calibration (0: given)
  double pose_rms_px = 0.0;             ///< reprojection RMS of the table pose
  int pose_points = 0;                  ///< correspondences the pose was computed from
  std::string method = "config";        ///< "config", "chessboard", "charuco", "markers", "points"
};

void read_config(config::Node& n, Intrinsics& c);
void read_config(config::Node& n, TablePose& c);
void read_config(config::Node& n, Calibration& c);

/// Loads a calibration YAML (unknown keys and out-of-range values are config::ConfigErrors
/// naming the file and key).
Calibration load_calibration(const std::string& path);
/// Writes a calibration YAML that load_calibration() reads back exactly (17 significant digits).
void save_calibration(const std::string& path, const Calibration& calibration);

// ---------------------------------------------------------------------------------------------
// Intrinsic calibration from board images.

struct BoardConfig {
  std::string type = "chessboard";   ///< "chessboard" or "charuco"
  int squares_x = 9;                 ///< squares along the board's x (columns)
  int squares_y = 7;                 ///< squares along y (rows)
  double square_size = 0.03;         ///< [m]
  double marker_size = 0.022;        ///< ChArUco marker side [m]
  std::string dictionary = "DICT_4X4_50";  ///< ChArUco dictionary
};
void read_config(config::Node& n, BoardConfig& c);

struct IntrinsicsResult {
  Intrinsics intrinsics;
  double rms_px = 0.0;     ///< RMS reprojection error over every corner used
  int views_used = 0;      ///< images in which the board was found
  int points_used = 0;
};

/// Calibrates intrinsics and distortion (k1, k2, p1, p2, k3) from images of `board`. Throws
/// CalibrationError when fewer than `min_views` images show the board or when the RMS
/// reprojection error exceeds `max_rms_px`.
IntrinsicsResult calibrate_intrinsics(const std::vector<cv::Mat>& images, const BoardConfig& board,
                                      double max_rms_px = 1.0, int min_views = 4);

// ---------------------------------------------------------------------------------------------
// Table pose.

/// One ArUco marker lying on the table (or the rim tops), axis-aligned with the table: its image
/// top towards +y, its right towards +x.
struct MarkerPlacement {
  int id = 0;
  std::array<double, 2> center{0, 0};  ///< table frame [m]
  double z = 0.0;                      ///< height of the marker plane [m]
};
struct MarkerLayout {
  std::string dictionary = "DICT_4X4_50";
  double marker_size = 0.12;  ///< side including the black border [m]
  std::vector<MarkerPlacement> markers{{0, {-0.85, 0.72}, 0.0}, {1, {0.85, 0.72}, 0.0},
                                       {2, {0.85, -0.72}, 0.0}, {3, {-0.85, -0.72}, 0.0}};
  /// Table-frame corners of a marker in ArUco's order (top-left, top-right, bottom-right,
  /// bottom-left of the marker image).
  std::array<cv::Point3d, 4> corners(const MarkerPlacement& m) const;
};
void read_config(config::Node& n, MarkerPlacement& c);
void read_config(config::Node& n, MarkerLayout& c);

/// OpenCV's predefined dictionary id for a name such as "DICT_4X4_50"; throws
/// std::invalid_argument for an unknown name.
int aruco_dictionary_id(const std::string& name);

struct PoseResult {
  TablePose pose;
  double rms_px = 0.0;     ///< RMS reprojection error of the correspondences used
  double max_px = 0.0;     ///< largest single reprojection error
  int points = 0;
  std::vector<int> marker_ids;  ///< markers found and used (markers method)
};

/// Table pose from correspondences of table points [m] and distorted pixels [px] (at least 4,
/// not all collinear). Throws CalibrationError when the pose cannot be solved or when its RMS
/// reprojection error exceeds max_rms_px.
PoseResult calibrate_table_pose_points(const std::vector<cv::Point3d>& table_points,
                                       const std::vector<cv::Point2d>& pixels,
                                       const Intrinsics& intrinsics, double max_rms_px = 1.0);

/// Table pose from the markers of `layout` found in one or more images (corners refined to
/// sub-pixel precision; markers not in the layout are ignored). Needs at least `min_markers`
/// distinct markers; throws CalibrationError otherwise or when the RMS reprojection error
/// exceeds max_rms_px.
PoseResult calibrate_table_pose_markers(const std::vector<cv::Mat>& images, const MarkerLayout& layout,
                                        const Intrinsics& intrinsics, double max_rms_px = 1.0,
                                        int min_markers = 3);

}  // namespace airhockey::vision
