# 2D dynamic environment (paper Sec. VII-B, Table II, Table IV). Sizes the paper leaves open and
# why they were chosen:
arena: 2.0                    # square [0, 2] x [0, 2] m: 10 obstacles leave room to pass
robot_max_speed: 1.0          # [m/s] per axis (velocity limits of the safe command)
obstacle_radius: 0.15         # r_o [m]: the constraint is |p_r - p_o| > r_o
fixed_circle_radius: 0.25     # FIXED pattern: each obstacle circles its initial position
random_turn_rate: 3.0         # RANDOM motion: heading random walk, std [rad/sqrt(s)]; walls reflect
speed_scales: [0.5, 1.0, 1.5] # LOW / MEDIUM / HIGH: fraction of the robot's max speed (Sec. VII-B)
obstacle_counts: [2, 6, 10]
kp: 2.0                       # linear attractor u = Kp (p_t - p) [1/s]
target_tolerance: 0.05        # success when |p_r - p_t| < this [m]
start_clearance: 0.35         # obstacles start this far from robot and target [m]
min_target_distance: 1.0      # target at least this far from the robot start [m]
fd_noise_std: 0.03            # FD setting: Gaussian noise on the observed positions [m] (Sec. VII-B)
collision_tolerance: 0.0      # a collision is |p_r - p_o| < r_o - tolerance [m]
episodes: 1000                # per cell (Table IV)
horizon: 1000                 # steps (Table IV)
rate_hz: 100                  # control frequency (Sec. VII-A)
lambda: 20.0                  # contraction gain [1/s]
beta: 4.0                     # exponential slack (Table IV)
slack_tolerance: 1.0e-6       # Table IV
drift_clipping: true          # Table IV
seed: 1
