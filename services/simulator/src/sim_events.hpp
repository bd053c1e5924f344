#pragma once
// Two small pieces of the simulator service that the libraries leave to it (no DDS):
//  - the referee event published with the ground truth: the first of goal, own goal, puck off
//    the table, or puck returned from the far side, latched until the next episode starts;
//  - the emulated PA10 gripper position, which the PA10 emulator does not model: a straight-line
//    motion through the phases (home -> above the pick -> down and up -> above the place ->
//    down and up -> home), by the phase progress.
//  - the lab's operator (SimOperator), who puts back a puck that the PA10 cannot reach when the
//    reset sequencer asks for it;
//  - the table's goal return (GoalReturn), which delivers a scored puck back onto the surface.
// Frames and units: table frame, metres, m/s.
#include <array>

#include "pa10/pa10.hpp"
#include "physics/simulation.hpp"
#include "sim_service_config.hpp"

namespace airhockey::simulator {

enum class Referee { kNone, kGoalOpponent, kGoalOwn, kOffTable, kReturned };
const char* to_string(Referee r);

class RefereeTracker {
 public:
  /// "Returned": the puck, on the table and not held, is in the far half (x > 0) moving back
  /// towards the robot faster than this [m/s] (a drifting resting puck is not a return).
  static constexpr double kReturnSpeed = 0.05;

  /// The latched event after this ground truth (the first event since clear()).
  Referee update(const physics::GroundTruth& truth);
  Referee event() const { return event_; }
  void clear() { event_ = Referee::kNone; }

 private:
  Referee event_ = Referee::kNone;
};

/// The puck lies inside the rims and the PA10 does not hold it.
bool puck_on_table(const physics::GroundTruth& truth, const physics::TableGeometry& table = {});

class GripperTrack {
 public:
  using Vec3 = std::array<double, 3>;
  explicit GripperTrack(const Pa10ServiceConfig& config);

  /// A pick-and-place command the PA10 accepted: its positions become the targets.
  void on_accepted(const pa10::Command& command);
  /// The gripper position for the PA10's current state.
  Vec3 update(const pa10::State& state);
  const Vec3& position() const { return position_; }

 private:
  Pa10ServiceConfig config_;
  double pick_x_ = 0.0, pick_y_ = 0.0, place_x_ = 0.0, place_y_ = 0.0;
  Vec3 position_;
  Vec3 origin_;  // where the current phase started
  pa10::Phase phase_ = pa10::Phase::kIdle;
  std::int64_t phase_start_ns_ = 0;
};

/// The operator: on the reset sequencer's "waiting for the operator" (on_request), the puck goes
/// back at rest to config.place delay_s later, provided the PA10 is idle outside the table; while
/// the request stands, again every delay_s. Times: simulated ns.
class SimOperator {
 public:
  explicit SimOperator(const OperatorServiceConfig& config) : config_(config) {}
  void on_request(bool waiting, std::int64_t now_ns);
  /// True when the puck is to be placed now (at config().place).
  bool update(std::int64_t now_ns, const pa10::State& pa10);
  const OperatorServiceConfig& config() const { return config_; }
  bool waiting() const { return waiting_; }

 private:
  OperatorServiceConfig config_;
  bool waiting_ = false;
  std::int64_t due_ns_ = 0;
};

/// The table's goal return (GoalReturnConfig): due delay_s after a goal (the physics' outcome
/// stamp), once per goal, and only while the PA10 is neither over the table nor holding the puck.
/// Times: simulated ns.
class GoalReturn {
 public:
  explicit GoalReturn(const GoalReturnConfig& config) : config_(config) {}
  /// True when the scored puck is to be put at rest at `place` (table frame [m]) now.
  bool update(std::int64_t now_ns, const physics::RefereeEvents& events, const pa10::State& pa10,
              std::array<double, 2>& place);
  const GoalReturnConfig& config() const { return config_; }

 private:
  GoalReturnConfig config_;
  std::int64_t returned_stamp_ns_ = -1;  // the outcome stamp of the goal already returned
};

}  // namespace airhockey::simulator
