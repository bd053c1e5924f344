# The "nominal" profile: the lab as the model sees it (facts sheet numbers, ideal sensors).
name: nominal
puck:
  linear_damping: 0.005      # N s/m per axis (challenge simulator)
  yaw_damping: 2.0e-6        # N m s/rad
  sliding_friction: 0.0      # N, ideal air cushion
  rim_restitution: 0.7424    # lab's table model (a Kalman filter used 0.79)
  rim_friction: 0.1418
  mallet_restitution: 0.8
  mallet_friction: 0.1
  contact_frequency: 400.0   # rad/s, soft-contact stiffness
drift:
  accel_left: [0.0, 0.0]
  accel_right: [0.0, 0.0]
robot:
  joint_damping_scale: 1.0
  joint_friction_scale: 1.0
  command_delay_s: 0.0
  actuator_delay_ticks: 0
sensors:
  joint_position_noise_std: 0.0
  joint_velocity_noise_std: 0.0
  joint_velocity_filter_ratio: 1.0
  joint_state_latency_s: 0.0
  camera_noise_std: 1.0
  camera_latency_s: 0.0
  camera_lighting_variation: 0.0
seed: 1
