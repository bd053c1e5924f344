# The 21 safety constraints of the air hockey task (paper, Appendix A) and the ATACOM settings of
# the safety layer. Positions in the ROBOT BASE frame (table frame + (1.51, 0, 0.1) m), angles in
# rad. Loaded by airhockey::airhockey_constraints::load().

# The one source of the striker geometry: the kinematics, these constraints, the safety service,
# the hitting task and the simulator's MuJoCo model (its universal joint is placed from it).
# The lab's robot description: flange frame 0.07 m from joint 7, universal joint 0.515 m beyond
# it (0.585 m in all; the air hockey challenge's model: 0.585 m from link 7).
striker:
  flange_length: 0.07        # joint 7 frame -> flange frame [m]
  striker_length: 0.515      # flange frame -> universal joint centre [m]
  mallet_tip_offset: 0.0645  # universal joint -> mallet tip [m]: tip on the surface at z = 0.1

# 14 joint limits at 0.95 of the hard limits (the hard limits of the iiwa 14 R820).
joint_position_limit: [2.96706, 2.0944, 2.96706, 2.0944, 2.96706, 2.0944, 3.05433]
joint_limit_scale: 0.95

# Mallet (universal joint centre) bounds.
mallet_x_min: 0.58415        # 1.51 - (0.974 - 0.04815): own table end plus the mallet radius
mallet_y_max: 0.47085        # half width 1.038/2 minus the mallet radius 0.04815
mallet_z_set: 0.1645         # height set-point (tip on the table surface)
mallet_z_tolerance: 0.02     # z within 0.1645 +- 0.02

# Wrist (link 7 origin) and elbow (link 4 origin) above the table.
wrist_z_min: 0.25
elbow_z_min: 0.25
wrist_link: 7
elbow_link: 4

# Slack rates beta of the exponential slack exp(beta mu) - 1, per group. ATACOM's discrete-time
# safety needs beta |u_mu| dt < 1: at a 50 Hz step and actions up to ~2.4 rad/s (|u| <= ~5),
# beta <= 10 per constraint unit. Joint rows are in rad (range ~5.6 rad: beta 4 leaves the
# action space undeformed except within ~0.3 rad of a limit); Cartesian rows are in m (the z band
# is only 0.04 m wide: beta 10 keeps the vertical motion of the mallet gentle, as wanted).
beta:
  joint: 4.0
  mallet_x: 10.0
  mallet_y: 10.0
  mallet_z: 10.0
  link_height: 10.0

atacom:
  lambda: 10.0               # contraction gain [1/s]; lambda * 0.02 s < 1: no overshoot at 50 Hz
  slack: exponential         # the paper's choice for the air hockey task (Table V)
  beta: 4.0                  # default; the per-group rates above override it on every row
  slack_tolerance: 1.0e-6    # Table V
  drift_compensation: true
  drift_clipping: true       # Table V
  basis: qr
  smooth_basis: true         # Algorithm 3, T = [I_7; 0]
  velocity_observation: exact
  period: 0.02               # 50 Hz action rate
  # The iiwa 14 velocity limits [rad/s] (85 85 100 75 130 135 135 deg/s).
  velocity_limit: [1.48353, 1.48353, 1.74533, 1.30900, 2.26893, 2.35619, 2.35619]
