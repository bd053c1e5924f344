# The ceiling on large_gap (run 2026-12-25 to 600 000 steps, in two parts): the shipped agent trained on in process, on this profile, with the
# camera's puck (what the learner sees over DDS), Table V's SAC (fresh replay, warm-up 10 000).
#   build/bin/airhockey pretrain --config docs/measurements/2026-12-25-ceiling/pretrain_large_gap.yaml --out RUN
task_file: task_large_gap.yaml
sac_file: ../../../configs/sac/pretrain.yaml
initial_agent: ../../../configs/policy/pretrained_nominal_agent.ckpt
total_steps: 600000
eval_every_steps: 50000
eval_episodes: 200
eval_seed: 1000
checkpoint_every_episodes: 1
success_window: 100
plot: true
progress_interval_s: 5.0
