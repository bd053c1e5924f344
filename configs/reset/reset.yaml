# airhockey-reset: the PA10 reset sequencer (common/reset_sequencer, docs/reset.md).
# Times in s of the plant's clock (message stamps) unless they say wall; positions in m, table frame.
sequencer:
  # Per-phase timeouts; the emulated PA10's nominal sequence (configs/sim/pa10.yaml) takes
  # 2.5 s to the pick + 0.8 s pick, 1.5 s carry + 0.8 s place, 2.5 s retract.
  homing_timeout_s: 30.0       # the safety service reports the iiwa homed and holding, PA10 idle outside
  puck_rest_timeout_s: 15.0    # a visible, reachable puck comes to rest
  pick_timeout_s: 8.0          # PICK_AND_PLACE sent -> the PA10 holds the puck
  place_timeout_s: 6.0         # holding -> released at the target
  retract_timeout_s: 6.0       # -> the PA10 idle outside the shared workspace
  verify_timeout_s: 5.0        # the placed puck seen at rest
  command_ack_timeout_s: 1.0   # the PA10 state echoes our command id
  max_attempts: 3              # pick-and-place commands per request (failed picks, slides)
  rest_speed_m_s: 0.02         # at rest: estimated speed below this ...
  rest_hold_s: 0.25            # ... for this long
  verify_speed_m_s: 0.06       # the placed puck: in place within the tolerance and slower than this
                               # (the real-world profile's air flow never lets a puck rest on its +y half)
  puck_stale_s: 0.25           # an older puck estimate is not a sighting
  state_stale_s: 0.5           # older safety / PA10 states are not trusted (interlock: not homed)
  reach_half_length: 0.9       # the PA10 places within |x| <= 0.9, |y| <= 0.45 (its place region)
  reach_half_width: 0.45
  pick_half_length: 0.95       # and picks anywhere on the surface (a puck touching a rim is at 0.942 / 0.487;
  pick_half_width: 0.5         # the margin keeps a noisy estimate there in reach): the air flow leaves pucks at the +y rim
  # A puck that never quite stops (docs/reset.md): picked where it will be after pick_lead_s
  # (PICK_AND_PLACE -> gripper closed: the PA10's 2.5 s motion + 0.8 s pick) when a line fitted to
  # the last pick_fit_s of estimates is steady (its halves within pick_steady_m_s), slower than
  # pick_speed_m_s and moving at most pick_travel_max_m; after a missed pick only a puck that
  # moves at most pick_rest_travel_m.
  pick_lead_s: 3.3
  pick_fit_s: 1.0
  pick_steady_m_s: 0.003
  pick_speed_m_s: 0.025
  pick_travel_max_m: 0.1
  pick_rest_travel_m: 0.01
  # Placing where the table does not hold the puck: released upstream of the target by how far
  # earlier pucks released there had moved when the PA10 was out (the drift map's placement
  # offsets, measured on line). The attempts used up with the puck on the table and slow: the
  # episode starts where it is (off target, recorded) instead of a fault.
  drift_compensation: true
  accept_off_target: true
  drift_map:
    cell_m: 0.1
    min_placements: 2
    max_placements: 10
  skip_if_in_place: true       # a puck at rest within the tolerance already: verify only
  operator_mode: simulator     # simulator: the simulator's operator puts an unreachable puck back;
                               # manual (hardware): wait for the operator's EPISODE_CLEAR_FAULT
  unreachable_confirm_s: 0.5   # seen outside the PA10's reach this long: call the operator [s]
  unseen_confirm_s: 5.0        # not seen this long (off the table, or a goal the table's return has
                               # not brought back, configs/sim goal_return.delay_s): call the operator [s]
  operator_timeout_s: 30.0     # simulator: the puck back within this, else fault (0: wait forever)
pa10_state_timeout_wall_s: 2.0 # wall time without a PA10 state during a request: fault
report_period_s: 10.0
# Folder of drift_map.txt: what the drift map learned (where the table drifts a free puck, where
# placed pucks slid), written whole whenever it changed and read back at start. Empty: not kept.
# A campaign passes --state-dir RUN/reset.
state_dir: ""
