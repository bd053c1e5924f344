# The emulated camera above the table: slightly offset and tilted, with barrel distortion, so
# that calibration (ArUco markers at known positions) has something to find.
width: 640
height: 480
fx: 530.0
fy: 531.5
cx: 322.0
cy: 236.5
distortion: [-0.08, 0.02, 0.001, -0.0005, 0.0]   # k1 k2 p1 p2 k3
position: [0.03, -0.02, 2.05]                    # camera centre, table frame [m]
rpy: [3.1115927, 0.02, 0.015]                    # roll pitch yaw [rad]; pi,0,0 = straight down
rate_hz: 120.0
exposure_s: 0.004
noise_std: 2.0              # overridden by the profile's sensors.camera_noise_std
lighting_variation: 0.05    # overridden by the profile's sensors.camera_lighting_variation
lighting_gradient: 0.15
aruco_dictionary: DICT_4X4_50
marker_size: 0.12
markers:
  - {id: 0, center: [-0.85, 0.72]}
  - {id: 1, center: [0.85, 0.72]}
  - {id: 2, center: [0.85, -0.72]}
  - {id: 3, center: [-0.85, -0.72]}
puck_bgr: [40, 40, 220]
mallet_bgr: [160, 60, 20]
table_bgr: [235, 235, 230]
puck_top_z: 0.01
mallet_top_z: 0.02
seed: 7
