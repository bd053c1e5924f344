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
huber_delta: 1.0         # not given in the paper
target_entropy: {type: linear, start: -2.0, end: -7.0, steps: 3000, unit: episodes}
initial_replay_size: 4096
warmup_transitions: 4096
replay_capacity: 150000
# The temperature the pre-training ended with (configs/policy/pretrained_nominal.yaml's run: alpha
# 0.0204 at 600 000 steps). The exported policy does not carry it; the default 1.0 made the entropy
# term 50 x the pre-training's and the first real-world campaign's policy collapsed within 3
# fine-tuning episodes (docs/campaign.md). Set in session 12, not yet validated by a campaign.
initial_alpha: 0.02
