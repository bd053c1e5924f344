#pragma once
// A scripted striker for the hitting task: no learning, the same action path as the learner
// (HittingEnv::agent_action_for -> the safety path's tangent action, filter inverted). It proves
// the physics and the arm's speed under ATACOM before any learning.
//
// Plan (table frame, metres, seconds; the puck starts at rest):
//   approach  the mallet (universal joint centre) moves to the set-up point behind the puck on
//             the puck-to-goal line, setup_distance_m behind the contact point, at up to
//             approach_speed_m_s (proportional approach, gain approach_gain_1_s);
//   strike    once at the set-up point (align_tolerance_m across the line, align_along_tolerance_m
//             along it, slower than align_speed_m_s): full speed along the line through the
//             puck, strike_speed_m_s, with a pull back onto the line;
//   recover   after the first hit (or past the puck by follow_through_m): the mallet stops.
// The Cartesian velocity becomes a joint velocity by damped least squares on the mallet
// Jacobian, the height held at the set-point, and a null-space pull towards the home pose.

#include <array>

#include "hitting_task/hitting_env.hpp"

namespace airhockey::hitting_task {

struct ScriptedStrikerConfig {
  double setup_distance_m = 0.30;    ///< set-up point behind the contact point [m]
  /// Switch to the strike within this of the set-up point, across the line [m] (1 cm across
  /// turns the puck by ~7 degrees: ~17 cm at the goal)...
  double align_tolerance_m = 0.004;
  double align_along_tolerance_m = 0.03;  ///< ... and along it [m]
  double align_speed_m_s = 0.15;     ///< ... with the mallet slower than this [m/s]
  double lateral_gain_1_s = 15.0;    ///< pull back onto the strike line during the strike [1/s]
  double approach_speed_m_s = 1.0;   ///< [m/s]
  double approach_gain_1_s = 6.0;    ///< proportional approach [1/s]
  double strike_speed_m_s = 2.5;     ///< desired mallet speed along the strike line [m/s]
  double follow_through_m = 0.10;    ///< the strike ends this far past the puck's start [m]
  double height_gain_1_s = 10.0;     ///< mallet height back to the set-point [1/s]
  double posture_gain_1_s = 1.0;     ///< null-space pull towards the home pose [1/s]
  double damping = 0.02;             ///< damped least squares on the mallet Jacobian [m]
  /// Weight the least squares by the velocity limits (W^-1 = diag(v_max^2)); false: plain.
  bool limit_weighted = false;
  double mallet_z_table_m = 0.0645;  ///< the height set-point of the universal joint, table frame [m]
  /// The set-up point stays inside the mallet's bounds by this margin (the own table end at
  /// x = -0.92585 and the rims at |y| = 0.47085, table frame): a script that parks the mallet
  /// beyond a bound only tests ATACOM's hold there [m].
  double setup_margin_m = 0.02;
  double mallet_x_min_m = -0.92585;  ///< table frame [m]
  double mallet_y_max_m = 0.47085;   ///< [m]
  double goal_x_m = 0.974;           ///< aim: the centre of the opponent's goal [m]
  double goal_y_m = 0.0;
};

class ScriptedStriker {
 public:
  enum class Phase { kApproach, kStrike, kRecover };

  explicit ScriptedStriker(const ScriptedStrikerConfig& config = {}) : config_(config) {}
  /// Call after env.reset(): plans from the puck's position now.
  void reset(const HittingEnv& env);
  /// The agent action for the environment's state now.
  Action act(HittingEnv& env);
  Phase phase() const { return phase_; }

 private:
  ScriptedStrikerConfig config_;
  Phase phase_ = Phase::kApproach;
  std::array<double, 2> puck0_{}, direction_{}, setup_{};
};

}  // namespace airhockey::hitting_task
