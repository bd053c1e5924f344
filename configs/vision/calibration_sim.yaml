# Camera calibration for airhockey-vision (written by airhockey-vision-calibrate).
# Table frame: origin at the table centre, x towards the opponent, z up.
# x_cam = R(rvec) x_table + tvec; pixels with centres at integers; distortion k1 k2 p1 p2 k3.
method: markers
intrinsics:
  width: 640
  height: 480
  fx: 530
  fy: 531.5
  cx: 322
  cy: 236.5
  distortion: [-0.080000000000000002, 0.02, 0.001, -0.00050000000000000001, 0]
intrinsics_rms_px: 0
# camera centre in the table frame: [0.0300, -0.0218, 2.0500] m, rpy [3.11236, 0.01991, 0.01504] rad
table_pose:
  rvec: [-3.1119689809081739, -0.023856091439325489, 0.03063379706249602]
  tvec: [0.011177812488680525, -0.082164515745468292, 2.0486771555515348]
pose_rms_px: 0.097226536859081822
pose_points: 16
