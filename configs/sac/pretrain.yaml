# Simulation pre-training, exactly Table V of the ATACOM paper (air hockey, 3 M steps).
hidden: [128, 128, 128]
activation: selu
tau: 0.001
actor_lr: 3.0e-4
critic_lr: 3.0e-4
alpha_lr: 5.0e-5
batch_size: 64
critic_loss: mse
target_entropy: {type: constant, start: -2.0}
initial_replay_size: 10000
warmup_transitions: 10000
replay_capacity: 200000
