# airhockey-estimator: detections + joint states -> puck state and world state
# (services/estimator, docs/vision.md).
camera_id: sim_camera
joints_timeout_s: 0.1        # no joint state for this long (wall): world states on the detection clock
report_period_s: 10.0
world_state:
  control_rate_hz: 50.0
  puck_stale_s: 0.05         # no accepted detection for this long: puck_stale
  joints_stale_s: 0.01       # joint state older than this at the world-state stamp: joints_stale
  future_tolerance_s: 0.005  # stamps further ahead of the joint clock are refused
  clock_reset_s: 1.0         # a joint stamp this far back: the clock owner restarted
  resync_after: 3
  action_filter_ratio: 0.3   # r_u: must equal configs/safety/safety.yaml (checked by world_state_test)
  min_detection_confidence: 0.2
  table_margin: 0.1          # detections further outside the rims are refused [m]
  joint_position_margin: 0.1 # [rad] beyond the hard limits
  joint_velocity_factor: 1.5 # x the velocity limits
  max_action: 100.0
  # Lock-step frame synchronisation (estimator/world_state.hpp): off in real time; `airhockey
  # campaign run` turns it on for a lock-step simulator (--frame-sync-age, from the profile).
  frame_sync: {enabled: false, frame_age_s: 0.0205, timeout_s: 0.05}
  filter:
    table: {half_length: 0.974, half_width: 0.519, goal_half_width: 0.125, puck_radius: 0.03165}
    linear_damping: 0.5      # damping / mass [1/s] (0.005 N s/m, 0.01 kg)
    yaw_damping: 0.4         # yaw damping / inertia [1/s]
    rim_restitution: 0.7424
    rim_friction: 0.1418
    impact_delay_s: 0.0068   # the simulator's soft rim contact; ~0 for a rigid rim
    accel_noise: 0.1         # [m/s^2/sqrt(Hz)]
    yaw_accel_noise: 20.0    # [rad/s^2/sqrt(Hz)]
    impact_velocity_std: 0.08   # x |vn| per impact
    impact_spin_std: 5.0     # [rad/s] per impact
    position_std: 0.0008     # detection noise [m]
    yaw_std: 0.08            # [rad]
    initial_velocity_std: 3.0
    initial_spin_std: 30.0
    mallet_radius: 0.04815   # [m]
    mallet_restitution: 0.8  # mallet impact model (the mallet from forward kinematics)
    mallet_contact_margin: 0.01   # [m]
    mallet_velocity_std: 0.4 # [m/s] of a track restarted at a mallet hit
    gate_chi2: 13.82         # 2 dof, p = 0.999
    gate_chi2_yaw: 10.83     # 1 dof, p = 0.999
    reinit_after: 3          # consecutive agreeing rejections restart the track
    reinit_max_speed: 6.0    # [m/s]
    coast_after_s: 0.05
    lost_after_s: 0.5
