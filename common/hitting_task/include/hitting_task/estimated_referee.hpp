#pragma once
// The referee of the real table: decides from the ESTIMATED puck (the estimator's world state),
// the way the lab's referee must, when a hitting episode ends and why. The campaign coordinator
// runs it on every world state; the in-process environment's referee (hitting_task::classify)
// reads the simulator's contact events instead, which a real table does not have.
//
// Rules, in this order, every one absorbing (table frame, metres, seconds):
//  - goal:        the estimate crosses x >= goal_line_x within |y| <= goal_half_width: a goal
//                 is pending, judged with hindsight. The puck seen back on the table (a fresh
//                 estimate goal_return_margin inside the line) cancels it: a shot off a post or the rim beside the mouth, which the estimate, predicted
//                 ahead by the camera's latency, runs past the line (in the first 1200-episode
//                 real-world campaign 33 false goals, all at |y| 0.10-0.12 m). The track lost, or
//                 goal_confirm_steps without the puck seen back, confirm it -> success (own goal:
//                 the same at x <= -goal_line_x). With goal_confirm_steps 0 the crossing decides.
//                 Or the track is lost while the last tracked estimate was within
//                 lost_goal_margin of that line, inside the mouth, moving towards it;
//  - off table:   the estimate outside the table by more than off_table_margin, or the track
//                 lost anywhere else;
//  - returned:    on the far half (x > 0) moving back faster than return_speed, from a fresh
//                 detection, and not within lost_goal_margin of the goal mouth (the estimator's rim
//                 model turns a puck entering the goal around: in the first real-world campaign 30
//                 of 105 "returned" verdicts were goals; a stale estimate there decides nothing);
//  - stopped:     after a hit (the puck-mallet centre distance below hit_distance, and the puck
//                 faster than hit_speed since: a mallet passing close by is no hit),
//                 hit_confirm_steps later, on the robot's half (x < 0) slower than stopped_speed.
// The horizon is the caller's business (a goal still pending then: pending_goal()). Pure logic,
// no I/O.
#include <cstdint>

#include "config/config.hpp"
#include "hitting_task/hitting_env.hpp"

namespace airhockey::hitting_task {

struct EstimatedRefereeConfig {
  double goal_line_x = 0.974;        ///< the rim faces at |x| [m]
  double goal_half_width = 0.125;    ///< the goal mouth |y| [m]
  double table_half_width = 0.519;   ///< the side rims at |y| [m]
  double off_table_margin = 0.05;    ///< [m]
  double lost_goal_margin = 0.15;    ///< [m]
  double return_speed = 0.05;        ///< [m/s]
  double stopped_speed = 0.05;       ///< [m/s]
  double hit_distance = 0.0998;      ///< puck radius + mallet radius + 2 cm [m]
  int hit_confirm_steps = 10;        ///< control steps after the first hit before "stopped" applies
  double hit_speed = 0.2;            ///< the puck moved this fast after a close pass: it was hit [m/s]
  int goal_confirm_steps = 6;        ///< a pending goal is confirmed after this many steps [control steps]
  double goal_return_margin = 0.015; ///< seen back: a fresh estimate this far inside the goal line [m]
};
void read_config(config::Node& node, EstimatedRefereeConfig& c);

/// What the referee sees at one control step.
struct RefereeInput {
  double puck_x = 0, puck_y = 0, puck_vx = 0, puck_vy = 0;  ///< the estimate [m, m/s]
  bool puck_lost = false;   ///< the estimator lost the track
  bool puck_stale = false;  ///< no fresh detection (the estimate is a prediction)
  double mallet_x = 0, mallet_y = 0;  ///< universal joint centre [m]
};

class EstimatedReferee {
 public:
  explicit EstimatedReferee(const EstimatedRefereeConfig& config = {}) : config_(config) {}
  /// Starts an episode.
  void reset();
  /// The verdict after one more step; once not kNone it stays.
  Termination update(const RefereeInput& in);
  Termination verdict() const { return verdict_; }
  bool hit() const { return hit_step_ >= 0; }
  /// A goal (kSuccess or kOwnGoal) waiting for its confirmation, kNone if none.
  Termination pending_goal() const { return pending_; }
  /// How many updates before the one that gave the verdict its evidence lies: for a goal the
  /// crossing of the line (confirmed later) or the last tracked estimate (the track then lost);
  /// 0 for the other verdicts and before one. The episode ends there: its last world state is
  /// the goal's, as in the in-process task, where the physics event ends it.
  int verdict_lag_steps() const { return verdict_lag_; }
  /// The same for the pending goal (the horizon may end the episode with it), 0 without one.
  int pending_lag_steps() const { return pending_ != Termination::kNone ? step_ - pending_step_ : 0; }
  const EstimatedRefereeConfig& config() const { return config_; }

 private:
  EstimatedRefereeConfig config_;
  Termination verdict_ = Termination::kNone;
  int step_ = 0;
  int hit_step_ = -1;
  bool moved_after_hit_ = false;
  bool have_tracked_ = false;
  RefereeInput last_tracked_;
  Termination pending_ = Termination::kNone;
  int pending_step_ = 0;
  int last_tracked_step_ = 0;
  int verdict_lag_ = 0;
};

}  // namespace airhockey::hitting_task
