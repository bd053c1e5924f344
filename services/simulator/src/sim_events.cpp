#include "sim_events.hpp"

#include <algorithm>
#include <cmath>

namespace airhockey::simulator {

const char* to_string(Referee r) {
  switch (r) {
    case Referee::kNone: return "none";
    case Referee::kGoalOpponent: return "goal_opponent";
    case Referee::kGoalOwn: return "goal_own";
    case Referee::kOffTable: return "puck_off_table";
    case Referee::kReturned: return "puck_returned";
  }
  return "?";
}

Referee RefereeTracker::update(const physics::GroundTruth& truth) {
  if (event_ != Referee::kNone) return event_;
  switch (truth.events.outcome) {
    case physics::Outcome::kGoalAway: return event_ = Referee::kGoalOpponent;
    case physics::Outcome::kGoalHome: return event_ = Referee::kGoalOwn;
    case physics::Outcome::kOffTable: return event_ = Referee::kOffTable;
    case physics::Outcome::kNone: break;
  }
  if (!truth.puck_held && truth.puck.x > 0.0 && truth.puck.vx < -kReturnSpeed) event_ = Referee::kReturned;
  return event_;
}

bool puck_on_table(const physics::GroundTruth& truth, const physics::TableGeometry& table) {
  return !truth.puck_held && truth.events.outcome == physics::Outcome::kNone &&
         std::abs(truth.puck.x) <= table.half_length && std::abs(truth.puck.y) <= table.half_width;
}

GripperTrack::GripperTrack(const Pa10ServiceConfig& config)
    : config_(config), position_(config.home_position), origin_(config.home_position) {}

void GripperTrack::on_accepted(const pa10::Command& command) {
  if (command.type != pa10::Command::Type::kPickAndPlace) return;
  pick_x_ = command.pick_x;
  pick_y_ = command.pick_y;
  place_x_ = command.place_x;
  place_y_ = command.place_y;
}

GripperTrack::Vec3 GripperTrack::update(const pa10::State& state) {
  if (state.phase != phase_ || state.phase_start_ns != phase_start_ns_) {
    phase_ = state.phase;
    phase_start_ns_ = state.phase_start_ns;
    origin_ = position_;
  }
  const double p = std::clamp(state.phase_progress, 0.0, 1.0);
  const auto towards = [&](const Vec3& target) {
    Vec3 out;
    for (std::size_t i = 0; i < 3; ++i) out[i] = origin_[i] + (target[i] - origin_[i]) * p;
    return out;
  };
  // Down to the puck and back up over the phase: lowest at its middle.
  const auto dip = [&](double x, double y) {
    const double depth = 1.0 - std::abs(2.0 * p - 1.0);
    return Vec3{x, y, config_.transit_height - (config_.transit_height - config_.grip_height) * depth};
  };
  switch (state.phase) {
    case pa10::Phase::kIdle: position_ = config_.home_position; break;
    case pa10::Phase::kMovingToPick: position_ = towards({pick_x_, pick_y_, config_.transit_height}); break;
    case pa10::Phase::kPicking: position_ = dip(pick_x_, pick_y_); break;
    case pa10::Phase::kTransporting: position_ = towards({place_x_, place_y_, config_.transit_height}); break;
    case pa10::Phase::kPlacing: position_ = dip(place_x_, place_y_); break;
    case pa10::Phase::kRetracting: position_ = towards(config_.home_position); break;
    case pa10::Phase::kFault: break;  // stays where it stopped
  }
  return position_;
}

void SimOperator::on_request(bool waiting, std::int64_t now_ns) {
  if (waiting && !waiting_) due_ns_ = now_ns + static_cast<std::int64_t>(std::llround(config_.delay_s * 1e9));
  waiting_ = waiting;
}

bool SimOperator::update(std::int64_t now_ns, const pa10::State& pa10) {
  if (!config_.enabled || !waiting_ || now_ns < due_ns_) return false;
  if (pa10.phase != pa10::Phase::kIdle || pa10.in_table_workspace || pa10.holding_puck) return false;
  due_ns_ = now_ns + static_cast<std::int64_t>(std::llround(config_.delay_s * 1e9));
  return true;
}

bool GoalReturn::update(std::int64_t now_ns, const physics::RefereeEvents& events, const pa10::State& pa10,
                        std::array<double, 2>& place) {
  const bool away = events.outcome == physics::Outcome::kGoalAway;
  if (!config_.enabled || (!away && events.outcome != physics::Outcome::kGoalHome)) return false;
  if (events.outcome_stamp_ns == returned_stamp_ns_) return false;
  if (now_ns < events.outcome_stamp_ns + static_cast<std::int64_t>(std::llround(config_.delay_s * 1e9))) return false;
  if (pa10.in_table_workspace || pa10.holding_puck) return false;
  returned_stamp_ns_ = events.outcome_stamp_ns;
  place = away ? config_.place_away : config_.place_home;
  return true;
}

}  // namespace airhockey::simulator
