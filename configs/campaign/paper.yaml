# The paper's real-robot campaign (Sec. VII-E, Table VI): 100 collection episodes with the
# pre-trained policy, 100 value-function update batches, 3000 fine-tuning episodes with an
# evaluation of 100 episodes every 500. On the simulator's real-world profile.
#   airhockey campaign run configs/campaign/paper.yaml --run-dir runs/paper
name: paper
profile: real_world
horizon_steps: 150
seed: 0
collect_episodes: 100
value_batches: 100
value_steps_per_batch: 150
finetune_episodes: 3000
eval_every: 500
eval_episodes: 100
eval_before_finetune: true
eval_seed: 1000
start: {x_min: -0.7, x_max: -0.2, y_max: 0.39105}
reset_tolerance_m: 0.06     # the real-world air flow drifts a placed puck (docs/campaign.md)
violation_tolerance: 1.0e-4
max_attempts: 5
operator_clear_after_s: 5.0  # against the simulator: the coordinator clears a reset fault as the lab's operator would
operator_max_clears: 3       # ... at most 3 times in a row (then it waits for a person)
