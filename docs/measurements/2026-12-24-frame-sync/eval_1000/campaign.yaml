# The shipped policy on 1000 real-world evaluation starts (a reset before each), frame
# synchronisation on, after the lock-step fixes; 1755 s alone on the 2-core VM.
#   airhockey campaign run docs/measurements/2026-12-24-frame-sync/eval_1000/campaign.yaml --run-dir runs/fs_eval1000
name: rw_fs_eval1000
profile: real_world
horizon_steps: 150
seed: 0
collect_episodes: 0
value_batches: 0
value_steps_per_batch: 150
finetune_episodes: 0
eval_every: 300
eval_episodes: 1000
eval_before_finetune: true
eval_seed: 1000
start: {x_min: -0.7, x_max: -0.2, y_max: 0.39105}
reset_tolerance_m: 0.06     # the real-world air flow drifts a placed puck (docs/campaign.md)
violation_tolerance: 1.0e-4
max_attempts: 5
operator_clear_after_s: 5.0  # against the simulator: the coordinator clears a reset fault as the lab's operator would
operator_max_clears: 3       # ... at most 3 times in a row (then it waits for a person)
referee_traces: all
frame_sync: true
