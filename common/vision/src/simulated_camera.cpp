#include "vision/simulated_camera.hpp"

namespace airhockey::vision {

Calibration calibration_of(const camera_model::CameraConfig& c) {
  Calibration cal;
  cal.intrinsics.width = c.width;
  cal.intrinsics.height = c.height;
  cal.intrinsics.fx = c.fx;
  cal.intrinsics.fy = c.fy;
  cal.intrinsics.cx = c.cx;
  cal.intrinsics.cy = c.cy;
  cal.intrinsics.distortion = c.distortion;
  cal.table_pose = TablePose::from_camera_position_rpy(c.position, c.rpy);
  cal.method = "config";
  return cal;
}

}  // namespace airhockey::vision
