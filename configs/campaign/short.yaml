# The main job's campaign (deploy/run.sh): every phase of the paper's campaign, a few episodes
# each, against the built-in simulator in lock-step. `airhockey campaign run configs/campaign/short.yaml`
name: short
profile: nominal            # the simulator's profile: nominal | real_world | large_gap
horizon_steps: 150          # the task's horizon (configs/hitting_task/task.yaml)
seed: 0                     # training starts: plan index i from (seed, i)
collect_episodes: 3         # data collection with the pre-trained policy
value_batches: 3            # value-function pre-training: update batches ...
value_steps_per_batch: 150  # ... of this many gradient steps
finetune_episodes: 4
eval_every: 2               # an evaluation block after every 2 fine-tuning episodes
eval_episodes: 2            # deterministic policy, the fixed evaluation starts
eval_before_finetune: true  # evaluation 0: the policy after value pre-training
eval_seed: 1000             # the evaluation starts (the pre-training command's)
warmup_transitions: 128     # the learner's replay warm-up (the SAC file's 4096 would hold this campaign's updates back)
start: {x_min: -0.7, x_max: -0.2, y_max: 0.39105}
reset_tolerance_m: 0.03
violation_tolerance: 1.0e-4
max_attempts: 5
operator_clear_after_s: 5.0  # against the simulator: the coordinator clears a reset fault as the lab's operator would
operator_max_clears: 3       # ... at most 3 times in a row (then it waits for a person)
