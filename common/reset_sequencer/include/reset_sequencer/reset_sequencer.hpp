#pragma once
// The PA10 reset sequencer between episodes, without DDS: a state machine that puts the puck at a
// requested position with the PA10 and verifies it there from the vision estimate.
//
//   IDLE -> HOMING_ROBOT      a request: wait until the safety side reports the iiwa homed and
//                             holding, and the PA10 idle outside the shared workspace
//        -> WAITING_PUCK_REST the estimated puck visible, inside the PA10's pick region, its track
//                             steady and slow (picked where it will be when the gripper closes;
//                             a puck it cannot reach: the operator puts it back, below)
//        -> PICKING           PICK_AND_PLACE sent; until the PA10 holds the puck
//        -> PLACING           until the PA10 released it at the target
//        -> RETRACTING        until the PA10 is idle outside the shared workspace
//        -> VERIFYING         the estimated puck within the tolerance of the target and below
//                             the verify speed (released upstream where the table drifts it)
//        -> DONE
//   Any phase -> FAULT        latched with a reason (FaultKind + text) until operator_command().
//
// Retries: a failed pick (the PA10 retracts without the puck; the next pick waits for a steadier
// track) and a puck that slid after placing (at rest outside the tolerance, or not in place within
// the verify window) go back to WAITING_PUCK_REST for another pick, up to max_attempts
// pick-and-place commands per request; then a fault, or (accept_off_target) DONE off target with
// the puck slow on the table. A puck already at rest within the tolerance of the target is
// verified without a pick (skip_if_in_place).
//
// Interlock (this side): a command that enters the shared workspace (PICK_AND_PLACE) is sent only
// while the newest safety state, fresh, reports the iiwa homed and holding, and the PA10 is idle
// outside the workspace. If homed-and-holding is lost (false or stale) while the PA10 reports
// itself in the shared workspace, the sequencer sends RETRACT (once) and faults (interlock_lost).
//
// Unreachable puck: outside the PA10's reach for unreachable_confirm_s, or not seen by the vision
// (off the table, in a goal) for unseen_confirm_s (long enough for the table's goal return to
// bring a scored puck back): WAITING_PUCK_REST with waiting_for_operator set. operator_mode
// "simulator": the simulator's operator puts the puck back; the sequence continues by itself once
// the puck is seen reachable (operator_timeout_s, if > 0, then a fault). "manual" (hardware): it
// waits for operator_command() (the operator says the puck is back), with no timeout.
//
// operator_command(): clears a latched fault (the request that was active restarts from
// HOMING_ROBOT with its attempts reset; a PA10 in its own fault gets CLEAR_FAULT), or confirms
// the operator's placement while waiting for the operator; otherwise it does nothing.
//
// Time: int64 ns of the plant's clock (the message stamps); update() takes "now" (the service
// passes the newest stamp it received). Positions: table frame [m]; speeds [m/s].
// Not thread-safe; never throws after construction.
#include <array>
#include <cstdint>
#include <deque>
#include <optional>
#include <string>

#include "reset_sequencer/drift_map.hpp"

namespace airhockey::config {
class Node;
}

