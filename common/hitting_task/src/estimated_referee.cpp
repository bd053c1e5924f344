#include "hitting_task/estimated_referee.hpp"

#include <cmath>

namespace airhockey::hitting_task {

void read_config(config::Node& n, EstimatedRefereeConfig& c) {
  using config::Range;
  n.optional("goal_line_x", c.goal_line_x, Range{0.1, 5.0});
  n.optional("goal_half_width", c.goal_half_width, Range{0.01, 1.0});
  n.optional("table_half_width", c.table_half_width, Range{0.1, 5.0});
  n.optional("off_table_margin", c.off_table_margin, Range{0.0, 1.0});
  n.optional("lost_goal_margin", c.lost_goal_margin, Range{0.0, 1.0});
  n.optional("return_speed", c.return_speed, Range{0.0, 10.0});
  n.optional("stopped_speed", c.stopped_speed, Range{0.0, 10.0});
  n.optional("hit_distance", c.hit_distance, Range{0.01, 1.0});
  n.optional("hit_confirm_steps", c.hit_confirm_steps, Range{0, 10000});
  n.optional("hit_speed", c.hit_speed, Range{0.0, 10.0});
  n.optional("goal_confirm_steps", c.goal_confirm_steps, Range{0, 1000});
  n.optional("goal_return_margin", c.goal_return_margin, Range{0.0, 1.0});
}

void EstimatedReferee::reset() {
  verdict_ = Termination::kNone;
  step_ = 0;
  hit_step_ = -1;
  moved_after_hit_ = false;
  have_tracked_ = false;
  pending_ = Termination::kNone;
  pending_step_ = 0;
  last_tracked_step_ = 0;
  verdict_lag_ = 0;
}

Termination EstimatedReferee::update(const RefereeInput& in) {
  if (verdict_ != Termination::kNone) return verdict_;
  ++step_;
  const auto& c = config_;
  // A pending goal: confirmed by a lost track or by time, cancelled by the puck seen back.
  if (pending_ != Termination::kNone) {
    const double sign = pending_ == Termination::kSuccess ? 1.0 : -1.0;
    // Seen back: a fresh estimate inside the line again. A puck that went in leaves the table; one
    // off a post or the rim comes back, or slides along the line across the mouth (vx near 0).
    const bool seen_back = !in.puck_lost && !in.puck_stale && sign * in.puck_x < c.goal_line_x - c.goal_return_margin;
    if (in.puck_lost || (!seen_back && step_ - pending_step_ >= c.goal_confirm_steps)) {
      verdict_lag_ = step_ - pending_step_;
      return verdict_ = pending_;
    }
    if (!seen_back) return verdict_;
    pending_ = Termination::kNone;
  }
  if (in.puck_lost) {
    // Lost: into a goal if it was last seen heading into one, else off the table.
    const RefereeInput& p = last_tracked_;
    const bool in_mouth = have_tracked_ && std::abs(p.puck_y) <= c.goal_half_width;
    const int lag = step_ - last_tracked_step_;
    if (in_mouth && p.puck_x >= c.goal_line_x - c.lost_goal_margin && p.puck_vx > 0) {
      verdict_lag_ = lag;
      return verdict_ = Termination::kSuccess;
    }
    if (in_mouth && p.puck_x <= -c.goal_line_x + c.lost_goal_margin && p.puck_vx < 0) {
      verdict_lag_ = lag;
      return verdict_ = Termination::kOwnGoal;
    }
    return verdict_ = Termination::kOffTable;
  }
  // A prediction without a fresh detection (puck_stale) says nothing about the far rim: the
  // estimator's rim model bounces a puck that went into the goal mouth. It neither returns the
  // puck nor replaces the last measured state.
  if (in.puck_stale) {
    if (have_tracked_ && last_tracked_.puck_x > 0.0) return verdict_;
  } else {
    last_tracked_ = in;
    last_tracked_step_ = step_;
    have_tracked_ = true;
  }
  const bool in_mouth = std::abs(in.puck_y) <= c.goal_half_width;
  const auto goal = [&](Termination kind) {
    if (c.goal_confirm_steps == 0) return verdict_ = kind;
    pending_ = kind;
    pending_step_ = step_;
    return verdict_;
  };
  if (in.puck_x >= c.goal_line_x && in_mouth) return goal(Termination::kSuccess);
  if (in.puck_x <= -c.goal_line_x && in_mouth) return goal(Termination::kOwnGoal);
  if (std::abs(in.puck_x) > c.goal_line_x + c.off_table_margin || std::abs(in.puck_y) > c.table_half_width + c.off_table_margin)
    return verdict_ = Termination::kOffTable;
  // Returned: moving back on the far half, but not yet while in front of the goal mouth, where the
  // estimator's rim model turns a puck entering the goal around before the track is lost.
  const bool at_mouth = in_mouth && in.puck_x > c.goal_line_x - c.lost_goal_margin;
  if (in.puck_x > 0.0 && in.puck_vx < -c.return_speed && !at_mouth) return verdict_ = Termination::kPuckReturned;
  if (hit_step_ < 0 && std::hypot(in.puck_x - in.mallet_x, in.puck_y - in.mallet_y) < c.hit_distance) hit_step_ = step_;
  const double speed = std::hypot(in.puck_vx, in.puck_vy);
  if (hit_step_ >= 0 && speed >= c.hit_speed) moved_after_hit_ = true;
  if (moved_after_hit_ && step_ - hit_step_ >= c.hit_confirm_steps && in.puck_x < 0.0 && speed < c.stopped_speed)
    return verdict_ = Termination::kPuckStopped;
  return verdict_;
}

}  // namespace airhockey::hitting_task
