# airhockey-health: the health monitor service.
monitor:
  lost_after_s: 3.5     # no heartbeat (1 Hz) for this long: the service is LOST
  forget_after_s: 30.0  # lost or stopped services leave the table after this long
report_period_s: 10.0   # the whole status table is logged this often
