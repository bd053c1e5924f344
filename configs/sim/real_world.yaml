# The "real world" profile: how the lab differs from its model. Stronger damping and a little
# sliding friction on a worn air table, the lower end of the restitution estimates, an uneven
# air flow that drifts the puck more on the left (+y) half, more joint friction, command and
# actuator lag, noisy and late sensors.
name: real_world
puck:
  linear_damping: 0.008
  yaw_damping: 4.0e-6
  sliding_friction: 0.0001   # N: 0.01 m/s^2 of deceleration for the 10 g puck
  rim_restitution: 0.70
  rim_friction: 0.18
  mallet_restitution: 0.75
  mallet_friction: 0.15
drift:
  accel_left: [0.004, 0.025]   # m/s^2 on the +y half
  accel_right: [0.0, 0.006]    # m/s^2 on the -y half (below the sliding friction: little motion)
  blend_width: 0.15
  ripple_amplitude: 0.004
  ripple_wavelength: 0.4
robot:
  joint_damping_scale: 1.3
  joint_friction_scale: 1.5
  command_delay_s: 0.004
  actuator_delay_ticks: 1
sensors:
  joint_position_noise_std: 2.0e-5
  joint_velocity_noise_std: 5.0e-3
  joint_velocity_filter_ratio: 0.27
  joint_state_latency_s: 0.002
  camera_noise_std: 3.0
  camera_latency_s: 0.012
  camera_lighting_variation: 0.06
seed: 2
