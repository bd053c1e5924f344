# The lab across its machines (docs/deployment.md). Every machine runs this same manifest with its
# own host name and starts its part:
#   robot PC   (10.217.0.1): the primary discovery server, the robot driver (the simulator stands
#                            in for the iiwa, the PA10 and the camera), the safety service, the
#                            PA10 reset sequencer
#   vision PC  (10.217.0.2): vision, estimator
#   learner PC (10.217.0.3): the backup discovery server, the learner, the campaign coordinator,
#                            the health monitor
#
#   airhockey launch configs/launch/lab.yaml --host robot     # on the robot PC
#   airhockey launch configs/launch/lab.yaml --host vision    # on the vision PC
#   airhockey launch configs/launch/lab.yaml --host learner   # on the learner PC
#   airhockey status --dds-participant airhockey.participant.lab   # from any lab machine
#
# Every service is a discovery-server client over UDP on the lab network only (the profile
# airhockey.participant.lab of configs/dds/profiles.xml: interface allow-list, no multicast, no
# shared memory, the two servers' addresses); the servers are `fastdds discovery` (fastdds-tools)
# with the profiles airhockey.discovery.primary / .backup of the same file, supervised like any
# service. With UDP only nothing is left in /dev/shm, so the launcher skips its clean-up there
# (it would run `fastdds shm clean`, which is not ours to run on a shared machine).
#
# Secured (DDS Security, docs/deployment.md "The secured lab"): the same commands with
# `--dds-security /etc/airhockey/security` (the lab's folder of deploy/security/make-pki.sh, each
# host holding its identities). Every service then takes airhockey.participant.lab.secure, which
# discovers without servers (SIMPLE, unicast to the lab hosts): Fast DDS 2.9.1 cannot secure a
# discovery server, so the servers say when_secured: skip.
# Relative config paths are from the repository root (or the installed share folder).
name: lab
log_dir: logs/lab
stop_timeout_s: 5.0
hosts: [robot, vision, learner]
dds_profiles: configs/dds/profiles.xml
dds_participant: airhockey.participant.lab
clean_shared_memory: false
services:
  # Discovery: the primary server on the robot PC, the backup on the learner PC. Either alone
  # serves every client; the running services keep talking while both are down (discovery is
  # only needed to find new peers).
  - name: discovery_primary
    executable: fastdds
    service_options: false
    args: [discovery, -x, "airhockey.discovery.primary@{dds_profiles}"]
    when_secured: skip
    restart: always
    max_restarts: 1000
    restart_delay_s: 1.0
    hosts: [robot]
  - name: discovery_backup
    executable: fastdds
    service_options: false
    args: [discovery, -x, "airhockey.discovery.backup@{dds_profiles}"]
    when_secured: skip
    restart: always
    max_restarts: 1000
    restart_delay_s: 1.0
    hosts: [learner]

  # Robot PC.
  - name: simulator
    executable: airhockey-simulator
    config: configs/sim/service.yaml   # real time, nominal profile, camera on: the robot's stand-in
    restart: on-failure
    max_restarts: 5
    restart_delay_s: 1.0
    hosts: [robot]
  - name: safety
    executable: airhockey-safety
    config: configs/safety/safety.yaml
    restart: on-failure
    max_restarts: 5
    restart_delay_s: 1.0
    hosts: [robot]
  - name: reset
    executable: airhockey-reset
    config: configs/reset/reset.yaml
    restart: on-failure
    max_restarts: 5
    restart_delay_s: 1.0
    hosts: [robot]

  # Vision PC.
  - name: vision
    executable: airhockey-vision
    config: configs/vision/vision.yaml
    restart: on-failure
    max_restarts: 5
    restart_delay_s: 1.0
    hosts: [vision]
  - name: estimator
    executable: airhockey-estimator
    config: configs/estimator/estimator.yaml
    restart: on-failure
    max_restarts: 5
    restart_delay_s: 1.0
    hosts: [vision]

  # Learner PC. The learner's state and the campaign's folder are on the learner PC (relative to
  # the folder the launcher runs in); the campaign is the short one of the main job.
  - name: learner
    executable: airhockey-learner
    config: configs/learner/learner.yaml
    args: [--state-dir, runs/lab/learner]
    restart: on-failure
    max_restarts: 5
    restart_delay_s: 1.0
    hosts: [learner]
  - name: coordinator
    executable: airhockey-coordinator
    config: configs/campaign/coordinator.yaml
    args: [--campaign, "{root}/configs/campaign/short.yaml", --run-dir, runs/lab]
    restart: on-failure
    max_restarts: 5
    restart_delay_s: 1.0
    hosts: [learner]
  - name: health
    executable: airhockey-health
    config: configs/health_lab.yaml   # with the Prometheus endpoint on :9464
    restart: on-failure
    max_restarts: 5
    restart_delay_s: 1.0
    hosts: [learner]
