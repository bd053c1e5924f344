// The reset sequencer's state machine against the emulated PA10 (common/pa10) and a toy puck and
// safety side: every transition, every timeout, every fault, the retries, the interlock, the
// operator cases and the config.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <memory>
#include <random>
#include <vector>

#include "config/config.hpp"
#include "pa10/pa10.hpp"
#include "reset_sequencer/reset_sequencer.hpp"

namespace airhockey::reset_sequencer {
namespace {

constexpr std::int64_t kMs = 1000000;
constexpr std::int64_t kStepNs = 10 * kMs;

Pa10Phase to_phase(pa10::Phase p) {
  switch (p) {
    case pa10::Phase::kIdle: return Pa10Phase::idle;
    case pa10::Phase::kMovingToPick: return Pa10Phase::moving_to_pick;
    case pa10::Phase::kPicking: return Pa10Phase::picking;
    case pa10::Phase::kTransporting: return Pa10Phase::carrying;
    case pa10::Phase::kPlacing: return Pa10Phase::placing;
    case pa10::Phase::kRetracting: return Pa10Phase::retracting;
    case pa10::Phase::kFault: return Pa10Phase::fault;
  }
  return Pa10Phase::fault;
}

// The world the sequencer sees: the emulated PA10, a puck, the safety side's homed flag, each
// controllable by the test, observed every 10 ms.
struct Plant {
  explicit Plant(const pa10::Pa10Config& c = {}) : arm(c) {}
  pa10::Pa10Emulator arm;
  std::int64_t now = 0;
  double puck_x = -0.3, puck_y = 0.2;
  double puck_vx = 0.0, puck_vy = 0.0;  // reported by the "estimator" (the puck does not move)
  bool held = false;
  bool visible = true;          // the vision sees the puck (when not held)
  bool homed = true;            // the safety side reports homed and holding
  bool arm_sees_home = true;    // the PA10's own interlock input
  bool safety_publishing = true, pa10_publishing = true;
  std::vector<double> slide_after_place;  // x offset of the puck after the k-th place
  std::vector<double> move_at_pick;       // x offset of the puck when the k-th pick command arrives
  int places = 0, picks = 0;
  // A moving puck: integrated when set (puck_vx, puck_vy, plus the drift below while not held;
  // a side rim at |y| = 0.487 stops it; placed pucks start at rest).
  bool integrate = false;
  double drift_ax = 0.0, drift_ay = 0.0;   // on the +y half only
  double drift_min_y = 0.0;
  double bounce_lo = -1e9, bounce_hi = 1e9;  // x where a moving puck turns back
  SafetyObservation safety;
  Pa10Observation pa10_obs;

  pa10::Environment env() const {
    return {arm_sees_home, puck_x, puck_y, held ? 0.0 : std::hypot(puck_vx, puck_vy)};
  }
  void step() {
    now += kStepNs;
    if (integrate && !held) {
      const double dt = kStepNs * 1e-9;
      if (puck_y > drift_min_y) {
        puck_vx += drift_ax * dt;
        puck_vy += drift_ay * dt;
      }
      puck_x += puck_vx * dt;
      puck_y += puck_vy * dt;
      if ((puck_x < bounce_lo && puck_vx < 0.0) || (puck_x > bounce_hi && puck_vx > 0.0)) puck_vx = -puck_vx;
      if (std::abs(puck_y) > 0.487) {
        puck_y = std::copysign(0.487, puck_y);
        puck_vy = 0.0;
        puck_vx = 0.0;  // the rim's friction holds it
      }
    }
    const pa10::Effects fx = arm.update(now, env());
    if (fx.grab_puck) held = true;
    if (fx.place_puck) {
      held = false;
      const double slide = places < static_cast<int>(slide_after_place.size()) ? slide_after_place[static_cast<std::size_t>(places)] : 0.0;
      puck_x = fx.place_x + slide;
      puck_y = fx.place_y;
      if (integrate) puck_vx = puck_vy = 0.0;
      ++places;
    }
  }
  Observations obs() {
    Observations o;
    if (safety_publishing) safety = {true, now, homed};
    o.safety = safety;
    if (pa10_publishing) {
      const auto& s = arm.state();
      pa10_obs.valid = true;
      pa10_obs.stamp_ns = now;
      pa10_obs.command_id = s.command_id;
      pa10_obs.phase = to_phase(s.phase);
      pa10_obs.in_shared_workspace = s.in_table_workspace;
      pa10_obs.holding_puck = s.holding_puck;
      pa10_obs.failed_picks = static_cast<std::uint32_t>(s.sequences_failed);
      pa10_obs.fault_reason = s.fault == pa10::Fault::kNone ? "" : pa10::to_string(s.fault);
    }
    o.pa10 = pa10_obs;
    o.puck.valid = true;
    o.puck.stamp_ns = now;
    o.puck.tracking = visible && !held;
    o.puck.x = puck_x;
    o.puck.y = puck_y;
    o.puck.vx = puck_vx;
    o.puck.vy = puck_vy;
    return o;
  }
  void apply(const Pa10Order& order) {
    pa10::Command c;
    c.id = order.command_id;
    c.pick_x = order.pick_x;
    c.pick_y = order.pick_y;
    c.place_x = order.place_x;
    c.place_y = order.place_y;
    switch (order.kind) {
      case Pa10CommandKind::pick_and_place:
        c.type = pa10::Command::Type::kPickAndPlace;
        if (picks < static_cast<int>(move_at_pick.size())) puck_x += move_at_pick[static_cast<std::size_t>(picks)];
        ++picks;
        break;
      case Pa10CommandKind::retract: c.type = pa10::Command::Type::kAbort; break;
      case Pa10CommandKind::clear_fault: c.type = pa10::Command::Type::kClearFault; break;
    }
    arm.command(c, now, env());
  }
};

class ResetTest : public ::testing::Test {
 protected:
  void make(const ResetConfig& c = {}, const pa10::Pa10Config& p = {}) {
    cfg_ = c;
    seq_ = std::make_unique<ResetSequencer>(c, 100);
    plant_ = std::make_unique<Plant>(p);
    phases_.clear();
    sent_.clear();
    homed_at_send_.clear();
  }
  void SetUp() override { make(); }

  void step() {
    plant_->step();
    const Output out = seq_->update(plant_->now, plant_->obs());
    const Phase ph = seq_->status().phase;
    if (phases_.empty() || phases_.back() != ph) phases_.push_back(ph);
    if (out.command) {
      sent_.push_back(*out.command);
      homed_at_send_.push_back(plant_->homed);
      plant_->apply(*out.command);
    }
  }
  bool run_until(const std::function<bool()>& done, double max_s) {
    const std::int64_t end = plant_->now + static_cast<std::int64_t>(max_s * 1e9);
    while (plant_->now < end) {
      step();
      if (done()) return true;
    }
    return false;
  }
  bool run_until_phase(Phase p, double max_s) {
    return run_until([&] { return seq_->status().phase == p; }, max_s);
  }
  void request(double x = -0.5, double y = -0.1, double tol = 0.01, std::uint64_t id = 1) {
    seq_->request(Request{id, 7, x, y, tol});
  }
  int count(Pa10CommandKind k) const {
    int n = 0;
    for (const auto& c : sent_) n += c.kind == k;
    return n;
  }
  const Status& st() const { return seq_->status(); }

