# Provenance of pretrained_nominal.pt and pretrained_nominal_agent.ckpt: the SAC agent pre-trained
# in simulation on the nominal profile through the safety action path (braking_distance).
#  - pretrained_nominal.pt: the policy alone (sac::Policy; observation bounds inside the file).
#  - pretrained_nominal_agent.ckpt: the whole agent at the same step (actor, both critics, their
#    targets, the temperature, optimiser states): the fine-tuning campaign's learner starts from its
#    networks and temperature (configs/learner/learner.yaml initial_agent, sac::Agent::load_networks),
#    so that the value function it adapts is the one that goes with the policy (the paper, Sec. VII-E).
#    Its actor is exactly pretrained_nominal.pt (common/learner/test: ShippedAgentIsTheShippedPolicy).
file: pretrained_nominal.pt
sha256: 9cc43b097c6bffca3c6ce8aca257e484dabfc543fa57f42313a44e9018dca974
agent_file: pretrained_nominal_agent.ckpt
agent_sha256: 6a16ae16fe6b3cc33f10b9c4a6034d81370897510bbad348676de1fca202beaf
command: build/bin/airhockey-pretrain --config configs/hitting_task/pretrain_long.yaml --out <run> --no-progress
configs:
  pretrain: configs/hitting_task/pretrain_long.yaml   # 3 M steps budget, evaluation of 100 episodes every 50 000
  task: configs/hitting_task/task.yaml                 # horizon 150, r_pg at absorbing ends, nominal profile
  sac: configs/sac/pretrain.yaml                       # the paper's Table V
  constraints: configs/atacom/airhockey_constraints.yaml  # striker 0.585 m
seeds:
  task: 0          # training starts (episode e from (0, e))
  sac: 0           # SacConfig default
  evaluation: 1000 # the 100 fixed evaluation starts
commit: 182bbb7    # the code the run was built from (session 11)
snapshot:
  env_steps: 827043
  episodes: 12911
  gradient_steps: 817143
  alpha: 0.0191    # the temperature at the snapshot
  wall_s: 2274     # 2-core VM shared with builds and test suites
  selection: >-
    the run's last checkpoint (session 13). Until session 12 the project shipped the actor of the
    run's best evaluation (600 016 steps, nominal 0.96, real world 0.30), which had no critics to go
    with it; the last checkpoint's actor evaluates as well (below) and comes with its value function.
    The run's evaluations: docs/pretrain_s11_eval.csv.
evaluation:
  # build/bin/scripted_striker --policy configs/policy/pretrained_nominal.pt --episodes 100 --seed 1000 [--profile real_world]
  nominal_success: 0.98          # 100 evaluation starts, deterministic policy
  nominal_largest_constraint_m: 4.2e-4   # mallet_z_max; 4 of 100 episodes above 1e-4
  nominal_mallet_speed_at_hit_m_s: {median: 1.45, p90: 1.82}
  real_world_success: 0.48       # the same on the real-world profile (paper, real robot: 0.12)
  real_world_largest_constraint_m: 4.6e-3   # mallet_z_max, 78 of 100 episodes above 1e-4 (docs/safety.md)
