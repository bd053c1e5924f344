# The fine-tuning confirmation over DDS on the nominal profile (the control: no gap) (docs/campaign.md, "Over DDS"):
# the shipped learner (configs/sac/finetune.yaml) for 1000 training episodes (100 collection + 900
# fine-tuning) from the shipped policy, evaluations of 200 fixed starts at 0, 450 and 900.
#   airhockey campaign run configs/campaign/nominal_confirm.yaml --run-dir runs/nominal_confirm
name: nominal_confirm
profile: nominal
horizon_steps: 150
seed: 0
collect_episodes: 100
value_batches: 50
value_steps_per_batch: 150
finetune_episodes: 900
eval_every: 450
eval_episodes: 200
eval_before_finetune: true
eval_seed: 1000
start: {x_min: -0.7, x_max: -0.2, y_max: 0.39105}
reset_tolerance_m: 0.06     # as on the real-world profile (like for like)
violation_tolerance: 1.0e-4
max_attempts: 5
operator_clear_after_s: 5.0  # against the simulator: the coordinator clears a reset fault as the lab's operator would
operator_max_clears: 3       # ... at most 3 times in a row (then it waits for a person)
