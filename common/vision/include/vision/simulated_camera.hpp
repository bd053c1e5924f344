#pragma once
// The calibration a simulated camera really has: intrinsics, distortion and table pose taken from
// its camera_model::CameraConfig (the ground truth that calibration and detection are measured
// against in tests and benchmarks).

#include "camera_model/camera_model.hpp"
#include "vision/calibration.hpp"

namespace airhockey::vision {

/// Calibration (method "config") equal to the simulated camera's configuration.
Calibration calibration_of(const camera_model::CameraConfig& camera);

}  // namespace airhockey::vision
