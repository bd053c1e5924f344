# Provenance of pretrained_nominal.pt: the SAC policy pre-trained in simulation on the nominal
# profile through the safety action path (braking_distance). Loaded by sac::Policy (observation
# bounds inside the file); the fine-tuning campaign (issue 13, not built yet) is to start from it.
file: pretrained_nominal.pt
sha256: 0d7124a283d46be3fe5aa5293212076453b0fd3e4ced33ec98f8f761e7283324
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
  env_steps: 600016
  episodes: 8541
  gradient_steps: about 590 000
  wall_s: 1763     # 2-core VM shared with builds and test suites
  selection: the best of the run's evaluations so far (evaluations every 50 000 steps; eval.csv in docs/pretrain_s11_eval.csv)
evaluation:
  nominal_success: 0.96          # 100 evaluation starts, deterministic policy (the run's evaluation 12)
  nominal_mean_return: 225.2
  nominal_largest_constraint_m: 1.64e-4   # mallet_z_max; 1 of 100 episodes above 1e-4
  nominal_mallet_speed_at_hit_m_s: {median: 1.40, p90: 1.69}
  real_world_success: 0.30       # build/bin/scripted_striker --policy ... --profile real_world (paper, real robot: 0.12)
  real_world_largest_constraint_m: 5.9e-3   # mallet_z_max, 73 of 100 episodes above 1e-4 (docs/safety.md)
