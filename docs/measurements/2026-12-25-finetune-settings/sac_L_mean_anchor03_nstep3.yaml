# L_mean_anchor03_nstep3: K with the pull at weight 0.3 (on the mean action).
# configs/sac/finetune.yaml with the lines at the end added.
# Real-robot fine-tuning, Table VI of the ATACOM paper; other values as in pre-training (Table V).
# The target entropy decays linearly from -2 to -7 over the 3000 fine-tuning episodes.
hidden: [128, 128, 128]
activation: selu
tau: 0.001
actor_lr: 1.0e-4
critic_lr: 1.0e-4
alpha_lr: 5.0e-5
batch_size: 64
critic_loss: huber
# Not given in the paper. With 1.0 the loss is nearly L1 at the scale of these values (returns of
# about 225 and r_pg up to hundreds): the critic adapts slowly to the real-world data while the
# actor follows it, and the in-process fine-tuning on the real-world profile fell from 0.52 to
# 0.24-0.28 evaluation success within 400-500 episodes (2 seeds); with 10.0: 0.36-0.68 (3 seeds,
# dips and recovers). build/bin/finetune_probe, docs/campaign.md (2026-12-15).
huber_delta: 10.0
target_entropy: {type: linear, start: -2.0, end: -7.0, steps: 3000, unit: episodes}
initial_replay_size: 4096
warmup_transitions: 4096
replay_capacity: 150000
# The temperature when the learner starts from an exported policy alone (initial_policy): the
# pre-training's end (0.019). The shipped learner starts from the whole pre-trained agent
# (initial_agent), whose checkpoint carries its own temperature, so this value is not used there.
# With the default 1.0 the first real-world campaign's policy collapsed within 3 fine-tuning
# episodes; with 0.02 and fresh critics it held 14 (docs/campaign.md).
initial_alpha: 0.02
policy_anchor: {type: constant, start: 0.3}
n_step: 3
policy_anchor_action: mean
