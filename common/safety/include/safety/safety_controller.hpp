#pragma once
// The safety layer between the learner and the robot, without DDS: ATACOM on the 21 air hockey
// constraints, the action low-pass filter, modes, and every guard with its defined behaviour.
//
// Data flow (the DDS service is a thin shell around this class; in-process loops call it the same
// way):
//   on_joint_state()     every joint state (1 kHz): checked, the 21 constraints measured, the
//                        violation guard updated; may return a command (idle / homing / late
//                        action, once per control period of joint-state time);
//   on_action()          every action of the learner: checked, filtered, mapped through ATACOM
//                        into a safe joint velocity; returns the command of this control step
//                        (or none, for an action that belongs to no running episode);
//   on_episode_control() START / STOP / ABORT / HOME / CLEAR_FAULT;
//   on_wall_clock()      the service's own monotonic clock, for the one guard that cannot use
//                        stamps: joint states that stopped coming;
//   on_pa10_state()      the reset interlock: while the PA10 reports itself in the shared
//                        workspace, every command that would move the arm becomes a controlled
//                        stop to rest and then a hold (counted in Status::pa10_interlock_holds),
//                        in every mode; the homing timeout does not run meanwhile. The last report
//                        stays in force until the next one (none received: not in the workspace).
//                        homed_and_holding() is what the reset sequencer waits for.
//
// Commands: at most one per control step; every command is finite and within the TRUE velocity
// limits (a last clamp enforces it whatever happened before). Stamps are the newest joint state's.
// Frames and units: joint space, rad and rad/s; constraint values as in airhockey_constraints.
// Real-time path: no exceptions, no allocation on the full-rank ATACOM path. Not thread-safe.

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "atacom/controller.hpp"
#include "iiwa_kinematics/iiwa_kinematics.hpp"
#include "safety/action_path.hpp"
#include "safety/command_timing.hpp"
#include "safety/safety_config.hpp"

namespace airhockey::safety {

enum class Mode { idle, episode, homing, fault };
enum class Fallback { none, zero_tangent, hold, stop };
const char* to_string(Mode m);
const char* to_string(Fallback f);

/// The guards, each with its counter. Behaviours (docs/safety.md):
///   late_action            zero tangent (also "missing": a skipped step number)
///   malformed_action       zero tangent (wrong size, non-finite, out of range)
///   unknown_episode        action ignored, no command (the period falls to late_action)
///   out_of_order           action ignored, no command
///   stale_joint_state      hold (zero velocity)
///   malformed_joint_state  sample ignored (non-finite, or positions beyond the hard limits)
///   constraint_violation   zero tangent while violated; beyond fault_threshold: fault + stop
///   rank_deficient         zero tangent (minimum-norm contraction, no tangential action)
enum class Guard : int {
  late_action,
  malformed_action,
  unknown_episode,
  out_of_order,
  stale_joint_state,
  malformed_joint_state,
  constraint_violation,
  rank_deficient,
};
constexpr int kNumGuards = 8;
const char* to_string(Guard g);

enum class EpisodeCommand { start, stop, abort, home, clear_fault };

struct JointStateInput {
  std::int64_t stamp_ns = 0;
  JointArray position{};  ///< [rad]
  JointArray velocity{};  ///< [rad/s]
};

struct ActionInput {
  std::int64_t stamp_ns = 0;      ///< the stamp of the observation the learner acted on
  std::uint64_t episode_id = 0;
  std::uint32_t step = 0;
  const double* data = nullptr;   ///< the action (tangent-space coordinates)
  std::size_t size = 0;
};

/// One command for the robot driver.
struct Command {
  bool publish = false;           ///< false: nothing to send now
  std::int64_t stamp_ns = 0;      ///< the joint state it was computed from
  std::uint64_t episode_id = 0;
  std::uint32_t step = 0;
  JointArray velocity{};          ///< [rad/s], finite, |v_i| <= true limit_i
  double period_s = 0.02;
  Fallback fallback = Fallback::none;
};

struct Status {
  Mode mode = Mode::idle;
  Fallback fallback = Fallback::hold;          ///< of the last command
  std::uint64_t episode_id = 0;
  std::uint32_t step = 0;                       ///< of the last command
  std::array<double, airhockey_constraints::kNumConstraints> constraint_values{};  ///< newest joint state
  double max_constraint_current = -1e9;         ///< max of constraint_values
  double max_constraint_episode = -1e9;         ///< largest value on any joint state since START
  double max_constraint_total = -1e9;           ///< since construction
  int max_constraint_row = -1;                  ///< row of max_constraint_episode
  std::uint32_t violations_episode = 0;         ///< violation events (runs of violating joint states)
  std::uint64_t violations_total = 0;
  std::uint64_t violating_joint_states_total = 0;
  std::array<std::uint64_t, kNumGuards> guards{};
  std::int64_t compute_ns = 0;                  ///< the last ATACOM step (monotonic time)
  atacom::StepStatus atacom_status = atacom::StepStatus::ok;
  std::uint64_t commands = 0, actions_accepted = 0, joint_states = 0;
  /// Actions decided on a joint state this controller had not received yet, computed when it came.
  std::uint64_t actions_deferred = 0;
  /// Times the driver model was set to the measured velocity because the two disagreed.
  std::uint64_t reference_resyncs = 0;
  /// Actions dropped because the control period of their world state was over when they came
  /// (the newest joint state at or past its next boundary).
  std::uint64_t actions_expired = 0;
  /// STOPs or ABORTs that came before the action on the newest control period: idle's command was
  /// sent with them, not at the next grid boundary.
  std::uint64_t stop_commands_at_once = 0;
  std::string fault_reason;
  bool have_joint_state = false;
  bool pa10_in_workspace = false;               ///< the newest PA10 report: in the shared workspace
  std::uint64_t pa10_interlock_holds = 0;       ///< commands held or stopped because of it
  /// The command timing the action path predicts with [s] (config.timing's assumption until the
  /// estimator identified it), and the estimator's latest fit.
  double command_latency_s = 0.0;
  double tracking_lag_s = 0.0;
  bool timing_identified = false;
  TimingEstimate timing;
};

class SafetyController {
 public:
  /// Throws std::invalid_argument (validate()) or std::runtime_error (home pose IK fails).
  explicit SafetyController(const SafetyConfig& config);

