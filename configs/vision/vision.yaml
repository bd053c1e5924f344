# airhockey-vision: camera frames -> puck detections (services/vision, docs/vision.md).
source: dds                  # dds: the camera-frame topic | video: cv::VideoCapture (below)
camera_id: sim_camera        # frames of this camera; the detections carry it too
video:                       # source: video
  # device: 0                # camera index (cv::VideoCapture); without it, path is opened
  path: ""                   # video file
  exposure_s: 0.004          # live camera: the stamp is the read time minus half of this
  loop: false
  realtime: true             # files: pace the frames at the file's rate
# Intrinsics (and optionally the table pose); paths relative to this file. Without a pose, the
# pose is found from the markers in the first frames, refused above max_reprojection_px.
calibration_file: intrinsics_sim.yaml
markers_file: markers.yaml
max_reprojection_px: 1.0
calibration_frames: 3
calibration_output: ""       # store the start-up calibration here ("" : nowhere)
detector:
  puck_radius: 0.03165       # [m]
  puck_top_z: 0.01           # the camera sees the puck's top face [m]
  red_ratio: 0.62            # puck pixel: r - max(g, b) > red_ratio * r
  min_red: 60
  morphology_kernel: 3       # opening [px]
  min_circularity: 0.6
  min_area_ratio: 0.35       # blob area / expected puck area
  max_area_ratio: 2.2
  track_frames: 3            # frames without the puck before the full-frame search
  roi_margin_px: 8.0
  roi_motion_gain: 0.5
  table_margin: 0.05         # [m] beyond the rims
  min_mark_fraction: 0.3     # yaw valid when this much of the white mark is seen
report_period_s: 10.0
min_detection_rate: 0.5      # below this the heartbeat says DEGRADED
max_queued_frames: 1         # frames waiting for processing: 1 = the newest only (real time); a
                             # lock-step campaign passes --queue-frames 8 (every frame processed)
