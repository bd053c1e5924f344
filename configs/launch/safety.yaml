# The safety loop on one host: the health monitor, the simulator in real time (nominal profile),
# the safety service (ATACOM between the learner and the robot driver, configs/safety/safety.yaml)
# and the test agent standing in for the learner (uniformly random actions, one per 20 ms of
# joint-state time while an episode runs). Relative paths are from the repository root.
#   build/bin/airhockey launch configs/launch/safety.yaml --domain 7 --status-after-s 8
# Without a coordinator no episode starts and the safety service holds the arm (idle, 50 Hz).
# The safety test client plays the coordinator against the running set (episodes of 10 s, HOME
# after every 5th; it is built with the tests):
#   build/bin/airhockey-safety-client --scenario campaign --episodes 10 --steps 500 --home-every 5 --domain 7
# The safety service and the agent take UDP-only participants, as in configs/launch/campaign.yaml
# (docs/deployment.md, "Real time on one host").
name: safety
log_dir: logs/safety
stop_timeout_s: 5.0
services:
  - name: health
    executable: airhockey-health
    config: configs/health.yaml
    restart: on-failure
    max_restarts: 5
    restart_delay_s: 1.0
  - name: simulator
    executable: airhockey-simulator
    config: configs/sim/service.yaml   # real time, nominal profile, camera on
    restart: on-failure
    max_restarts: 5
    restart_delay_s: 1.0
  - name: safety
    executable: airhockey-safety
    config: configs/safety/safety.yaml
    args: [--dds-participant, airhockey.participant.udp]
    restart: on-failure
    max_restarts: 5
    restart_delay_s: 1.0
  - name: test_agent
    executable: airhockey-test-agent
    config: configs/safety/test_agent.yaml   # random actions, one per 20 ms of joint-state time
    args: [--dds-participant, airhockey.participant.udp]
    restart: on-failure
    max_restarts: 5
    restart_delay_s: 1.0