  Command on_joint_state(const JointStateInput& js, std::int64_t wall_ns);
  Command on_action(const ActionInput& action, std::int64_t wall_ns);
  /// Returns a command when the mode change needs one now (a stop from a fault); usually none.
  Command on_episode_control(EpisodeCommand command, std::uint64_t episode_id);
  Command on_wall_clock(std::int64_t wall_ns);
  /// The PA10's report (Pa10State.in_shared_workspace); takes effect from the next command.
  void on_pa10_state(bool in_shared_workspace);
  /// Idle (holding), with the newest joint state at the home pose within the homing position and
  /// velocity tolerances.
  bool homed_and_holding() const;

  const Status& status() const { return status_; }
  const SafetyConfig& config() const { return config_; }
  const JointArray& home_position() const { return home_; }
  const JointArray& true_velocity_limit() const { return true_limit_; }
  const JointArray& nominal_velocity_limit() const { return nominal_limit_; }
  int action_dim() const { return path_->atacom().action_dim(); }
  /// The filtered action u applied in the last ATACOM step (zeros after a fallback).
  const observation::ActionVector& filtered_action() const { return path_->filter().state(); }
  /// The action path (filter, ATACOM, acceleration-aware scaling) and its driver reference model.
  const ActionPath& action_path() const { return *path_; }
  /// Puts the controller into fault with a reason (the service uses it for its own failures).
  void latch_fault(const std::string& reason);

 private:
  Command make_command(Fallback fallback);
  /// The joint position the action path starts from (the newest joint state; the path predicts
  /// where the command will start from it).
  const Eigen::VectorXd& atacom_position();
  /// Records an action-path result in the status (compute time, ATACOM status).
  void note(const PathResult& r);
  Command zero_tangent_command();
  /// The driver's reference model is still moving (idle brakes through the path first).
  bool reference_moving() const;
  /// Idle while the arm still moves: the path's zero-tangent command, reported as a hold.
  Command braking_hold_command();
  Command hold_command();
  Command stop_command();
  Command homing_command();
  /// The command for a validated, in-order action (guards for staleness and violation, then the
  /// action path) at the newest joint state.
  Command act(const ActionInput& a, bool malformed, std::int64_t wall_ns);
  /// Re-synchronises the action path's driver model to the measured joint velocity when they
  /// disagree by more than 3 a_max T on a joint (counted in Status::reference_resyncs).
  void check_reference();
  void measure_constraints();
  void finalize(Command& c);
  /// The reset interlock in finalize(): a command that would move the arm while the PA10 is in
  /// the shared workspace ramps down as the controlled stop does (a hold once at rest).
  void apply_pa10_interlock(Command& c);
  void count(Guard g) { ++status_.guards[static_cast<int>(g)]; }
  /// Takes the estimator's fit into the action path once identified; refuses to run (fault) when
  /// it lies beyond the configured bounds.
  void update_timing();
  bool violating() const;

  SafetyConfig config_;
  std::unique_ptr<ActionPath> path_;
  std::unique_ptr<CommandTimingEstimator> timing_;
  std::uint64_t timing_checked_at_ = 0;  ///< joint states at the last update_timing()
  std::unique_ptr<kinematics::IiwaKinematics> kin_;
  Eigen::Vector3d home_mallet_ = Eigen::Vector3d::Zero();  ///< the home mallet point, base frame [m]
  atacom::ConstraintSet constraints_;
  JointArray true_limit_{}, nominal_limit_{}, action_limit_{}, home_{};
  JointArray joint_bound_{};  ///< the joint-limit rows' bounds, |q_i| <= this [rad]
  /// Homing's speed scaling leaves out a joint this close to its bound [rad] whose desired
  /// velocity points outwards (more than the slack floor's 0.024 rad, to which homing's
  /// contraction moves a resting joint).
  static constexpr double kHomingBoundMargin = 0.04;
  Status status_;
  JointStateInput js_;
  std::int64_t js_wall_ns_ = 0;
  // Episode bookkeeping.
  bool have_step_ = false;
  std::uint32_t last_step_ = 0;
  std::int64_t last_action_stamp_ = 0;
  std::int64_t last_command_stamp_ = 0;  ///< joint-state time of the last command
  bool late_ = false;
  std::uint64_t late_since_action_ = 0;  ///< late commands since the last accepted step
  std::int64_t stale_wall_command_ns_ = 0;
  bool in_violation_ = false;
  std::int64_t homing_start_ns_ = 0;
  // An action stamped after the newest joint state waits for that joint state (or for a wall-clock
  // timeout), so that ATACOM runs at the state the learner acted on.
  bool pending_ = false;
  ActionInput pending_action_;
  observation::ActionVector pending_data_{};
  std::int64_t pending_wall_ns_ = 0;
  JointArray last_velocity_{};
  std::int64_t period_ns_ = 20000000, action_timeout_ns_ = 30000000, js_max_age_ns_ = 10000000;
  std::int64_t js_timeout_wall_ns_ = 200000000;
  // Workspaces.
  Eigen::VectorXd q_, q_atacom_, a_, k_, empty_;
  Eigen::MatrixXd jq_, jz_;
};

}  // namespace airhockey::safety
