# Provenance of pretrained_nominal.pt and pretrained_nominal_agent.ckpt: the SAC agent pre-trained
# in simulation on the nominal profile through the safety action path (braking_distance).
#  - pretrained_nominal.pt: the policy alone (sac::Policy; observation bounds inside the file).
#  - pretrained_nominal_agent.ckpt: the whole agent at the same step (actor, both critics, their
#    targets, the temperature, optimiser states): the fine-tuning campaign's learner starts from its
#    networks and temperature (configs/learner/learner.yaml initial_agent, sac::Agent::load_networks),
#    so that the value function it adapts is the one that goes with the policy (the paper, Sec. VII-E).
#    Its actor is exactly pretrained_nominal.pt (common/learner/test: ShippedAgentIsTheShippedPolicy).
file: pretrained_nominal.pt
sha256: 75770d381ccb91fec253059e7209cbbadc14d1f25364f166c48a5b1d3d3f7a7b
agent_file: pretrained_nominal_agent.ckpt
agent_sha256: c25419eba186dedd33911a91275ce1531be7b1b2ed3a41969219eae0ec7bb615
# Two runs. (1) 2026-12-15: 827 043 steps from random networks on the action path of that time
# (braking_distance, braking ramp predicted at the driver's whole acceleration):
#   build/bin/airhockey-pretrain --config configs/hitting_task/pretrain_long.yaml --out <run1> --no-progress
# (2) 2026-12-19: the action path's (B) now predicts the braking ramp at 0.75 of the driver's
# acceleration (braking_acceleration_scale, docs/safety.md), under which run 1's agent scored
# 0.86 nominal; its networks and temperature trained on for 300 050 steps (fresh replay, Table V):
#   build/bin/airhockey-pretrain --config configs/hitting_task/pretrain_continue.yaml --out <run2> --no-progress
#   build/bin/airhockey-pretrain --config configs/hitting_task/pretrain_continue.yaml --out <run2> --steps 300000 --no-progress
command: build/bin/airhockey-pretrain --config configs/hitting_task/pretrain_continue.yaml --out <run> --steps 300000 --no-progress
configs:
  pretrain: configs/hitting_task/pretrain_continue.yaml  # initial_agent: run 1's last checkpoint; evaluation of 100 every 25 000
  pretrain_run1: configs/hitting_task/pretrain_long.yaml # run 1: 3 M steps budget, evaluation of 100 episodes every 50 000
  task: configs/hitting_task/task.yaml                 # horizon 150, r_pg at absorbing ends, nominal profile, braking_acceleration_scale 0.75
  sac: configs/sac/pretrain.yaml                       # the paper's Table V
  constraints: configs/atacom/airhockey_constraints.yaml  # striker 0.585 m
seeds:
  task: 0          # training starts (episode e from (0, e))
  sac: 0           # SacConfig default
  evaluation: 1000 # the 100 fixed evaluation starts
commit: 182bbb7    # run 1 (2026-12-15); run 2 from the 2026-12-19 working tree on top of 47f7e9f (the commit that ships it)
snapshot:
  env_steps: 1127093   # 827 043 (run 1) + 300 050 (run 2)
  run2_env_steps: 300050
  run2_episodes: 5998
  run2_gradient_steps: 290033
  alpha: 0.0215    # the temperature at the snapshot
  wall_s: 2675     # run 1 2274 (2-core VM shared with builds and tests) + run 2 401 (quiet VM: 712-787 steps/s)
  selection: >-
    run 2's last checkpoint (its evaluations: docs/measurements/2026-12-19-pretrain-continue/eval.csv; 0.86 at 0 steps,
    0.63 at 25 000 after the fresh replay, 0.82-0.99 from 50 000 on, 0.98 at the end). Run 1's
    evaluations: docs/measurements/2026-12-15-pretrain/eval.csv.
evaluation:
  # build/bin/scripted_striker --policy configs/policy/pretrained_nominal.pt --episodes 100 --seed 1000 [--profile real_world]
  nominal_success: 0.98          # 100 evaluation starts, deterministic policy
  nominal_largest_constraint_m: 4.2e-5   # mallet_z_max; no episode above 1e-4
  nominal_mallet_speed_at_hit_m_s: {median: 1.63, p10: 1.26, p90: 2.00}
  real_world_success: 0.39       # the same on the real-world profile (paper, real robot: 0.12)
  real_world_largest_constraint_m: 1.6e-3   # mallet_z_max, 35 of 100 episodes above 1e-4
  # shipped_policy_test's exact figures (the first 50 of those starts, on today's path; the policy
  # and the simulator are deterministic: a change here is a change of the policy or the path). On
  # 2026-12-24 the 100 starts of the command above gave 0.99 (99 of 100), mallet at the hit 1.632 m/s.
  test_first_50: {successes: 50, hits: 50, mallet_speed_at_hit_median_m_s: 1.675}
  run1_agent_on_this_path: {nominal_success: 0.86, nominal_largest_constraint_m: 3.9e-4}
