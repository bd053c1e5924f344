# SAC for the quick pre-training run (pretrain.yaml): Table V of the ATACOM paper except the
# replay warm-up, shortened from 10 000 to 2 000 transitions so that a few-minute run learns.
obs_dim: 33
act_dim: 7
hidden: [128, 128, 128]
activation: selu
gamma: 0.99
tau: 0.001
actor_lr: 3.0e-4
critic_lr: 3.0e-4
alpha_lr: 5.0e-5
batch_size: 64
critic_loss: mse
target_entropy: {type: constant, start: -2.0}
initial_replay_size: 2000
warmup_transitions: 2000
replay_capacity: 200000
seed: 0
num_threads: 1
blas_threads: 1
