# dds_600/campaign.yaml again after the lock-step chain was fixed (docs/campaign.md): real world,
# 100 collection episodes, 50 value batches, 300 fine-tuning, evaluations of the 100 fixed starts
# before and after, frame synchronisation on; 1721 s here with two other campaigns beside it for
# the first 10 minutes.
#   airhockey campaign run docs/measurements/2026-12-24-frame-sync/dds_600_chain_fixed/campaign.yaml --run-dir runs/rw600_fixed
name: rw_fs_600_s23
profile: real_world
horizon_steps: 150
seed: 0
collect_episodes: 100
value_batches: 50
value_steps_per_batch: 150
finetune_episodes: 300
eval_every: 300
eval_episodes: 100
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
