# SAC learner defaults (common/sac, struct airhockey::sac::SacConfig): the paper's simulation
# pre-training hyperparameters (ATACOM paper, Table V) with the replay capacity of Table VI.
obs_dim: 33              # Appendix A observation
act_dim: 7               # desired joint velocities, in [-1, 1] (the environment scales them)
hidden: [128, 128, 128]
activation: selu         # selu | relu
log_std_min: -20.0
log_std_max: 2.0
gamma: 0.99              # not in the paper's tables
tau: 0.001               # target network update ratio
actor_lr: 3.0e-4
critic_lr: 3.0e-4
alpha_lr: 5.0e-5
initial_alpha: 1.0
batch_size: 64
critic_loss: mse         # mse | huber
huber_delta: 1.0
target_entropy:
  type: constant         # constant | linear
  start: -2.0
  end: -7.0
  steps: 1
  unit: updates          # updates | episodes
initial_replay_size: 10000   # no gradient step before the replay holds this many transitions
warmup_transitions: 10000    # critics only until the replay holds more than this
replay_capacity: 150000
seed: 0
num_threads: 1
blas_threads: 1           # OpenBLAS pool size (0: leave alone); 1 avoids oversubscription
