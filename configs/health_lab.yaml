# airhockey-health on the lab's learner PC (configs/launch/lab.yaml): as configs/health.yaml, and
# Prometheus metrics on every interface, port 9464 (docs/monitoring.md).
monitor:
  lost_after_s: 3.5     # no heartbeat (1 Hz) for this long: the service is LOST
  forget_after_s: 30.0  # lost or stopped services leave the table after this long
report_period_s: 10.0   # the whole status table is logged this often
metrics_listen_address: "0.0.0.0:9464"