  ResetConfig cfg_;
  std::unique_ptr<ResetSequencer> seq_;
  std::unique_ptr<Plant> plant_;
  std::vector<Phase> phases_;
  std::vector<Pa10Order> sent_;
  std::vector<bool> homed_at_send_;
};

// ---- the nominal sequence ----

TEST_F(ResetTest, PutsThePuckAtTheTargetThroughEveryPhaseInOrder) {
  step();
  EXPECT_EQ(st().phase, Phase::idle);
  request(-0.5, -0.1, 0.01, 42);
  ASSERT_TRUE(run_until_phase(Phase::done, 20.0)) << st().fault_reason;
  const std::vector<Phase> expected{Phase::idle,    Phase::homing_robot, Phase::waiting_puck_rest, Phase::picking,
                                    Phase::placing, Phase::retracting,   Phase::verifying,         Phase::done};
  EXPECT_EQ(phases_, expected);
  EXPECT_EQ(st().request_id, 42u);
  EXPECT_EQ(st().episode_id, 7u);
  EXPECT_EQ(st().attempts, 1u);
  EXPECT_EQ(st().fault, FaultKind::none);
  ASSERT_EQ(sent_.size(), 1u);
  EXPECT_EQ(sent_[0].kind, Pa10CommandKind::pick_and_place);
  EXPECT_EQ(sent_[0].command_id, 100u);
  EXPECT_DOUBLE_EQ(sent_[0].pick_x, -0.3);
  EXPECT_DOUBLE_EQ(sent_[0].pick_y, 0.2);
  EXPECT_DOUBLE_EQ(sent_[0].place_x, -0.5);
  EXPECT_DOUBLE_EQ(sent_[0].place_y, -0.1);
  EXPECT_DOUBLE_EQ(plant_->puck_x, -0.5);
  EXPECT_DOUBLE_EQ(st().puck_x, -0.5);
  EXPECT_DOUBLE_EQ(st().puck_y, -0.1);
  EXPECT_EQ(st().counters.done, 1u);
  // The plant time by phase: every phase of the sequence had some, and they add up to the request's.
  double sum = 0.0;
  for (std::size_t i = 0; i < kNumPhases; ++i) sum += st().phase_s[i];
  EXPECT_NEAR(sum, st().elapsed_s, 1e-9);
  for (Phase p : {Phase::waiting_puck_rest, Phase::picking, Phase::placing, Phase::retracting, Phase::verifying})
    EXPECT_GT(st().phase_s[static_cast<std::size_t>(p)], 0.0) << to_string(p);
  EXPECT_GT(st().elapsed_s, 1.0);
  // Done stays done; the next request starts again.
  run_until([] { return false; }, 1.0);
  EXPECT_EQ(st().phase, Phase::done);
  request(-0.2, 0.1, 0.01, 43);
  ASSERT_TRUE(run_until_phase(Phase::done, 20.0)) << st().fault_reason;
  EXPECT_EQ(st().request_id, 43u);
  sum = 0.0;
  for (std::size_t i = 0; i < kNumPhases; ++i) sum += st().phase_s[i];
  EXPECT_NEAR(sum, st().elapsed_s, 1e-9) << "the second request's own times";
  EXPECT_DOUBLE_EQ(plant_->puck_x, -0.2);
  EXPECT_EQ(sent_.size(), 2u);
  EXPECT_EQ(sent_[1].command_id, 101u);
}

TEST_F(ResetTest, APuckAlreadyInPlaceIsVerifiedWithoutAPick) {
  request(-0.3, 0.205, 0.01);
  ASSERT_TRUE(run_until_phase(Phase::done, 5.0));
  EXPECT_TRUE(sent_.empty());
  EXPECT_EQ(st().attempts, 0u);
  const std::vector<Phase> expected{Phase::homing_robot, Phase::waiting_puck_rest, Phase::verifying, Phase::done};
  EXPECT_EQ(phases_, expected);

  ResetConfig c;
  c.skip_if_in_place = false;
  make(c);
  request(-0.3, 0.205, 0.01);
  ASSERT_TRUE(run_until_phase(Phase::done, 20.0));
  EXPECT_EQ(count(Pa10CommandKind::pick_and_place), 1);
}

TEST_F(ResetTest, WaitsForThePuckToComeToRest) {
  plant_->integrate = true;
  plant_->puck_vx = 0.1;  // still sliding
  request();
  ASSERT_TRUE(run_until_phase(Phase::waiting_puck_rest, 1.0));
  run_until([] { return false; }, 3.0);
  EXPECT_EQ(st().phase, Phase::waiting_puck_rest);
  EXPECT_TRUE(sent_.empty());
  plant_->puck_vx = 0.002;  // all but at rest: steady over the fit window, then picked
  ASSERT_TRUE(run_until_phase(Phase::picking, 1.0 + cfg_.pick_fit_s + cfg_.rest_hold_s));
  ASSERT_TRUE(run_until_phase(Phase::done, 20.0)) << st().fault_reason;
}

// ---- requests ----

TEST_F(ResetTest, DuplicateBusyAndFaultedRequestsAreIgnored) {
  request(-0.5, -0.1, 0.01, 1);
  ASSERT_TRUE(run_until_phase(Phase::picking, 5.0));
  request(-0.5, -0.1, 0.01, 1);  // duplicate
  request(0.2, 0.0, 0.01, 2);    // busy: only the last pending one counts
  step();
  EXPECT_EQ(st().counters.requests_ignored, 1u);
  EXPECT_EQ(st().request_id, 1u);
  ASSERT_TRUE(run_until_phase(Phase::done, 20.0));
  request(-0.5, -0.1, 0.01, 1);  // the same id again, after done
  step();
  EXPECT_EQ(st().phase, Phase::done);
  EXPECT_EQ(st().counters.requests_ignored, 2u);
  EXPECT_EQ(st().counters.requests, 1u);
}

TEST_F(ResetTest, AnInvalidRequestFaultsAndAClearGoesIdle) {
  request(0.95, 0.0, 0.01);  // outside the PA10's reach
  step();
  EXPECT_EQ(st().phase, Phase::fault);
  EXPECT_EQ(st().fault, FaultKind::invalid_request);
  EXPECT_NE(st().fault_reason.find("outside the PA10's reach"), std::string::npos) << st().fault_reason;
  request(0.0, 0.0, 0.01, 5);  // ignored while faulted
  step();
  EXPECT_EQ(st().phase, Phase::fault);
  EXPECT_EQ(st().counters.requests_ignored, 1u);
  seq_->operator_command();
  step();
  EXPECT_EQ(st().phase, Phase::idle);
  EXPECT_TRUE(st().fault_reason.empty());
  request(-0.2, 0.0, 0.0, 6);  // tolerance 0
  step();
  EXPECT_EQ(st().fault, FaultKind::invalid_request);
  EXPECT_TRUE(sent_.empty());
}

// The puck is watched while the iiwa homes: a puck at rest all along is picked as soon as the arm
// is home and the steadiness has held for rest_hold_s, without a whole new fit window after it.
TEST_F(ResetTest, APuckAtRestWhileTheIiwaHomesIsPickedAsSoonAsItIsHome) {
  plant_->homed = false;
  request();
  run_until([] { return false; }, 3.0);
  EXPECT_EQ(st().phase, Phase::homing_robot);
  EXPECT_TRUE(sent_.empty());
  plant_->homed = true;
  ASSERT_TRUE(run_until_phase(Phase::picking, 5.0)) << to_string(st().phase);
  const double waited = st().phase_s[static_cast<std::size_t>(Phase::waiting_puck_rest)];
  std::printf("waiting for the puck after the arm was home: %.3f s (fit window %.2f s, hold %.2f s)\n", waited,
              cfg_.pick_fit_s, cfg_.rest_hold_s);
  EXPECT_LT(waited, cfg_.pick_fit_s) << "the fit window filled while the arm homed";
  EXPECT_LE(waited, cfg_.rest_hold_s + 0.1);
  EXPECT_TRUE(homed_at_send_.at(0)) << "still never sent before the arm is home";
}

// ---- the interlock, this side ----

TEST_F(ResetTest, NeverSendsThePa10InWhileTheIiwaIsNotHomedAndHolding) {
  plant_->homed = false;
  request();
  run_until([] { return false; }, 10.0);
  EXPECT_EQ(st().phase, Phase::homing_robot);
  EXPECT_TRUE(sent_.empty());
  plant_->homed = true;
  ASSERT_TRUE(run_until_phase(Phase::waiting_puck_rest, 1.0));
  // Lost again before the pick: back to waiting for it, still nothing sent.
  plant_->homed = false;
  run_until([] { return false; }, 2.0);
  EXPECT_EQ(st().phase, Phase::homing_robot);
  EXPECT_GE(st().counters.interlock_waits, 1u);
  EXPECT_TRUE(sent_.empty());
  plant_->homed = true;
  ASSERT_TRUE(run_until_phase(Phase::done, 20.0)) << st().fault_reason;
  for (bool h : homed_at_send_) EXPECT_TRUE(h);
}

TEST_F(ResetTest, AStaleSafetyStateIsNotHomed) {
  step();
  plant_->safety_publishing = false;  // last said homed, then nothing
  run_until([] { return false; }, 1.0);
  request();
  run_until([] { return false; }, 5.0);
  EXPECT_EQ(st().phase, Phase::homing_robot);
  EXPECT_TRUE(sent_.empty());
  EXPECT_NE(st().phase, Phase::picking);
  plant_->safety_publishing = true;
  ASSERT_TRUE(run_until_phase(Phase::done, 20.0)) << st().fault_reason;
}

TEST_F(ResetTest, HomedLostWhileThePa10IsInTheWorkspaceRetractsAndFaults) {
  request();
  ASSERT_TRUE(run_until([&] { return plant_->arm.state().phase == pa10::Phase::kTransporting; }, 10.0));
  ASSERT_TRUE(plant_->arm.state().in_table_workspace);
  plant_->homed = false;  // the safety side says the iiwa is not homed (the PA10's own input still says home)
  step();
  EXPECT_EQ(st().phase, Phase::fault);
  EXPECT_EQ(st().fault, FaultKind::interlock_lost);
  ASSERT_EQ(sent_.size(), 2u);
  EXPECT_EQ(sent_[1].kind, Pa10CommandKind::retract);
  EXPECT_EQ(st().counters.interlock_aborts, 1u);
  EXPECT_EQ(plant_->arm.state().phase, pa10::Phase::kRetracting);
  ASSERT_TRUE(run_until([&] { return !plant_->arm.state().in_table_workspace; }, 5.0));
  EXPECT_EQ(count(Pa10CommandKind::retract), 1);  // once
  EXPECT_EQ(st().phase, Phase::fault);
}

TEST_F(ResetTest, AStaleSafetyStateWhileThePa10IsInTheWorkspaceRetractsAndFaults) {
  request();
  ASSERT_TRUE(run_until_phase(Phase::picking, 5.0));
  ASSERT_TRUE(run_until([&] { return plant_->arm.state().in_table_workspace; }, 1.0));
  plant_->safety_publishing = false;
  ASSERT_TRUE(run_until_phase(Phase::fault, 1.0));
  EXPECT_EQ(st().fault, FaultKind::interlock_lost);
  EXPECT_NE(st().fault_reason.find("stale"), std::string::npos) << st().fault_reason;
  EXPECT_EQ(count(Pa10CommandKind::retract), 1);
}

TEST_F(ResetTest, AnInterlockBreakOutsideARequestStillRetractsThePa10) {
  // A PA10 in the workspace that no request of ours sent, and the iiwa not homed.
  pa10::Command c;
  c.id = 5;
  c.pick_x = -0.3; c.pick_y = 0.2; c.place_x = 0.0; c.place_y = 0.0;
  plant_->arm.command(c, 0, plant_->env());
  step();
  EXPECT_TRUE(sent_.empty());  // homed: nothing to do
  plant_->homed = false;
  step();
  ASSERT_EQ(sent_.size(), 1u);
  EXPECT_EQ(sent_[0].kind, Pa10CommandKind::retract);
  EXPECT_EQ(st().phase, Phase::idle);  // no request to fault
}

// ---- timeouts ----

TEST_F(ResetTest, HomingTimeout) {
  plant_->homed = false;
  request();
  ASSERT_TRUE(run_until_phase(Phase::fault, 31.0));
  EXPECT_EQ(st().fault, FaultKind::homing_timeout);
  EXPECT_NE(st().fault_reason.find("homed and holding"), std::string::npos) << st().fault_reason;
  EXPECT_NEAR(static_cast<double>(plant_->now) * 1e-9, cfg_.homing_timeout_s, 0.05);
  EXPECT_TRUE(sent_.empty());
}

TEST_F(ResetTest, HomingTimeoutWhenThePa10IsNotOutOfTheWorkspace) {
  pa10::Pa10Config slow;
  slow.move_to_pick_s = 100.0;
  make({}, slow);
  pa10::Command c;
  c.id = 5;
  c.pick_x = -0.3; c.pick_y = 0.2; c.place_x = 0.0; c.place_y = 0.0;
  plant_->arm.command(c, 0, plant_->env());
  request();
  ASSERT_TRUE(run_until_phase(Phase::fault, 31.0));
  EXPECT_EQ(st().fault, FaultKind::homing_timeout);
  EXPECT_NE(st().fault_reason.find("PA10 is not idle"), std::string::npos) << st().fault_reason;
  // In fault with the PA10 in the workspace: it is sent out.
  EXPECT_EQ(count(Pa10CommandKind::retract), 1);
}

TEST_F(ResetTest, PuckRestTimeout) {
  plant_->integrate = true;
  plant_->bounce_lo = -0.6;
  plant_->bounce_hi = 0.0;
  plant_->puck_vx = 0.1;  // back and forth, never steady and slow
  request();
  ASSERT_TRUE(run_until_phase(Phase::fault, 16.0));
  EXPECT_EQ(st().fault, FaultKind::puck_rest_timeout);
  EXPECT_NEAR(static_cast<double>(plant_->now) * 1e-9, cfg_.puck_rest_timeout_s, 0.05);
  EXPECT_TRUE(sent_.empty());
}

TEST_F(ResetTest, PickTimeoutRetractsThePa10) {
  pa10::Pa10Config slow;
  slow.move_to_pick_s = 20.0;
  make({}, slow);
  request();
  ASSERT_TRUE(run_until_phase(Phase::fault, 12.0));
  EXPECT_EQ(st().fault, FaultKind::pick_timeout);
  EXPECT_EQ(count(Pa10CommandKind::retract), 1);
  EXPECT_EQ(plant_->arm.state().phase, pa10::Phase::kRetracting);
}

TEST_F(ResetTest, PlaceTimeoutRetractsThePa10) {
  pa10::Pa10Config slow;
  slow.transport_s = 20.0;
  make({}, slow);
  request();
  ASSERT_TRUE(run_until_phase(Phase::fault, 15.0));
  EXPECT_EQ(st().fault, FaultKind::place_timeout);
  EXPECT_EQ(count(Pa10CommandKind::retract), 1);
}

TEST_F(ResetTest, RetractTimeout) {
  pa10::Pa10Config slow;
  slow.retract_s = 20.0;
  make({}, slow);
  request();
  ASSERT_TRUE(run_until_phase(Phase::fault, 20.0));
  EXPECT_EQ(st().fault, FaultKind::retract_timeout);
  EXPECT_EQ(phases_[phases_.size() - 2], Phase::retracting);
  EXPECT_EQ(count(Pa10CommandKind::retract), 0);  // it is retracting already
}

TEST_F(ResetTest, VerifyTimeout) {
  // The last attempt: a puck never in place within the verify window, too fast to start from.
  ResetConfig c;
  c.max_attempts = 1;
  make(c);
  request();
  ASSERT_TRUE(run_until_phase(Phase::verifying, 20.0));
  plant_->puck_vx = 0.1;  // never seen at rest
  ASSERT_TRUE(run_until_phase(Phase::fault, 6.0));
  EXPECT_EQ(st().fault, FaultKind::verify_timeout);
}

TEST_F(ResetTest, Pa10CommandNotTakenFaultsWithThePa10sReason) {
  plant_->arm_sees_home = false;  // the PA10's own interlock refuses (the safety side says homed)
  request();
  ASSERT_TRUE(run_until_phase(Phase::fault, 10.0));
  EXPECT_EQ(st().fault, FaultKind::pa10_refused);
  EXPECT_NE(st().fault_reason.find("iiwa_not_home"), std::string::npos) << st().fault_reason;
}

TEST_F(ResetTest, Pa10StateStopsDuringARequest) {
  request();
  ASSERT_TRUE(run_until_phase(Phase::picking, 5.0));
  plant_->pa10_publishing = false;
  ASSERT_TRUE(run_until_phase(Phase::fault, 1.0));
  EXPECT_EQ(st().fault, FaultKind::pa10_stale);
}

// ---- PA10 faults ----

TEST_F(ResetTest, Pa10FaultPhaseFaultsAndAClearClearsThePa10AndRestartsTheRequest) {
  request();
  ASSERT_TRUE(run_until([&] { return plant_->arm.state().phase == pa10::Phase::kPicking; }, 10.0));
  plant_->arm_sees_home = false;  // the PA10 sees the iiwa leave: it aborts and latches its fault
  ASSERT_TRUE(run_until_phase(Phase::fault, 10.0));
  EXPECT_EQ(st().fault, FaultKind::pa10_fault);
  EXPECT_NE(st().fault_reason.find("iiwa_left_home"), std::string::npos) << st().fault_reason;
  EXPECT_EQ(plant_->arm.state().phase, pa10::Phase::kFault);
  plant_->arm_sees_home = true;
  seq_->operator_command();
  step();
  EXPECT_EQ(sent_.back().kind, Pa10CommandKind::clear_fault);
  EXPECT_EQ(st().phase, Phase::homing_robot);
  EXPECT_EQ(st().attempts, 0u);
  ASSERT_TRUE(run_until_phase(Phase::done, 20.0)) << st().fault_reason;
  EXPECT_EQ(st().attempts, 1u);
  EXPECT_DOUBLE_EQ(plant_->puck_x, -0.5);
}

TEST_F(ResetTest, ThePa10GoingBackHoldingThePuckFaults) {
  request();
  ASSERT_TRUE(run_until_phase(Phase::placing, 10.0));
  pa10::Command abort;
  abort.type = pa10::Command::Type::kAbort;
  plant_->arm.command(abort, plant_->now, plant_->env());  // someone else aborts it
  step();
  EXPECT_EQ(st().fault, FaultKind::dropped_puck);
}

// ---- retries ----

TEST_F(ResetTest, AFailedPickIsRetried) {
  plant_->move_at_pick = {0.05};  // the puck is 5 cm away when the first pick comes: not found
  request();
  ASSERT_TRUE(run_until_phase(Phase::done, 40.0)) << st().fault_reason;
  EXPECT_EQ(st().attempts, 2u);
  EXPECT_EQ(st().counters.retries, 1u);
  EXPECT_EQ(count(Pa10CommandKind::pick_and_place), 2);
  EXPECT_DOUBLE_EQ(sent_[1].pick_x, -0.25);  // the second pick where the puck is now
  const std::vector<Phase> expected{Phase::homing_robot, Phase::waiting_puck_rest, Phase::picking,
                                    Phase::retracting,   Phase::waiting_puck_rest, Phase::picking,
                                    Phase::placing,      Phase::retracting,        Phase::verifying,
                                    Phase::done};
  EXPECT_EQ(phases_, expected);
}

TEST_F(ResetTest, FailedPicksBeyondTheBudgetFault) {
  pa10::Pa10Config p;
  p.pick_failure_probability = 1.0;
  make({}, p);
  request();
  ASSERT_TRUE(run_until_phase(Phase::fault, 60.0));
  EXPECT_EQ(st().fault, FaultKind::pick_failed);
  EXPECT_EQ(st().attempts, 3u);
  EXPECT_EQ(st().counters.retries, 2u);
  EXPECT_EQ(count(Pa10CommandKind::pick_and_place), 3);
  EXPECT_NE(st().fault_reason.find("3 times (pick_failed)"), std::string::npos) << st().fault_reason;
  EXPECT_FALSE(plant_->arm.state().in_table_workspace);
}

TEST_F(ResetTest, APuckThatSlidAfterPlacingIsPickedAgain) {
  plant_->slide_after_place = {0.04};
  request();
  ASSERT_TRUE(run_until_phase(Phase::done, 40.0)) << st().fault_reason;
  EXPECT_EQ(st().attempts, 2u);
  EXPECT_EQ(st().counters.retries, 1u);
  EXPECT_DOUBLE_EQ(sent_[1].pick_x, -0.46);
  EXPECT_DOUBLE_EQ(plant_->puck_x, -0.5);
}

TEST_F(ResetTest, APuckThatSlidesTheSameWayIsPlacedUpstreamOfTheTarget) {
  // Each release at the target ends 4 cm on: after two, the sequencer releases 4 cm before it.
  plant_->slide_after_place = {0.04, 0.04, 0.04};
  request();
  ASSERT_TRUE(run_until_phase(Phase::done, 60.0)) << st().fault_reason;
  EXPECT_FALSE(st().off_target);
  EXPECT_EQ(st().attempts, 3u);
  ASSERT_EQ(sent_.size(), 3u);
  EXPECT_DOUBLE_EQ(sent_[1].place_x, -0.5);
  EXPECT_NEAR(sent_[2].place_x, -0.54, 1e-9);
  EXPECT_NEAR(plant_->puck_x, -0.5, 1e-9);
}

TEST_F(ResetTest, APuckThatKeepsSlidingStartsWhereItIsAfterTheBudget) {
  // The table will not hold it at the target: after the last attempt the episode starts where
  // the puck is (off target, recorded), without a person.
  plant_->slide_after_place = {0.04, -0.04, 0.04};
  request();
  ASSERT_TRUE(run_until_phase(Phase::done, 60.0)) << st().fault_reason;
  EXPECT_TRUE(st().off_target);
  EXPECT_EQ(st().attempts, 3u);
  EXPECT_EQ(st().counters.off_target, 1u);
  EXPECT_EQ(st().request_faults, 0u);
  EXPECT_NEAR(st().puck_x, -0.46, 1e-9);
  EXPECT_GT(st().elapsed_s, 3 * 5.0);
  // The next request starts on target again.
  request(-0.5, -0.1, 0.01, 2);
  plant_->slide_after_place.clear();
  plant_->places = 0;
  ASSERT_TRUE(run_until_phase(Phase::done, 30.0)) << st().fault_reason;
  EXPECT_FALSE(st().off_target);
}

TEST_F(ResetTest, APuckThatKeepsSlidingFaultsAfterTheBudgetWithoutOffTargetStarts) {
  ResetConfig c;
  c.accept_off_target = false;
  make(c);
  plant_->slide_after_place = {0.04, -0.04, 0.04};
  request();
  ASSERT_TRUE(run_until_phase(Phase::fault, 60.0));
  EXPECT_EQ(st().fault, FaultKind::puck_slid);
  EXPECT_EQ(st().attempts, 3u);
  EXPECT_EQ(st().request_faults, 1u);
  ASSERT_EQ(plant_->slide_after_place.size(), 3u);
  EXPECT_NE(st().fault_reason.find("40.0 mm"), std::string::npos) << st().fault_reason;
}

TEST_F(ResetTest, APuckStillInTheGripperAfterARestartIsPlacedFromIt) {
  request();
  ASSERT_TRUE(run_until_phase(Phase::placing, 30.0)) << st().fault_reason;
  ASSERT_TRUE(plant_->held);
  // This service is killed while the PA10 carries the puck; the PA10 is sent back holding it ...
  Pa10Order retract;
  retract.kind = Pa10CommandKind::retract;
  retract.command_id = 999;
  plant_->apply(retract);
  for (int i = 0; i < 100000 && (plant_->arm.state().phase != pa10::Phase::kIdle || plant_->arm.state().in_table_workspace); ++i)
    plant_->step();
  ASSERT_TRUE(plant_->held) << "idle outside, the puck in the gripper";
  // ... and the service restarts with a new request.
  seq_ = std::make_unique<ResetSequencer>(cfg_, 500);
  sent_.clear();
  request(-0.45, -0.15, 0.01, 2);
  ASSERT_TRUE(run_until_phase(Phase::done, 40.0)) << st().fault_reason;
  EXPECT_FALSE(plant_->held);
  EXPECT_NEAR(plant_->puck_x, -0.45, 1e-9);
  EXPECT_NEAR(plant_->puck_y, -0.15, 1e-9);
  EXPECT_EQ(count(Pa10CommandKind::pick_and_place), 1);
  EXPECT_EQ(st().attempts, 1u);
}

TEST_F(ResetTest, ADriftingPlacedPuckIsInPlaceOnlyBelowTheVerifySpeed) {
  // The real-world table's air flow: the placed puck keeps moving at 4 cm/s (the last attempt).
  ResetConfig one;
  one.max_attempts = 1;
  make(one);
  request();
  ASSERT_TRUE(run_until_phase(Phase::verifying, 30.0)) << st().fault_reason;
  plant_->puck_vx = 0.04;
  ASSERT_TRUE(run_until_phase(Phase::fault, 10.0));
  EXPECT_EQ(st().fault, FaultKind::verify_timeout) << "never at rest with the default (rest_speed_m_s)";
  ResetConfig c = one;
  c.verify_speed_m_s = 0.06;
  make(c);
  request();
  ASSERT_TRUE(run_until_phase(Phase::verifying, 30.0)) << st().fault_reason;
  plant_->puck_vx = 0.04;
  ASSERT_TRUE(run_until_phase(Phase::done, 10.0)) << st().fault_reason;
  EXPECT_EQ(st().attempts, 1u);
  make(c);
  request();
  ASSERT_TRUE(run_until_phase(Phase::verifying, 30.0)) << st().fault_reason;
  plant_->puck_vx = 0.08;
  ASSERT_TRUE(run_until_phase(Phase::fault, 10.0));
  EXPECT_EQ(st().fault, FaultKind::verify_timeout) << "faster than verify_speed_m_s";
}

// ---- a puck that never quite stops ----

TEST_F(ResetTest, ASlowlyMovingPuckIsPickedWhereItWillBe) {
  // 2.5 cm/s, steady: never "at rest" (2 cm/s), picked at its predicted place after 3.3 s.
  plant_->integrate = true;
  plant_->puck_x = -0.3;
  plant_->puck_y = -0.2;
  plant_->puck_vx = 0.025;
  request(-0.5, -0.1, 0.01, 1);
  ASSERT_TRUE(run_until_phase(Phase::done, 20.0)) << st().fault_reason;
  EXPECT_EQ(st().attempts, 1u);
  ASSERT_EQ(sent_.size(), 1u);
  EXPECT_GT(sent_[0].pick_x, -0.3 + 0.025 * 3.3);  // ahead of where it was asked for
  EXPECT_EQ(plant_->arm.state().sequences_failed, 0u);
  EXPECT_NEAR(plant_->puck_x, -0.5, 1e-9);
  // Without the prediction (pick_speed_m_s 0) it is never picked: a rest timeout.
  ResetConfig c;
  c.pick_speed_m_s = 0.0;
  make(c);
  plant_->integrate = true;
  plant_->puck_x = -0.6;
  plant_->puck_y = -0.2;
  plant_->puck_vx = 0.025;
  request(-0.5, -0.1, 0.01, 1);
  ASSERT_TRUE(run_until_phase(Phase::fault, 20.0));
  EXPECT_EQ(st().fault, FaultKind::puck_rest_timeout);
}

TEST_F(ResetTest, AMissedPickOfAMovingPuckIsRetriedWhereItStopped) {
  // The prediction misses (the puck stops at once, 8 cm short of the pick): the next pick, more
  // carefully, where it rests.
  plant_->integrate = true;
  plant_->puck_x = -0.3;
  plant_->puck_y = -0.2;
  plant_->puck_vx = 0.025;
  bool stopped = false;
  double stop_x = 0.0;
  request(-0.5, -0.1, 0.01, 1);
  ASSERT_TRUE(run_until(
      [&] {
        if (!stopped && st().phase == Phase::picking) {
          plant_->puck_vx = 0.0;  // it stops at once: the pick goes 8 cm ahead of it
          stopped = true;
          stop_x = plant_->puck_x;
        }
        return st().phase == Phase::done || st().phase == Phase::fault;
      },
      40.0));
  EXPECT_EQ(st().phase, Phase::done) << st().fault_reason;
  EXPECT_EQ(st().attempts, 2u);
  ASSERT_EQ(sent_.size(), 2u);
  EXPECT_GT(sent_[0].pick_x - stop_x, 0.07);
  EXPECT_DOUBLE_EQ(sent_[1].pick_x, stop_x);  // the second where it rests
  EXPECT_EQ(plant_->arm.state().sequences_failed, 1u);
}

TEST_F(ResetTest, AfterAMissedPickOnlyAPuckAtRestIsPicked) {
  // Steady at 2 cm/s towards the +y rim, pickable where its line leads; the first pick misses
  // (the puck knocked 5 cm aside as it arrives). The second waits until it rests against the rim.
  plant_->integrate = true;
  plant_->puck_x = -0.3;
  plant_->puck_y = 0.2;
  plant_->puck_vy = 0.02;
  plant_->move_at_pick = {0.05};
  request(-0.5, -0.1, 0.01, 1);
  ASSERT_TRUE(run_until_phase(Phase::done, 40.0)) << st().fault_reason;
  EXPECT_EQ(st().attempts, 2u);
  ASSERT_EQ(sent_.size(), 2u);
  EXPECT_LT(sent_[0].pick_y, 0.45) << "the first where its line leads";
  EXPECT_NEAR(sent_[1].pick_y, 0.487, 1e-3) << "the second where it rests, against the rim";
  EXPECT_EQ(plant_->arm.state().sequences_failed, 1u);
  EXPECT_EQ(st().counters.best_effort_picks, 0u);
}

TEST_F(ResetTest, WhereTheTableDriftsThePuckItIsPlacedUpstreamAndStartsOnTarget) {
  // The +y half pushes a free puck at 2 cm/s^2: released at the target, it is ~6 cm on when the
  // PA10 is out. The sequencer files that displacement and releases the next puck upstream.
  ResetConfig c;
  c.verify_speed_m_s = 0.1;
  c.drift_map.min_placements = 1;
  make(c);
  plant_->integrate = true;
  plant_->drift_ay = 0.02;
  plant_->puck_x = -0.3;
  plant_->puck_y = 0.487;  // it lies against the rim, where the drift left it
  request(-0.45, 0.15, 0.03, 1);
  ASSERT_TRUE(run_until_phase(Phase::done, 90.0)) << st().fault_reason;
  EXPECT_DOUBLE_EQ(sent_[0].place_y, 0.15);
  double px = 0.0, py = 0.0;
  seq_->place_point(-0.45, 0.15, px, py);
  EXPECT_NEAR(px, -0.45, 1e-6);
  EXPECT_GT(0.15 - py, 0.04);
  EXPECT_LT(0.15 - py, 0.09);
  // The next request for that place: on target at the first attempt, the puck moving there.
  plant_->puck_x = -0.3;
  plant_->puck_y = 0.487;
  plant_->puck_vx = plant_->puck_vy = 0.0;
  sent_.clear();
  request(-0.45, 0.15, 0.03, 2);
  ASSERT_TRUE(run_until_phase(Phase::done, 30.0)) << st().fault_reason;
  EXPECT_FALSE(st().off_target);
  EXPECT_EQ(st().attempts, 1u);
  ASSERT_EQ(sent_.size(), 1u);
  EXPECT_LT(sent_[0].place_y, 0.15 - 0.04);
  EXPECT_LT(std::hypot(plant_->puck_x + 0.45, plant_->puck_y - 0.15), 0.03);
  // Without the compensation every attempt misses: the episode starts off target.
  ResetConfig off = c;
  off.drift_compensation = false;
  make(off);
  plant_->integrate = true;
  plant_->drift_ay = 0.02;
  plant_->puck_x = -0.3;
  plant_->puck_y = 0.487;
  request(-0.45, 0.15, 0.03, 1);
  ASSERT_TRUE(run_until_phase(Phase::done, 90.0)) << st().fault_reason;
  EXPECT_TRUE(st().off_target);
  EXPECT_EQ(st().attempts, 3u);
}

TEST_F(ResetTest, APuckThatIsNeverSteadyButSlowGetsABestEffortPickAtTheRestTimeout) {
  // It jitters 6 mm back and forth at 1 cm/s: never steady, always slow and in reach.
  plant_->integrate = true;
  plant_->puck_x = -0.3;
  plant_->bounce_lo = -0.303;
  plant_->bounce_hi = -0.297;
  plant_->puck_vx = 0.01;
  request(-0.5, -0.1, 0.01, 1);
  ASSERT_TRUE(run_until_phase(Phase::picking, cfg_.puck_rest_timeout_s + 2.0)) << st().fault_reason;
  EXPECT_EQ(st().counters.best_effort_picks, 1u);
  EXPECT_NEAR(sent_[0].pick_x, -0.3, 0.02);
  ASSERT_TRUE(run_until_phase(Phase::done, 20.0)) << st().fault_reason;
  EXPECT_EQ(st().counters.faults, 0u);
}

TEST(DriftMapTest, MeasuresAConstantDriftAndDropsBounces) {
  DriftMap map;
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0.0, 0.001);
  // 3 s of a puck accelerating at (0.004, 0.025) from rest near (-0.45, 0.15), 120 Hz, 1 mm noise.
  auto track = [&](double x0, double y0, double ax, double ay, double seconds) {
    const std::int64_t t0 = static_cast<std::int64_t>(map.windows_fitted() + map.windows_dropped() + 1) * 100 * 1000000000LL;
    for (double t = 0.0; t < seconds; t += 1.0 / 120.0)
      map.add(t0 + static_cast<std::int64_t>(t * 1e9), x0 + 0.5 * ax * t * t + noise(rng), y0 + 0.5 * ay * t * t + noise(rng));
    map.break_track();
  };
  double ax = 0.0, ay = 0.0;
  EXPECT_FALSE(map.acceleration(-0.45, 0.15, ax, ay));
  for (int k = 0; k < 3; ++k) track(-0.45, 0.12, 0.004, 0.025, 1.05);
  ASSERT_TRUE(map.acceleration(-0.45, 0.15, ax, ay)) << map.fits(-0.45, 0.15);
  EXPECT_NEAR(ax, 0.004, 0.002);
  EXPECT_NEAR(ay, 0.025, 0.002);
  EXPECT_EQ(map.windows_fitted(), 3u);
  EXPECT_FALSE(map.acceleration(0.45, -0.35, ax, ay)) << "a cell never seen";
  // A bounce inside a window (the velocity reverses) fits no parabola: dropped.
  const std::uint64_t dropped = map.windows_dropped();
  const std::int64_t t0 = 1000 * 1000000000LL;
  for (double t = 0.0; t < 1.05; t += 1.0 / 120.0) {
    const double y = t < 0.5 ? 0.2 + 0.3 * t : 0.35 - 0.2 * (t - 0.5);
    map.add(t0 + static_cast<std::int64_t>(t * 1e9), 0.3, y);
  }
  EXPECT_EQ(map.windows_dropped(), dropped + 1);
  EXPECT_EQ(map.fits(0.3, 0.3), 0);
  // A gap longer than max_gap_s restarts the window; outside the grid: nothing.
  EXPECT_FALSE(map.acceleration(2.0, 0.0, ax, ay));
  EXPECT_THROW(DriftMap(DriftMapConfig{0.0}), std::invalid_argument);
}

// What the map learned survives a restart: to_text() into a fresh map gives the same accelerations,
// placement offsets and counts in every cell; anything else is refused with its reason and leaves
// the map as it was.
TEST(DriftMapTest, WhatItLearnedRoundTripsThroughTextAndBadTextIsRefused) {
  DriftMap map;
  std::mt19937 rng(9);
  std::uniform_real_distribution<double> ux(-0.9, 0.9), uy(-0.48, 0.48), ud(-0.05, 0.05);
  for (int k = 0; k < 300; ++k) {
    const double x = ux(rng), y = uy(rng);
    map.add_placement(x, y, x + ud(rng), y + ud(rng));
  }
  // Accelerations in one cell, from three free tracks.
  for (int k = 0; k < 3; ++k) {
    const std::int64_t t0 = (k + 1) * 100LL * 1000000000LL;
    for (double t = 0.0; t < 1.05; t += 1.0 / 120.0)
      map.add(t0 + static_cast<std::int64_t>(t * 1e9), -0.45 + 0.002 * t * t, 0.12 + 0.0125 * t * t);
    map.break_track();
  }
  const std::uint64_t revision = map.revision();
  EXPECT_EQ(revision, 303u);
  const std::string text = map.to_text();
  DriftMap restored;
  std::string why;
  ASSERT_TRUE(restored.from_text(text, why)) << why;
  EXPECT_EQ(restored.to_text(), text);
  int cells = 0;
  for (double x = -0.95; x < 0.96; x += 0.1)
    for (double y = -0.5; y < 0.51; y += 0.1) {
      double a = 0, b = 0, c = 0, d = 0;
      ASSERT_EQ(restored.placement_offset(x, y, a, b), map.placement_offset(x, y, c, d));
      EXPECT_EQ(a, c);
      EXPECT_EQ(b, d);
      EXPECT_EQ(restored.placements(x, y), map.placements(x, y));
      ASSERT_EQ(restored.acceleration(x, y, a, b), map.acceleration(x, y, c, d));
      EXPECT_EQ(a, c);
      EXPECT_EQ(b, d);
      if (map.placements(x, y) > 0) ++cells;
    }
  EXPECT_GT(cells, 50);
  double ax = 0, ay = 0;
  ASSERT_TRUE(restored.acceleration(-0.45, 0.15, ax, ay));
  EXPECT_NEAR(ay, 0.025, 1e-3);

  // Refused, the map unchanged: another grid, another file, a malformed or out-of-range cell.
  const std::string before = restored.to_text();
  std::string bad_grid = text;
  bad_grid.replace(bad_grid.find("cell_m 0.1"), 10, "cell_m 0.2");
  DriftMapConfig coarse;
  coarse.cell_m = 0.2;
  const std::vector<std::string> bad = {
      "", "something else\n", bad_grid, DriftMap(coarse).to_text(),
      text + "cell 12 0.1 0.1 3 0.01\n",                 // a field missing
      text + "cell 99999 0.1 0.1 3 0.01 0.01 2\n",       // outside the grid
      text + "cell 12 nan 0.1 3 0.01 0.01 2\n",          // not finite
      text + "cell 12 0.1 0.1 -3 0.01 0.01 2\n",         // a negative count
      text + "cell 12 20 0.1 3 0.01 0.01 2\n",           // 20 m/s^2
      text + "cell 12 0.1 0.1 3 2.5 0.01 2\n",           // an offset of 2.5 m
      text + "cell 12 0.1 0.1 3 0.01 0.01 2 extra\n",    // trailing text
      text + "cellar 12 0.1 0.1 3 0.01 0.01 2\n"};
  for (const std::string& t : bad) {
    why.clear();
    EXPECT_FALSE(restored.from_text(t, why)) << t.substr(0, 60);
    EXPECT_FALSE(why.empty());
    EXPECT_EQ(restored.to_text(), before);
  }
}

// ---- the unreachable puck and the operator ----

TEST_F(ResetTest, SimulatorOperatorPutsAnUnseenPuckBack) {
  plant_->visible = false;  // off the table, or in a goal the table did not return it from
  request();
  // Not before unseen_confirm_s: the table's goal return may still bring it back.
  run_until([&] { return st().waiting_for_operator; }, cfg_.unseen_confirm_s - 0.5);
  EXPECT_FALSE(st().waiting_for_operator);
  ASSERT_TRUE(run_until([&] { return st().waiting_for_operator; }, 2.0));
  EXPECT_EQ(st().phase, Phase::waiting_puck_rest);
  EXPECT_NE(st().operator_reason.find("not seen"), std::string::npos) << st().operator_reason;
  EXPECT_EQ(st().counters.operator_calls, 1u);
  run_until([] { return false; }, 10.0);
  EXPECT_TRUE(st().waiting_for_operator);
  EXPECT_TRUE(sent_.empty());
  // The operator puts it back.
  plant_->puck_x = -0.2;
  plant_->puck_y = 0.0;
  plant_->visible = true;
  ASSERT_TRUE(run_until_phase(Phase::done, 20.0)) << st().fault_reason;
  EXPECT_FALSE(st().waiting_for_operator);
  EXPECT_DOUBLE_EQ(sent_[0].pick_x, -0.2);
}

TEST_F(ResetTest, AScoredPuckTheTableReturnsNeedsNoOperator) {
  // In the opponent's goal: unseen for the goal return's 2 s, then at rest at its return place.
  plant_->visible = false;
  request();
  run_until([] { return false; }, 2.0);
  plant_->puck_x = 0.75;
  plant_->puck_y = -0.25;
  plant_->visible = true;
  ASSERT_TRUE(run_until_phase(Phase::done, 30.0)) << st().fault_reason;
  EXPECT_EQ(st().counters.operator_calls, 0u);
  EXPECT_EQ(st().request_operator_calls, 0u);
  ASSERT_FALSE(sent_.empty());
  EXPECT_DOUBLE_EQ(sent_[0].pick_x, 0.75);
  EXPECT_DOUBLE_EQ(sent_[0].pick_y, -0.25);
}

TEST_F(ResetTest, APuckAgainstASideRimIsPicked) {
  // Beyond the place region (|y| <= 0.45), inside the pick region: where the air flow leaves it.
  plant_->puck_x = 0.1;
  plant_->puck_y = 0.487;
  request();
  ASSERT_TRUE(run_until_phase(Phase::done, 20.0)) << st().fault_reason;
  EXPECT_EQ(st().counters.operator_calls, 0u);
  EXPECT_DOUBLE_EQ(sent_[0].pick_y, 0.487);
}

TEST_F(ResetTest, APuckOutsideTheReachCallsTheOperator) {
  plant_->puck_x = 0.97;
  plant_->puck_y = 0.05;  // in the far goal's mouth, beyond the PA10's pick region
  request();
  ASSERT_TRUE(run_until([&] { return st().waiting_for_operator; }, 2.0));
  EXPECT_NE(st().operator_reason.find("outside the PA10's reach"), std::string::npos) << st().operator_reason;
  plant_->puck_x = 0.3;
  ASSERT_TRUE(run_until_phase(Phase::done, 20.0)) << st().fault_reason;
}

TEST_F(ResetTest, ABriefVisionDropoutDoesNotCallTheOperator) {
  plant_->puck_vx = 0.1;
  request();
  ASSERT_TRUE(run_until_phase(Phase::waiting_puck_rest, 1.0));
  plant_->visible = false;
  run_until([] { return false; }, 0.3);
  plant_->visible = true;
  plant_->puck_vx = 0.0;
  ASSERT_TRUE(run_until_phase(Phase::done, 20.0));
  EXPECT_EQ(st().counters.operator_calls, 0u);
}

TEST_F(ResetTest, OperatorTimeout) {
  plant_->visible = false;
  request();
  ASSERT_TRUE(run_until_phase(Phase::fault, 40.0));
  EXPECT_EQ(st().fault, FaultKind::operator_timeout);
  EXPECT_FALSE(st().waiting_for_operator);
  EXPECT_NEAR(static_cast<double>(plant_->now) * 1e-9, cfg_.unseen_confirm_s + cfg_.operator_timeout_s, 0.05);
}

TEST_F(ResetTest, ManualOperatorModeWaitsForTheOperatorsCommand) {
  ResetConfig c;
  c.operator_mode = "manual";
  make(c);
  plant_->visible = false;
  request();
  ASSERT_TRUE(run_until([&] { return st().waiting_for_operator; }, cfg_.unseen_confirm_s + 2.0));
  plant_->puck_x = -0.2;
  plant_->visible = true;
  run_until([] { return false; }, 60.0);  // no timeout, no progress without the command
  EXPECT_EQ(st().phase, Phase::waiting_puck_rest);
  EXPECT_TRUE(st().waiting_for_operator);
  seq_->operator_command();
  ASSERT_TRUE(run_until_phase(Phase::done, 20.0)) << st().fault_reason;
}

TEST_F(ResetTest, ManualOperatorConfirmingWithThePuckStillGoneWaitsAgain) {
  ResetConfig c;
  c.operator_mode = "manual";
  make(c);
  plant_->visible = false;
  request();
  ASSERT_TRUE(run_until([&] { return st().waiting_for_operator; }, cfg_.unseen_confirm_s + 2.0));
  seq_->operator_command();
  step();
  EXPECT_FALSE(st().waiting_for_operator);
  ASSERT_TRUE(run_until([&] { return st().waiting_for_operator; }, cfg_.unseen_confirm_s + 2.0));
  EXPECT_EQ(st().counters.operator_calls, 2u);
}

TEST_F(ResetTest, APuckGoneAfterPlacingGoesBackToWaitingForTheOperator) {
  request();
  ASSERT_TRUE(run_until_phase(Phase::verifying, 20.0));
  plant_->visible = false;
  ASSERT_TRUE(run_until([&] { return st().waiting_for_operator; }, cfg_.unreachable_confirm_s + cfg_.unseen_confirm_s + 2.0));
  EXPECT_EQ(st().phase, Phase::waiting_puck_rest);
  plant_->visible = true;
  ASSERT_TRUE(run_until_phase(Phase::done, 5.0));  // it is at the target: verified without a pick
  EXPECT_EQ(count(Pa10CommandKind::pick_and_place), 1);
}

// ---- the latched fault ----

TEST_F(ResetTest, AFaultStaysLatchedUntilClearedAndTheClearRestartsTheRequest) {
  plant_->homed = false;
  request(-0.5, -0.1, 0.01, 9);
  ASSERT_TRUE(run_until_phase(Phase::fault, 31.0));
  plant_->homed = true;
  run_until([] { return false; }, 10.0);
  EXPECT_EQ(st().phase, Phase::fault);  // latched
  EXPECT_FALSE(st().fault_reason.empty());
  seq_->operator_command();
  step();
  EXPECT_EQ(st().fault, FaultKind::none);
  EXPECT_TRUE(st().fault_reason.empty());
  ASSERT_TRUE(run_until_phase(Phase::done, 20.0)) << st().fault_reason;
  EXPECT_EQ(st().request_id, 9u);
  EXPECT_EQ(st().counters.faults, 1u);
}

TEST_F(ResetTest, AnExternalFaultLatchesAndRetractsThePa10) {
  request();
  ASSERT_TRUE(run_until([&] { return plant_->arm.state().phase == pa10::Phase::kPicking; }, 10.0));
  seq_->latch_fault("inputs stopped");
  step();
  EXPECT_EQ(st().fault, FaultKind::external);
  EXPECT_NE(st().fault_reason.find("inputs stopped"), std::string::npos);
  EXPECT_EQ(sent_.back().kind, Pa10CommandKind::retract);
  seq_->operator_command();  // no clear needed from the PA10 (not in its fault phase)
  step();
  EXPECT_EQ(count(Pa10CommandKind::clear_fault), 0);
  EXPECT_EQ(st().phase, Phase::homing_robot);
  ASSERT_TRUE(run_until_phase(Phase::done, 30.0)) << st().fault_reason;
}

TEST_F(ResetTest, AnOperatorCommandWithNothingToDoDoesNothing) {
  seq_->operator_command();
  step();
  EXPECT_EQ(st().phase, Phase::idle);
  EXPECT_TRUE(sent_.empty());
}

// ---- config ----

TEST(ResetConfigTest, LoadsAndRejectsWithTheKey) {
  const auto c = config::load_config_string<ResetConfig>("pick_timeout_s: 4.5\nmax_attempts: 5\noperator_mode: manual\n",
                                                         "reset.yaml");
  EXPECT_DOUBLE_EQ(c.pick_timeout_s, 4.5);
  EXPECT_EQ(c.max_attempts, 5);
  EXPECT_EQ(c.operator_mode, "manual");
  try {
    config::load_config_string<ResetConfig>("operator_mode: robot\n", "reset.yaml");
    FAIL();
  } catch (const config::ConfigError& e) {
    EXPECT_EQ(e.key(), "operator_mode");
    EXPECT_EQ(e.file(), "reset.yaml");
  }
  EXPECT_THROW(config::load_config_string<ResetConfig>("max_attempts: 0\n", "reset.yaml"), config::ConfigError);
  EXPECT_THROW(config::load_config_string<ResetConfig>("pick_timeout: 3\n", "reset.yaml"), config::ConfigError);
  ResetConfig bad;
  bad.verify_timeout_s = 0.0;
  EXPECT_THROW(ResetSequencer s(bad), std::invalid_argument);
}

}  // namespace
}  // namespace airhockey::reset_sequencer
