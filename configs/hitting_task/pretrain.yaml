# airhockey-pretrain's default: a small budget that runs in a few minutes on 2 cores (the README's
# command). The paper's 3 M-step run is pretrain_long.yaml.
task_file: task.yaml
sac_file: sac_quick.yaml
total_steps: 20000             # environment steps (50 Hz control steps)
eval_every_steps: 5000         # evaluations at 0, 5000, ... and at the end
eval_episodes: 10              # deterministic policy, the same 10 starts every time
eval_seed: 1000
checkpoint_every_episodes: 1   # agent checkpoint after every episode (the replay file is per episode anyway)
success_window: 100            # rolling training success rate over the last 100 episodes
plot: true                     # curve.png with gnuplot after every evaluation
progress_interval_s: 0.5
