# airhockey-coordinator (services/coordinator). The campaign itself is the --campaign file.
status_period_s: 1.0     # campaign status at least this often [wall s]
tick_period_s: 0.005     # the state machine's timeouts checked this often [wall s]
match_timeout_s: 60.0    # wait this long at start for the other services' readers
plot: true               # the report's pictures (gnuplot)