namespace airhockey::reset_sequencer {

struct ResetConfig {
  // Per-phase timeouts [s of plant time].
  double homing_timeout_s = 30.0;      ///< HOMING_ROBOT: iiwa homed and holding, PA10 idle outside
  double puck_rest_timeout_s = 15.0;   ///< WAITING_PUCK_REST: a visible, reachable puck comes to rest
  double pick_timeout_s = 8.0;         ///< PICKING: command sent -> PA10 holds the puck (nominal 3.3 s)
  double place_timeout_s = 6.0;        ///< PLACING: holding -> released at the target (nominal 2.3 s)
  double retract_timeout_s = 6.0;      ///< RETRACTING: -> PA10 idle outside the workspace (nominal 2.5 s)
  double verify_timeout_s = 5.0;       ///< VERIFYING: puck seen at rest (within tolerance or not)
  double command_ack_timeout_s = 1.0;  ///< the PA10 state must echo our command id within this
  /// Pick-and-place commands per request (first try + retries after a failed pick or a slide).
  int max_attempts = 3;
  // The puck estimate.
  double rest_speed_m_s = 0.02;        ///< at rest: estimated speed below this
  double rest_hold_s = 0.25;           ///< ... continuously for this long
  /// VERIFYING: the placed puck counts as in place within the tolerance and slower than this
  /// (for rest_hold_s); 0: rest_speed_m_s. On a table whose air flow drifts the puck faster than
  /// its friction holds it (the simulator's real-world profile, +y half) a placed puck never
  /// comes to rest: the episode starts on a slow drift, as in the lab.
  double verify_speed_m_s = 0.0;
  double puck_stale_s = 0.25;          ///< an estimate older than this (vs now) is not a sighting
  double state_stale_s = 0.5;          ///< safety / PA10 states older than this are not trusted
  /// The PA10's reach, where it can pick and place: |x| <= half_length, |y| <= half_width [m]
  /// (the emulated PA10's place region).
  double reach_half_length = 0.9;
  double reach_half_width = 0.45;
  /// Where the PA10 picks a puck: |x| <= pick_half_length, |y| <= pick_half_width [m]; wider than
  /// the place region: the whole surface (a puck touching a rim is at 0.942 / 0.487; the margin
  /// keeps a noisy estimate of it in reach), where the air flow leaves it.
  double pick_half_length = 0.95;
  double pick_half_width = 0.5;
  bool skip_if_in_place = true;        ///< a puck already at rest within tolerance: verify only
  // Picking a puck that never quite stops.
  /// From PICK_AND_PLACE to the gripper closing on the puck [s] (the emulated PA10: its motion
  /// to the pick, 2.5 s, and the pick, 0.8 s).
  double pick_lead_s = 3.3;
  /// A puck is picked where it will be after pick_lead_s if its motion is steady: a line fitted
  /// to the last pick_fit_s of estimates (positions: far less noisy than the estimator's
  /// velocity), whose two halves agree within pick_steady_m_s (a puck that is stopping, or
  /// starting to drift, waits). It must be slower than pick_speed_m_s and move at most
  /// pick_travel_max_m until then (a side rim stops it), for rest_hold_s (after a missed pick:
  /// only a puck that moves at most pick_rest_travel_m, for four times as long). At puck_rest_timeout_s a puck slower than pick_speed_m_s in reach gets
  /// one attempt where its fitted line leads, before the fault. pick_speed_m_s 0: only a puck that will move at most
  /// pick_rest_travel_m.
  double pick_speed_m_s = 0.025;
  double pick_travel_max_m = 0.1;
  double pick_fit_s = 1.0;
  double pick_steady_m_s = 0.003;
  double pick_rest_travel_m = 0.01;
  // Placing where the table does not hold the puck.
  /// Place upstream of the target by how far earlier pucks released there had moved when the
  /// PA10 was out (the drift map's placement offsets), so that the puck is on target then.
  bool drift_compensation = true;
  /// The attempts used up with the puck on the table, inside the pick region and slower than the
  /// verify speed: DONE off target, the episode starts from where the puck is (recorded), instead
  /// of a puck_slid fault. A person is not needed for a table that will not hold a puck.
  bool accept_off_target = true;
  DriftMapConfig drift_map;
  // The operator, for a puck the PA10 cannot reach.
  std::string operator_mode = "simulator";  ///< simulator | manual
  double unreachable_confirm_s = 0.5;  ///< seen outside the reach this long: the operator is called
  /// Not seen this long: the operator is called. Longer than the table's goal return takes to bring
  /// a scored puck back (configs/sim: goal_return.delay_s, 2 s), plus the vision's confirmation.
  double unseen_confirm_s = 5.0;
  double operator_timeout_s = 30.0;    ///< simulator: the puck back within this, else fault (0: none)
};

void read_config(config::Node& n, ResetConfig& c);
/// Throws std::invalid_argument for inconsistent values.
void validate(const ResetConfig& c);

/// ResetPhase of idl/reset.idl, in the same order.
enum class Phase { idle, homing_robot, waiting_puck_rest, picking, placing, retracting, verifying, done, fault };
constexpr std::size_t kNumPhases = 9;
const char* to_string(Phase p);

enum class FaultKind {
  none,
  invalid_request,   ///< target outside the PA10's reach, non-finite, tolerance <= 0
  homing_timeout,    ///< iiwa not homed and holding / PA10 not idle outside within homing_timeout_s
  puck_rest_timeout, ///< the puck did not come to rest
  operator_timeout,  ///< simulator: the operator did not put the puck back
  pa10_refused,      ///< the PA10 did not take our command (its reason in the text)
  pick_timeout,
  pick_failed,       ///< failed picks used up the attempts
  place_timeout,
  dropped_puck,      ///< the PA10 retracted while still holding the puck (an abort)
  retract_timeout,
  verify_timeout,
  puck_slid,         ///< placed puck outside the tolerance after the last attempt
  interlock_lost,    ///< homed-and-holding lost while the PA10 was in the shared workspace
  pa10_fault,        ///< the PA10 reports its own fault phase
  pa10_stale,        ///< no fresh PA10 state during a request
  external,          ///< latched by the service (latch_fault)
};
const char* to_string(FaultKind f);

/// Pa10Phase of idl/reset.idl, in the same order.
enum class Pa10Phase { idle, moving_to_pick, picking, carrying, placing, retracting, fault };

struct Request {
  std::uint64_t request_id = 0;
  std::uint64_t episode_id = 0;
  double x = 0.0, y = 0.0;   ///< target [m]
  double tolerance = 0.02;   ///< [m]
};

struct SafetyObservation {
  bool valid = false;              ///< one was received
  std::int64_t stamp_ns = 0;
  bool homed_and_holding = false;  ///< the iiwa at its home pose, the safety service holding it
};

struct Pa10Observation {
  bool valid = false;
  std::int64_t stamp_ns = 0;
  std::uint64_t command_id = 0;    ///< the command being executed or last finished
  Pa10Phase phase = Pa10Phase::idle;
  bool in_shared_workspace = false;
  bool holding_puck = false;
  std::uint32_t failed_picks = 0;
  std::string fault_reason;
};

struct PuckObservation {
  bool valid = false;
  std::int64_t stamp_ns = 0;
  bool tracking = false;           ///< the estimator tracks it from fresh detections
  double x = 0.0, y = 0.0, vx = 0.0, vy = 0.0;
};

/// The newest of each input.
struct Observations {
  SafetyObservation safety;
  Pa10Observation pa10;
  PuckObservation puck;
};

enum class Pa10CommandKind { pick_and_place, retract, clear_fault };

struct Pa10Order {
  Pa10CommandKind kind = Pa10CommandKind::pick_and_place;
  std::uint64_t command_id = 0;
  double pick_x = 0.0, pick_y = 0.0, place_x = 0.0, place_y = 0.0;
};

struct Output {
  std::optional<Pa10Order> command;  ///< to send now
  bool status_changed = false;       ///< phase, attempts, fault or operator flag changed
};

struct Counters {
  std::uint64_t requests = 0;            ///< accepted
  std::uint64_t requests_ignored = 0;    ///< duplicates, or while busy / faulted
  std::uint64_t done = 0;
  std::uint64_t faults = 0;
  std::uint64_t retries = 0;             ///< failed picks and slides retried
  std::uint64_t interlock_waits = 0;     ///< picks withheld: iiwa not homed and holding
  std::uint64_t interlock_aborts = 0;    ///< RETRACTs sent because the interlock broke
  std::uint64_t operator_calls = 0;
  std::uint64_t off_target = 0;          ///< DONE with the puck where it is (accept_off_target)
  std::uint64_t best_effort_picks = 0;   ///< picks sent at the rest timeout (never steady enough)
};

struct Status {
  Phase phase = Phase::idle;
  std::uint64_t request_id = 0;
  std::uint64_t episode_id = 0;
  std::uint32_t attempts = 0;            ///< pick-and-place commands for this request
  double puck_x = 0.0, puck_y = 0.0;     ///< last estimated puck position
  double puck_vx = 0.0, puck_vy = 0.0;   ///< and velocity [m/s]
  double elapsed_s = 0.0;                ///< plant time since the request was accepted (frozen at DONE)
  /// Plant time [s] this request spent in each phase (indexed by Phase), up to its last phase
  /// change: at DONE they add up to elapsed_s.
  std::array<double, kNumPhases> phase_s{};
  std::uint32_t request_operator_calls = 0;  ///< operator calls during this request
  std::uint32_t request_faults = 0;      ///< faults latched during this request
  /// DONE with the puck where it is, outside the tolerance: the target cannot hold it, or the
  /// attempts ran out with the puck on the table and reachable (the episode starts from there).
  bool off_target = false;
  FaultKind fault = FaultKind::none;
  std::string fault_reason;              ///< empty unless phase is fault
  bool waiting_for_operator = false;
  std::string operator_reason;           ///< why the operator is needed
  Counters counters;
};

class ResetSequencer {
 public:
  /// Command ids start at first_command_id (a service passes something unique per run, so that
  /// a PA10 state from before a restart never echoes one of ours). Throws std::invalid_argument.
  explicit ResetSequencer(const ResetConfig& config, std::uint64_t first_command_id = 1);

