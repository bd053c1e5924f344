# A fine-tuning campaign on one host: every service a process, the simulator in lock-step standing
# in for the iiwa, the camera and the PA10. Started by `airhockey campaign run CAMPAIGN.yaml`, which
# sets the simulator's profile from the campaign file, the learner's state folder and the
# coordinator's campaign and folder (RUN/learner, RUN), and the log folder (RUN/logs).
name: campaign
log_dir: logs/campaign
stop_timeout_s: 5.0
services:
  - name: simulator
    executable: airhockey-simulator
    config: configs/sim/campaign.yaml     # lock-step, camera on
    restart: on-failure
    max_restarts: 5
    restart_delay_s: 1.0
  - name: vision
    executable: airhockey-vision
    config: configs/vision/vision.yaml
    restart: on-failure
    max_restarts: 5
    restart_delay_s: 1.0
  - name: estimator
    executable: airhockey-estimator
    args: [--dds-participant, airhockey.participant.udp]   # small samples only: UDP (configs/dds/profiles.xml)
    config: configs/estimator/estimator.yaml
    restart: on-failure
    max_restarts: 5
    restart_delay_s: 1.0
  - name: safety
    executable: airhockey-safety
    args: [--dds-participant, airhockey.participant.udp]   # small samples only: UDP (configs/dds/profiles.xml)
    config: configs/safety/safety.yaml
    restart: on-failure
    max_restarts: 5
    restart_delay_s: 1.0
  - name: reset
    executable: airhockey-reset
    args: [--dds-participant, airhockey.participant.udp]   # small samples only: UDP (configs/dds/profiles.xml)
    config: configs/reset/reset.yaml
    restart: on-failure
    max_restarts: 5
    restart_delay_s: 1.0
  - name: learner
    executable: airhockey-learner
    args: [--dds-participant, airhockey.participant.udp]   # small samples only: UDP (configs/dds/profiles.xml)
    config: configs/learner/learner.yaml
    restart: on-failure
    max_restarts: 5
    restart_delay_s: 1.0
  - name: coordinator
    executable: airhockey-coordinator
    args: [--dds-participant, airhockey.participant.udp]   # small samples only: UDP (configs/dds/profiles.xml)
    config: configs/campaign/coordinator.yaml
    restart: on-failure
    max_restarts: 5
    restart_delay_s: 1.0
