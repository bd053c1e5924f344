# The "large gap" profile: the real world (real_world.yaml) with a gap the size of the paper's
# real robot's (0.12 success at the start) in what the safety layer cannot model away: a puck
# that slows faster (a clogged air table), a duller and grippier mallet contact (a worn mallet
# felt), and a camera calibration 4 mm off across the table. The shipped policy scores 0.21 here
# (0.89 on real_world; each knob's share: docs/campaign.md, "The large-gap profile").
name: large_gap
puck:
  linear_damping: 0.017       # real_world 0.008
  yaw_damping: 4.0e-6
  sliding_friction: 0.0001   # N: 0.01 m/s^2 of deceleration for the 10 g puck
  rim_restitution: 0.70
  rim_friction: 0.18
  mallet_restitution: 0.55    # real_world 0.75
  mallet_friction: 0.35       # real_world 0.15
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
  camera_calibration_error_m: [0.0, 0.004]   # the vision's puck is 4 mm off in +y
seed: 2
