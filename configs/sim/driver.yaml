# The iiwa's low-level driver (facts sheet gains and limits).
kp: [1500, 1500, 1200, 1200, 1000, 1000, 500]   # N m/rad
kd: [60, 80, 60, 30, 10, 1, 0.5]                # N m s/rad
limits:
  position_upper: [2.96706, 2.0944, 2.96706, 2.0944, 2.96706, 2.0944, 3.05433]  # rad, hard
  soft_margin: 0.0349066                         # 2 deg inside the hard limits
  velocity: [1.48353, 1.48353, 1.74533, 1.30900, 2.26893, 2.35619, 2.35619]    # rad/s
  acceleration: [14.8353, 14.8353, 17.4533, 13.0900, 22.6893, 23.5619, 23.5619]  # 10 x velocity
  torque: [320, 320, 176, 176, 110, 40, 40]      # N m
control_period_s: 0.02
tick_s: 0.001
command_timeout_s: 0.04    # 2 control periods, then a safe stop
feed_forward: true
resync_error: 0.3
reference_limit_scale: 0.95
# When a new command starts: next_segment, at the next segment boundary (up to a period late);
# on_arrival, at once: the running segment is re-planned from the current reference. A command
# that arrives at a boundary (lock-step without delays) gets the same segment either way; with
# the real-world profile's 4 ms command delay on_arrival runs it 6 ms after its joint state instead
# of 22 (docs/safety.md, "Command timing"). The safety path predicts either (it identifies which).
command_start: on_arrival
