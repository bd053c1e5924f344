# The air hockey hitting task (ATACOM paper, Sec. VII-D and Appendix A) over the in-process
# simulation. Table frame, metres, seconds, radians. Loaded by hitting_task::load_task_config.
profile: nominal                 # configs/sim/<profile>.yaml: nominal | real_world
sim_config_dir: ../sim           # with driver.yaml, camera.yaml, pa10.yaml (camera disabled here)
constraints_file: ../atacom/airhockey_constraints.yaml   # the safety service's 21 constraints + ATACOM
horizon: 150                     # control steps at 50 Hz: 3 s, one shot (set-up ~1 s, strike, ~1.5 s of puck travel);
                                 # the lab's public code uses 2-10 s; the horizon cuts, it does not end (no r_pg)
action_filter_ratio: 0.3         # r_u (Table V)
action_scale: 1.0                # action in [-1, 1] x this x the velocity limits -> ATACOM's action [rad/s]
acceleration_aware: true         # the safety service's action path: tangential part scaled so the driver can reach the command (docs/safety.md)
reach_rule: braking_distance     # the safety service's nominal_model.reach_rule (keep the two equal)
braking_distance_fraction: 0.5   # the safety service's nominal_model.braking_distance_fraction
braking_lag_periods: 1.0         # the safety service's nominal_model.braking_lag_periods
acceleration_per_velocity: 9.5   # the safety service's nominal_model.acceleration_per_velocity [1/s]
braking_acceleration_scale: 0.75 # the safety service's nominal_model.braking_acceleration_scale
drift_reach_factor: 1.0          # the safety service's nominal_model.drift_reach_factor (drift_cap only)
start:                           # puck starts uniformly here (the robot's half of the table)
  x_min: -0.7
  x_max: -0.2
  y_max: 0.39105
reward:                          # r = r_pe + r_pv + r_pg (Appendix A)
  approach_gain: 10.0            # r_pe = 10 max(d_pe - |p_puck - p_ee|, 0)
  velocity_gain: 1.5             # r_pv = 1.5 vx_puck while x_puck > 0
  goal_offset: 1.5               # r_pg = (1.5 - |p_puck - p_goal|) / (1 - gamma) at the end
  goal_x: 0.974                  # p_goal: centre of the opponent's goal mouth
  goal_y: 0.0
  gamma: 0.99                    # the pre-training command uses the SAC config's gamma instead
violation_tolerance: 1.0e-4      # a constraint value above this counts as a violation (safety's)
seed: 0                          # training starts: episode e draws from (seed, e)
