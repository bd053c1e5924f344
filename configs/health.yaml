# airhockey-health: the health monitor service.
monitor:
  lost_after_s: 3.5     # no heartbeat (1 Hz) for this long: the service is LOST
  forget_after_s: 30.0  # lost or stopped services leave the table after this long
report_period_s: 10.0   # the whole status table is logged this often
# Prometheus metrics over HTTP (docs/monitoring.md): host:port, e.g. "0.0.0.0:9464"; port 0: any
# free port (logged); empty: none. Off here, so that several sets on one machine never contend for
# a port; configs/health_lab.yaml (the lab manifest's) serves them.
metrics_listen_address: ""
