# The paper's simulation pre-training: 3 million steps with Table V's SAC (configs/sac/pretrain.yaml:
# initial replay and warm-up 10 000, replay 200 000, lr 3e-4 / 3e-4 / 5e-5, tau 0.001, H* = -2),
# evaluation of 100 episodes every 50 000 steps. Days on 2 cores: stop with Ctrl-C, resume with
# the same command.
task_file: task.yaml
sac_file: ../sac/pretrain.yaml
total_steps: 3000000
eval_every_steps: 50000
eval_episodes: 100
eval_seed: 1000
checkpoint_every_episodes: 1
success_window: 100
plot: true
progress_interval_s: 1.0
