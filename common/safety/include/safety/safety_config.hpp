#pragma once
// Configuration of the safety layer (airhockey::safety): the nominal model ATACOM uses, the
// action filter, the guards and their thresholds, homing. YAML: configs/safety/safety.yaml.
//
// Units: seconds, rad, rad/s; constraint values in their own units (rad for the 14 joint rows,
// m for the 7 Cartesian rows, see airhockey_constraints.hpp). Stamps are int64 ns of the clock
// owned by the simulator or the hardware (the service only reacts to message stamps).

#include <array>
#include <optional>
#include <string>

#include "airhockey_constraints/airhockey_constraints.hpp"
#include "config/config.hpp"

namespace airhockey::safety {

constexpr int kNumJoints = 7;
using JointArray = std::array<double, kNumJoints>;

/// The model ATACOM plans with (the paper's Section VII-D mismatch study varies it).
/// Step 4 of the action path (safety/action_path.hpp): how the command is kept reachable.
enum class ReachRule {
  braking_distance,  ///< (R) and the braking-distance condition (B) per constraint row
  drift_cap,         ///< (R) and |u - u_drift| <= drift_reach_factor a_max T (2026-12-12)
};
const char* to_string(ReachRule r);
/// "braking_distance" | "drift_cap"; throws std::invalid_argument otherwise.
ReachRule parse_reach_rule(const std::string& text);

struct NominalModelConfig {
  /// The 21 constraints and the ATACOM settings (lambda, slack, beta, clipping, tolerances). Its
  /// atacom.velocity_limit are the robot's TRUE velocity limits [rad/s]: the published command
  /// never exceeds them.
  airhockey_constraints::AirHockeyConstraintConfig constraints;
  /// The velocity-controlled nominal model's velocity limits are this fraction of the true ones
  /// (1 = exact model). ATACOM scales the tangential term into the nominal limits; the final
  /// command is then clipped to the true limits (as a tracking controller would truncate it).
  double velocity_limit_scale = 1.0;
  /// Acceleration-aware mapping (safety/action_path.hpp, step 4): ATACOM's tangential part is
  /// scaled so that the command stays within one period's reach of the driver's reference
  /// velocity (the drift/contraction part kept whole). The driver's reference is modelled from
  /// the commands sent, with the two driver figures below.
  bool acceleration_aware = true;
  /// The driver's reference acceleration limit per unit of velocity limit: a_max,i = this x the
  /// TRUE velocity limit_i (the simulator's driver: 0.95 x 10) [1/s].
  double acceleration_per_velocity = 9.5;
  /// The driver clamps its reference velocity to this fraction of the TRUE velocity limits.
  double reference_velocity_scale = 0.95;
  /// The command stays within this x a_max T of the drift/contraction command (ActionPathConfig::
  /// drift_reach_factor, reach_rule drift_cap only): 1 keeps the contraction one period away;
  /// 2 lifts the cap.
  double drift_reach_factor = 1.0;
  /// Step 4's rule: braking_distance (the default) or drift_cap (ActionPathConfig::reach_rule).
  ReachRule reach_rule = ReachRule::braking_distance;
  /// ActionPathConfig::braking_distance_fraction, in (0, 1].
  double braking_distance_fraction = 0.5;
  /// ActionPathConfig::braking_lag_periods, >= 0.
  double braking_lag_periods = 1.0;
  /// ActionPathConfig::braking_acceleration_scale, in (0, 1].
  double braking_acceleration_scale = 0.75;
  /// ActionPathConfig::residual_margin_periods, >= 0 (0: no margin).
  double residual_margin_periods = 0.0;
  /// ActionPathConfig::residual_margin_scale, >= 0 (0: ATACOM's rows not tightened).
  double residual_margin_scale = 0.0;
  /// ActionPathConfig::residual_margin_max, > 0 [row units: m or rad].
  double residual_margin_max = 0.005;
};

/// Thresholds of the guards. Every guard is counted; see docs/safety.md for the behaviours.
struct GuardConfig {
  /// An episode's action is late when no accepted action came for this long in joint-state time
  /// (the simulator's / robot's clock) [s]; default 1.5 control periods.
  double action_timeout_s = 0.03;
  /// An action whose stamp is this much newer than the newest joint state finds the joint state
  /// stale [s].
  double joint_state_max_age_s = 0.01;
  /// No joint state for this long in the service's own monotonic time: stale (the source is
  /// gone; the only clock left is ours) [s].
  double joint_state_timeout_wall_s = 0.2;
  /// Accepted action components: |a_i| <= action_limit_scale * nominal velocity limit_i.
  double action_limit_scale = 1.0;
  /// A constraint value above this is a violation (counted; contraction only while it lasts)
  /// [rad or m].
  double violation_tolerance = 1e-4;
  /// A constraint value above this latches the fault (controlled stop) [rad or m].
  double fault_threshold = 0.02;
  /// Controlled stop: every joint's command ramps to zero within this time [s].
  double stop_time_s = 0.25;
};

struct HomingConfig {
  /// Home: the mallet at this point of the robot base frame [m] (the simulator's home pose), found
  /// by inverse kinematics from `seed`.
  std::array<double, 3> mallet_position{0.65, 0.0, 0.1645};
  JointArray seed{0.0, 0.7, 0.0, -1.3, 0.0, 1.0, 0.0};
  /// Desired velocity: the mallet at gain (p_home - p), the joints at gain (q_home - q) in the
  /// null space of the mallet Jacobian [1/s].
  double gain = 2.0;
  double damping = 0.05;         ///< of the mallet Jacobian's damped pseudo-inverse [m]
  double speed_scale = 0.3;      ///< scaled (direction kept) into this fraction of the nominal velocity limits
  double position_tolerance = 0.01;  ///< home when every |q - q_home| is below [rad]
  double velocity_tolerance = 0.05;  ///< and every |qd| below [rad/s]
  double timeout_s = 20.0;       ///< not home after this long: fault
  /// Leaving a bound: while homing, every constraint row's slack is floored where its slack rate
  /// alpha(mu) reaches this value (ActionPath::map_velocity; atacom::AtacomController::
  /// set_slack_floor). 0: the plain slack tolerance, where an arm resting on a bound barely
  /// leaves it (and on a profile with joint friction may not leave it at all) [dimensionless].
  double escape_slack_rate = 0.1;
};

/// The action path's command timing (SafetyConfig::timing, YAML `command_timing`).
struct CommandTimingConfig {
  /// true: identified on line (the values below are used until then); false: fixed.
  bool identify = true;
  /// L, or the assumption until identified: one period late, what a driver that waits for its next
  /// segment gives a command computed from the state of the boundary [s].
  double latency_s = 0.02;
  /// tau, or the assumption until identified [s].
  double tracking_lag_s = 0.0;
  /// An identified latency or lag beyond these: the robot is not the one the safety path can
  /// protect, the controller refuses to run (fault with the reason) [s].
  double max_latency_s = 0.045;
  double max_tracking_lag_s = 0.012;
  /// The hypothesis grid: latency 0 .. 3 periods - max_tracking_lag_s in latency_step_s, lag 0 ..
  /// max_tracking_lag_s + lag_step_s in lag_step_s [s].
  double latency_step_s = 0.001;
  double lag_step_s = 0.003;
  /// Forgetting of the fit: an informative sample's weight falls by e over this much joint-state
  /// time [s].
  double memory_s = 4.0;
  /// Joint states over which position changes are compared.
  int window_samples = 10;
  /// Identified: the fit this far away in latency is identify_contrast times worse [s].
  double identify_offset_s = 0.003;
  double identify_contrast = 1.15;
  /// Informative samples (the hypotheses' predictions differ) needed before identifying.
  int min_samples = 1000;
};


struct SafetyConfig {
  NominalModelConfig nominal;
  GuardConfig guards;
  HomingConfig homing;
  double control_period_s = 0.02;   ///< one command per period [s] (50 Hz)
  double action_filter_ratio = 0.3; ///< r_u of u = r_u u_sample + (1 - r_u) u_prev
  /// When a command runs, and whether it is identified on line (safety/command_timing.hpp).
  CommandTimingConfig timing;
};

/// Absolute path of configs/atacom/airhockey_constraints.yaml in the source tree.
std::string default_constraints_path();
/// Absolute path of configs/safety/safety.yaml in the source tree.
std::string default_config_path();

/// The repository's configs/safety/safety.yaml. Throws config::ConfigError when unusable.
SafetyConfig default_config();

// YAML keys: control_period_s, action_filter_ratio, nominal_model {constraints_file (relative to
// the YAML file), velocity_limit_scale, lambda, slack, beta {joint, mallet_x, ...},
// slack_tolerance, drift_clipping, rank_threshold, acceleration_aware,
// acceleration_per_velocity, reference_velocity_scale, drift_reach_factor}, guards {...}, homing {...},
// command_timing {identify, latency_s, tracking_lag_s, max_latency_s, max_tracking_lag_s, ...}.
void read_config(config::Node& node, GuardConfig& c);
void read_config(config::Node& node, HomingConfig& c);
void read_config(config::Node& node, NominalModelConfig& c);
void read_config(config::Node& node, SafetyConfig& c);
void read_config(config::Node& node, CommandTimingConfig& c);
/// Throws std::invalid_argument for inconsistent values.
void validate(const CommandTimingConfig& c, double control_period_s);

/// Throws std::invalid_argument for inconsistent values (timeouts, ratios, thresholds).
void validate(const SafetyConfig& c);

}  // namespace airhockey::safety
