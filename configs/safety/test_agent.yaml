# airhockey-test-agent: uniformly random actions at 50 Hz of joint-state time (stand-in learner).
mode: random              # random | zero | scripted
react_to: joint_state     # joint_state | world_state
control_period_s: 0.02
action_scale: 1.0         # random components uniform in +-1.0 x the velocity limits
velocity_limit: [1.48353, 1.48353, 1.74533, 1.30900, 2.26893, 2.35619, 2.35619]
seed: 1
