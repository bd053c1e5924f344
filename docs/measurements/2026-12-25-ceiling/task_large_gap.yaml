# The air hockey hitting task (ATACOM paper, Sec. VII-D and Appendix A) over the in-process
# simulation. Table frame, metres, seconds, radians. Loaded by hitting_task::load_task_config.
profile: large_gap
sim_config_dir: ../../../configs/sim           # with driver.yaml, camera.yaml, pa10.yaml (camera disabled here)
safety_config: ../../../configs/safety/safety.yaml   # the safety service's file: filter, ATACOM and its constraints, step 4, command timing
horizon: 150                     # control steps at 50 Hz: 3 s, one shot (set-up ~1 s, strike, ~1.5 s of puck travel);
                                 # the lab's public code uses 2-10 s; the horizon cuts, it does not end (no r_pg)
action_scale: 1.0                # action in [-1, 1] x this x the velocity limits -> ATACOM's action [rad/s]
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
puck_observation:                # what the DDS pipeline gives the learner (the fine-tuning probe's --puck-observation camera)
  mode: camera
