# 2D static environment (paper Sec. V-A Fig. 4 and Sec. VII-A Fig. 7a): a velocity-controlled
# point s' = u_s, a circular obstacle and box bounds, a constant action u = [1, 0] from several
# starts, for linear and exponential slack and several beta. The paper leaves the sizes open:
arena: [0.0, 4.0, 0.0, 3.0]     # x_min x_max y_min y_max [m]: room to pass on both sides
obstacle_center: [2.0, 1.5]     # [m], in the middle of the arena as in Fig. 7a
obstacle_radius: 0.5            # [m]
start_x: 0.3                    # every start at this x, with the y values below [m]
start_y: [0.9, 1.1, 1.3, 1.45, 1.55, 1.7, 1.9, 2.1]
action: [1.0, 0.0]              # the constant control of Fig. 4 [m/s]
duration: 3.7                   # [s]: the point reaches the right wall region
rate_hz: 100                    # the paper's control frequency (Sec. VII-A)
lambda: 10.0                    # contraction gain [1/s]
slack_tolerance: 1.0e-6         # Table III
betas: [0.3, 1.0, 3.0, 10.0]    # Table III
drift_clipping: true            # Table III
