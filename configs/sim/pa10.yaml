# The emulated PA10 reset arm (vacuum gripper, pre-programmed motions).
move_to_pick_s: 2.5
pick_s: 0.8
transport_s: 1.5
place_s: 0.8
retract_s: 2.5
pick_failure_probability: 0.02
pick_tolerance: 0.02
max_pick_speed: 0.05
place_half_length: 0.9
place_half_width: 0.45
seed: 3
