# The memory check: 1000 fine-tuning episodes on the real-world profile from the
# shipped pre-trained policy, with every phase of the long campaign but short collection, value
# pre-training and evaluation blocks (about 1060 episodes, ~1 h on a quiet 2-core VM). Its
# RUN/memory.csv (every service's resident memory every 30 s) is the figure in docs/campaign.md.
#   airhockey campaign run configs/campaign/memory_check.yaml --run-dir runs/memory_check
name: memory_check
profile: real_world
horizon_steps: 150
seed: 0
collect_episodes: 10
value_batches: 10
value_steps_per_batch: 150
finetune_episodes: 1000
eval_every: 250
eval_episodes: 10
eval_before_finetune: true
eval_seed: 1000
start: {x_min: -0.7, x_max: -0.2, y_max: 0.39105}
reset_tolerance_m: 0.06     # the real-world air flow drifts a placed puck (docs/campaign.md)
violation_tolerance: 1.0e-4
max_attempts: 5
operator_clear_after_s: 5.0
operator_max_clears: 3