  /// A request, acted on in the next update(). The same request_id as the active or last one is a
  /// duplicate; a new one while a request is active or a fault is latched is ignored (counted).
  void request(const Request& r);
  /// See the header comment; acted on in the next update().
  void operator_command();
  /// Latches a fault from outside (the service's own watchdogs); acted on in the next update().
  void latch_fault(const std::string& reason);

  Output update(std::int64_t now_ns, const Observations& obs);

  const Status& status() const { return status_; }
  const ResetConfig& config() const { return config_; }
  const DriftMap& drift_map() const { return drift_; }
  /// What an earlier run's drift map learned (DriftMap::to_text()), kept across a restart of the
  /// service; false with the reason, the map unchanged, for text it refuses (DriftMap::from_text).
  bool restore_drift_map(const std::string& text, std::string& why) { return drift_.from_text(text, why); }
  /// Where a puck for `target` is released: the target, or upstream of it by the measured drift
  /// (drift_compensation); clamped into the place region.
  void place_point(double target_x, double target_y, double& x, double& y) const;

 private:
  bool active() const;
  bool homed_ok(const Observations& obs) const;
  bool pa10_ready(const Observations& obs) const;
  bool puck_fresh(const Observations& obs) const;
  bool reachable(double x, double y) const;
  bool pickable_region(double x, double y) const;
  /// The puck can be picked now, at (x, y): at rest, or slow and predictable (see pick_speed_m_s).
  bool pickable(const Observations& obs, double& x, double& y);
  void send_pick(double pick_x, double pick_y, Output& out);
  /// At the rest timeout: a slow puck in reach, picked where its fitted line leads (constant
  /// velocity, a side rim stops it).
  bool best_effort_pick(const Observations& obs, double& x, double& y) const;
  void feed_drift_map(const Observations& obs);
  void enter(Phase p);
  void fault(FaultKind kind, const std::string& reason, Output& out);
  void set_operator(bool waiting, const std::string& reason, Output& out);
  Pa10Order next_command(Pa10CommandKind kind);
  /// Tracks the puck's rest; true when at rest for rest_hold_s.
  bool at_rest(const Observations& obs, double speed_m_s);
  void step_phase(const Observations& obs, Output& out);

