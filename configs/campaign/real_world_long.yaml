# The long campaign quoted in the README: 1000 fine-tuning episodes on the real-world profile
# from the shipped pre-trained policy, evaluation of 100 episodes every 250.
#   airhockey campaign run configs/campaign/real_world_long.yaml --run-dir runs/real_world_long
name: real_world_long
profile: real_world
horizon_steps: 150
seed: 0
collect_episodes: 100
value_batches: 100
value_steps_per_batch: 150
finetune_episodes: 1000
eval_every: 250
eval_episodes: 100
eval_before_finetune: true
eval_seed: 1000
start: {x_min: -0.7, x_max: -0.2, y_max: 0.39105}
reset_tolerance_m: 0.06     # the real-world air flow drifts a placed puck (docs/campaign.md)
violation_tolerance: 1.0e-4
max_attempts: 5
operator_clear_after_s: 5.0  # against the simulator: the coordinator clears a reset fault as the lab's operator would
operator_max_clears: 3       # ... at most 3 times in a row (then it waits for a person)
