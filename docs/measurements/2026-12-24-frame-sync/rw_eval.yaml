name: rw_eval
profile: real_world
horizon_steps: 150
seed: 0
collect_episodes: 20
value_batches: 5
value_steps_per_batch: 150
finetune_episodes: 20
eval_every: 20
eval_episodes: 100
eval_before_finetune: true
eval_seed: 1000
start: {x_min: -0.7, x_max: -0.2, y_max: 0.39105}
reset_tolerance_m: 0.06
violation_tolerance: 1.0e-4
max_attempts: 5
operator_clear_after_s: 5.0
operator_max_clears: 3