  ResetConfig config_;
  Status status_;
  std::uint64_t next_command_id_;
  std::int64_t now_ = 0;
  std::int64_t phase_start_ns_ = 0;
  std::int64_t request_start_ns_ = 0;
  std::optional<Request> pending_request_;
  bool pending_operator_ = false;
  std::optional<std::string> pending_external_;
  Request active_;
  bool have_request_ = false;          ///< active_ holds the current (or last) request
  bool request_in_fault_ = false;      ///< the fault interrupted active_ (cleared: it restarts)
  // The pick-and-place command in flight.
  std::uint64_t command_id_ = 0;
  std::int64_t command_ns_ = 0;
  bool acked_ = false;
  bool saw_holding_ = false;
  bool retry_after_retract_ = false;
  std::string retry_reason_;
  bool retract_sent_ = false;          ///< a RETRACT went out since the PA10 was last outside
  std::int64_t clear_sent_ns_ = -1;    ///< when CLEAR_FAULT went out (-1: never)
  // Puck tracking.
  DriftMap drift_;
  bool strict_rest_ = false;           ///< after a missed pick: the next more carefully
  std::int64_t pick_since_ns_ = -1;    ///< a moving puck predicted pickable since
  std::int64_t in_place_since_ns_ = -1;
  bool placement_pending_ = false;
  std::string not_pickable_;           ///< why the puck is not pickable now (for the rest-timeout fault)     ///< the next sighting in VERIFYING files a placement
  std::deque<std::array<double, 3>> track_;  ///< recent (t [s], x, y) while waiting
  /// Least-squares velocity over track_[from, to) (indices); false for too few samples.
  bool line_fit(std::size_t from, std::size_t to, double& vx, double& vy) const;
  double placed_x_ = 0.0, placed_y_ = 0.0;          ///< where the last puck was released
  std::int64_t rest_since_ns_ = -1;
  std::int64_t unreachable_since_ns_ = -1;
  std::int64_t operator_since_ns_ = 0;
  bool operator_confirmed_ = false;
};

}  // namespace airhockey::reset_sequencer
