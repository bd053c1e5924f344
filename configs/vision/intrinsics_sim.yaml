# Intrinsics of the simulator's camera (the values of configs/sim/camera.yaml: its datasheet).
# No table pose: airhockey-vision finds it from the markers at start (markers.yaml).
method: config
intrinsics:
  width: 640
  height: 480
  fx: 530.0
  fy: 531.5
  cx: 322.0
  cy: 236.5
  distortion: [-0.08, 0.02, 0.001, -0.0005, 0.0]   # k1 k2 p1 p2 k3
