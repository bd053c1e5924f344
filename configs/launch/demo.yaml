# The default set of services on one host. Grows as services land: today the health monitor and
# the simulator (real time, nominal profile); the rest join here as they are built.
name: demo
log_dir: logs/demo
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
  - name: vision
    executable: airhockey-vision
    config: configs/vision/vision.yaml   # camera frames -> puck detections; table pose from the markers
    restart: on-failure
    max_restarts: 5
    restart_delay_s: 1.0
  - name: estimator
    executable: airhockey-estimator
    config: configs/estimator/estimator.yaml   # detections + joint states -> world state at 50 Hz
    restart: on-failure
    max_restarts: 5
    restart_delay_s: 1.0
