# airhockey-simulator: the DDS service around the simulation (services/simulator).
# The physics, driver, camera and PA10 numbers are in this folder's other files.
profile: nominal          # nominal | real_world | large_gap: <config_dir>/<profile>.yaml
config_dir: .             # folder of the profile, driver.yaml, camera.yaml, pa10.yaml (relative to this file)
# constraints_file: the constraints file whose striker block places the model's universal joint
#   (relative to this file); left out: the source tree's configs/atacom/airhockey_constraints.yaml,
#   the file the safety service reads.
clock:
  mode: real_time         # real_time | scaled | lock_step
  time_scale: 1.0         # scaled: simulated seconds per wall second (2.0 twice as fast, 0.5 half)
  lock_step_timeout_s: 0.2         # lock_step: no command for this long (wall) ...
  lock_step_on_timeout: advance    # ... advance one control period anyway | hold
  lock_step_republish_s: 0.25      # lock_step: repeat the newest state while waiting (late joiners)
  lock_step_vision_lag_s: 0.045    # lock_step: a tick waits until the newest puck detection is at most this old
                                   # (below the estimator's coast_after_s); 0: off. Starts with the first detection.
  lock_step_vision_wait_s: 0.25    # ... for at most this long (wall); then unpaced until the next detection
  max_lag_s: 0.05         # real_time/scaled: further behind than this -> new time base, no burst
  realtime_priority: 10   # real_time: SCHED_FIFO priority of the physics thread; 0: normal scheduling.
                          # Without CAP_SYS_NICE a warning is logged and it runs normally.
camera:
  enabled: true
  camera_id: sim_camera
  queue_depth: 2          # frames waiting for the publisher thread (real time drops the oldest)
pa10:
  state_period_s: 0.05    # PA10 state every 50 ms (simulated) and on every change
  home_position: [0.0, 0.9, 0.45]   # emulated gripper home beside the table, table frame [m]
  transit_height: 0.15
  grip_height: 0.01
operator:                 # the lab's operator: puts back a puck the PA10 cannot reach when the
  enabled: true           # reset sequencer's status says it waits for the operator
  delay_s: 3.0            # that long after it asked (simulated time) [s]
  place: [-0.5, 0.0]      # where the operator puts it, at rest, table frame [m]
goal_return:              # the table's return chute: a scored puck drops through the goal and comes
  enabled: true           # back onto the surface, at rest, for the PA10 to pick (no person needed)
  delay_s: 2.0            # that long after the goal (simulated time) [s]
  place_away: [0.75, -0.25]  # where a puck from the opponent's goal (+x) comes back, table frame [m]
  place_home: [-0.5, -0.25]  # ... from the robot's own goal (-x); both on the -y half, where the
                             # real-world air flow is below the puck's sliding friction
initial_puck: [-0.5, 0.0] # puck at rest here at start, table frame [m]
report_period_s: 10.0     # timing statistics in the log this often
command_watchdog:         # the joint velocity command stream (docs/simulator.md, "A command stream that stops")
  stall_after_s: 1.0      # no command this long while their writer's heartbeat says it wrote more: stalled
  retry_after_s: 2.0      # the reader re-created at once, again every this long while it lasts
  min_samples_ahead: 5    # the writer at least this many commands past the last one received
