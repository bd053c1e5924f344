# airhockey-safety: ATACOM between the learner and the robot driver (docs/safety.md).
# Times in s, angles in rad, velocities in rad/s; constraint values in rad (joint rows) or m.
control_period_s: 0.02        # one command per 50 Hz control step
action_filter_ratio: 0.3      # r_u of u = r_u u_sample + (1 - r_u) u_prev (the paper)

# The one file of the action path's settings: the safety service and the in-process hitting task
# (pre-training, the striker, the probes) both build their path from it (safety::make_action_path).
nominal_model:
  # The 21 constraints and the ATACOM settings (lambda, slack, tolerances: there, and only there);
  # atacom.velocity_limit there are the TRUE limits. lambda, slack, slack_tolerance,
  # drift_clipping, rank_threshold, smooth_basis and beta may be overridden here for experiments.
  constraints_file: ../atacom/airhockey_constraints.yaml
  velocity_limit_scale: 1.0   # nominal model limits = this x the true ones (Sec. VII-D study)
  # Scale ATACOM's tangential part so that the driver can reach the command within its
  # acceleration limit (the drift/contraction part kept whole): common/safety action_path.hpp.
  # Off: uniformly random actions overshoot the mallet band by up to 1.4 cm (docs/safety.md).
  acceleration_aware: true
  acceleration_per_velocity: 9.5   # the driver's reference acceleration: 0.95 x 10 x the velocity limit [1/s]
  reference_velocity_scale: 0.95   # the driver's reference velocity: 0.95 x the velocity limit
  # Step 4's rule: braking_distance (the fastest reachable command on ATACOM's line from which
  # the arm can still brake before every bound) or drift_cap (2026-12-12: within
  # drift_reach_factor x one period's reach of the contraction command; slow). docs/safety.md.
  reach_rule: braking_distance
  braking_distance_fraction: 0.5   # (B) may use this fraction of each row's distance to its bound
  braking_lag_periods: 1.0         # (B): the plant goes on at the command this many periods before braking takes hold
  braking_acceleration_scale: 0.75 # (B) predicts the braking ramp at this fraction of the driver's acceleration (the reach uses all of it)
  drift_reach_factor: 1.0          # drift_cap only
  # The residual margin (docs/safety.md, "The residual margin"): each row's largest recent error of
  # the path's own one-period prediction (measured against the next joint state), forgotten by a
  # factor e every residual_margin_periods; (B) subtracts it from the row's distance, and ATACOM's
  # row is tightened by residual_margin_scale x it (k + m <= 0). 0 / 0: off.
  residual_margin_periods: 10000   # 200 s of control periods
  residual_margin_scale: 3.0
  residual_margin_max: 0.005       # [m or rad]: a larger error is a jump, not a residual; the tightening's bound

# When a command runs (docs/safety.md, "Command timing"): a command computed at the joint state of
# stamp t starts at t + latency; the plant lags the reference by the tracking lag. The action path
# computes ATACOM and its braking check at the state where the command will start. Identified on
# line from the joint states against the commands sent; until then the values below are assumed
# (one period late: a driver that waits for its next segment, or any real-time loop).
command_timing:
  identify: true
  latency_s: 0.02              # assumed until identified [s]
  tracking_lag_s: 0.0          # assumed until identified [s]
  max_latency_s: 0.045         # identified beyond this: the service refuses to run (fault) [s]
  max_tracking_lag_s: 0.012    # the same for the lag [s]

guards:
  action_timeout_s: 0.03           # no action for 1.5 periods of joint-state time: late
  joint_state_max_age_s: 0.01      # action stamped 10 ms after our newest joint state: stale
  joint_state_timeout_wall_s: 0.2  # no joint state for 200 ms of our own clock: stale
  action_limit_scale: 1.0          # |a_i| <= 1.0 x the nominal velocity limit, else malformed
  violation_tolerance: 1.0e-4      # k_i > 0.1 mm (or 0.1 mrad): a violation
  fault_threshold: 0.02            # k_i > 2 cm (or 20 mrad): fault, controlled stop, latched
  stop_time_s: 0.25                # controlled stop: every joint at rest within 0.25 s

homing:
  mallet_position: [0.65, 0.0, 0.1645]   # robot base frame, the simulator's home
  seed: [0.0, 0.7, 0.0, -1.3, 0.0, 1.0, 0.0]
  gain: 2.0                    # mallet: 2 (p_home - p); joints: 2 (q_home - q) in the mallet Jacobian's null space [1/s]
  damping: 0.05                # of the mallet Jacobian's damped pseudo-inverse [m]
  speed_scale: 0.3
  position_tolerance: 0.01
  velocity_tolerance: 0.05
  timeout_s: 20.0
  # Leaving a bound: while homing, each constraint row's slack is floored where its slack rate
  # reaches this value (0.1: 0.024 rad on a joint row, 9.5 mm on a Cartesian row). An arm resting
  # on a bound is moved inwards to there by the contraction, and can leave; with the plain slack
  # tolerance (0) the bound holds it, and joint friction can keep it there past the timeout.
  escape_slack_rate: 0.1
