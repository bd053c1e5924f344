# Continued pre-training: the shipped agent (networks and temperature) trained on through the
# current action path, on the nominal profile, with Table V's SAC (fresh replay, initial replay
# and warm-up 10 000). Used when the action path changes under a trained agent (2026-12-19:
# braking_acceleration_scale 0.75, docs/sac.md).
#   build/bin/airhockey pretrain --config configs/hitting_task/pretrain_continue.yaml --out runs/pretrain_continue
task_file: task.yaml
sac_file: ../sac/pretrain.yaml
initial_agent: ../policy/pretrained_nominal_agent.ckpt
total_steps: 150000
eval_every_steps: 25000
eval_episodes: 100
eval_seed: 1000
checkpoint_every_episodes: 1
success_window: 100
plot: true
progress_interval_s: 1.0
