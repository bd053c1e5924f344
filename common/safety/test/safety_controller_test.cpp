// The safety controller without DDS and without a plant: the action filter, every guard with its
// behaviour and counter, the modes, and the output bounds over many random and garbage inputs.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <limits>
#include <random>
#include <utility>

#include "safety/safety_controller.hpp"

namespace airhockey::safety {
namespace {

constexpr std::int64_t kMs = 1000000;
const double kNan = std::numeric_limits<double>::quiet_NaN();
const double kInf = std::numeric_limits<double>::infinity();

std::uint64_t guard(const SafetyController& s, Guard g) { return s.status().guards[static_cast<int>(g)]; }

void expect_bounded(const SafetyController& s, const Command& c) {
  if (!c.publish) return;
  for (int i = 0; i < kNumJoints; ++i) {
    const auto u = static_cast<std::size_t>(i);
    ASSERT_TRUE(std::isfinite(c.velocity[u]));
    ASSERT_LE(std::abs(c.velocity[u]), s.true_velocity_limit()[u] + 1e-12);
  }
}

// A fixture with the repository's configuration and a velocity-integrating "robot": q advances
// by the last command every millisecond.
class SafetyTest : public ::testing::Test {
 protected:
  void SetUp() override { make(default_config()); }
  void make(const SafetyConfig& c) {
    safety_ = std::make_unique<SafetyController>(c);
    q_ = safety_->home_position();
    t_ = 0;
    cmd_.fill(0.0);
  }
  /// One joint state at t_ + 1 ms (integrating the last command); returns its command.
  Command tick() {
    t_ += kMs;
    for (int i = 0; i < kNumJoints; ++i) q_[static_cast<std::size_t>(i)] += cmd_[static_cast<std::size_t>(i)] * 1e-3;
    JointStateInput js{t_, q_, cmd_};
    Command c = safety_->on_joint_state(js, t_);
    take(c);
    return c;
  }
  void ticks(int n) {
    for (int i = 0; i < n; ++i) tick();
  }
  void take(const Command& c) {
    expect_bounded(*safety_, c);
    if (c.publish) {
      cmd_ = c.velocity;
      ++commands_;
      last_ = c;
    }
  }
  Command act(std::uint64_t episode, std::uint32_t step, const std::vector<double>& a, std::int64_t stamp = -1) {
    ActionInput in{stamp < 0 ? t_ : stamp, episode, step, a.data(), a.size()};
    Command c = safety_->on_action(in, t_);
    take(c);
    return c;
  }
  void start(std::uint64_t id) {
    ticks(20);
    safety_->on_episode_control(EpisodeCommand::start, id);
  }

  std::unique_ptr<SafetyController> safety_;
  JointArray q_{}, cmd_{};
  std::int64_t t_ = 0;
  int commands_ = 0;
  Command last_;
};

TEST_F(SafetyTest, ActionLowPassFilterAndPlainMapping) {
  start(1);
  const std::vector<double> a1{0.5, -0.2, 0.1, 0.3, -0.4, 0.2, 0.1};
  const std::vector<double> a2{-0.3, 0.4, 0.0, -0.1, 0.2, -0.2, 0.3};
  Command c = act(1, 1, a1);
  EXPECT_TRUE(c.publish);
  EXPECT_EQ(c.fallback, Fallback::none);
  EXPECT_EQ(c.step, 1u);
  EXPECT_EQ(c.episode_id, 1u);
  for (int i = 0; i < 7; ++i) EXPECT_NEAR(safety_->filtered_action()[i], 0.3 * a1[static_cast<std::size_t>(i)], 1e-15);
  ticks(20);
  act(1, 2, a2);
  for (int i = 0; i < 7; ++i) {
    const auto u = static_cast<std::size_t>(i);
    EXPECT_NEAR(safety_->filtered_action()[i], 0.3 * a2[u] + 0.7 * 0.3 * a1[u], 1e-15);
  }
  // Far from every bound the smooth basis passes the action almost unchanged.
  for (int i = 0; i < 7; ++i) {
    const auto u = static_cast<std::size_t>(i);
    EXPECT_NEAR(last_.velocity[u], safety_->filtered_action()[i], 0.05) << i;
  }
  EXPECT_EQ(safety_->status().actions_accepted, 2u);
}

// An action decided on a world state whose control period is over when it comes (the newest
// joint state at or past the next boundary: that period ran on another command) is dropped and
// counted; the current period's own action is applied. Applying it for the current period left a
// lock-step loop a period behind for the rest of the episode.
TEST_F(SafetyTest, AnActionWhosePeriodIsOverIsDroppedAndTheCurrentOneApplies) {
  const std::vector<double> a{0.5, -0.2, 0.1, 0.3, -0.4, 0.2, 0.1};
  start(1);
  const std::int64_t first_tick = t_;
  ticks(20);  // the period of the first world state ran (on idle's hold before the START came)
  Command c = act(1, 1, a, first_tick);
  EXPECT_FALSE(c.publish) << "decided on a world state whose period is over";
  EXPECT_EQ(safety_->status().actions_expired, 1u);
  EXPECT_EQ(safety_->status().actions_accepted, 0u);
  c = act(1, 2, a, t_);
  ASSERT_TRUE(c.publish) << "the current period's own action";
  EXPECT_EQ(c.stamp_ns, t_);
  EXPECT_EQ(c.step, 2u);
  EXPECT_EQ(c.fallback, Fallback::none);
  // Within its period an action still applies, however late in it.
  ticks(19);
  c = act(1, 3, a, t_ - 19 * kMs + 1);
  EXPECT_TRUE(c.publish) << "19 ms into its period";
  EXPECT_EQ(safety_->status().actions_expired, 1u);
}

// A STOP that comes before the action on the newest control period (the coordinator decided on
// that world state before the learner's action arrived) sends idle's command with it, stamped for
// that period: a lock-step simulator waits for a command there and would otherwise run out its
// timeout. A STOP after the period's action sends nothing; idle's hold comes at the next boundary.
TEST_F(SafetyTest, StopBeforeThePeriodsActionSendsIdlesCommandAtOnce) {
  const std::vector<double> a{0.5, -0.2, 0.1, 0.3, -0.4, 0.2, 0.1};
  start(1);
  ASSERT_TRUE(act(1, 1, a).publish);
  const std::int64_t first = t_;
  const int after_action = commands_;
  ticks(20);  // the simulator ran the period and waits at the next boundary for its command
  ASSERT_EQ(t_, first + 20 * kMs);
  ASSERT_EQ(commands_, after_action) << "within the late guard's 30 ms: no command";
  Command c = safety_->on_episode_control(EpisodeCommand::stop, 1);
  take(c);
  ASSERT_TRUE(c.publish) << "the period at the STOP has no command yet";
  EXPECT_EQ(c.stamp_ns, t_);
  EXPECT_TRUE(c.fallback == Fallback::hold) << "idle holds (a braking hold is a hold)";
  EXPECT_EQ(safety_->status().stop_commands_at_once, 1u);
  EXPECT_EQ(safety_->status().mode, Mode::idle);
  // The learner's late action on that world state is another episode's now; idle keeps its grid.
  EXPECT_FALSE(act(1, 2, a).publish);
  for (int i = 0; i < 19; ++i) EXPECT_FALSE(tick().publish) << "no command before the next boundary";
  EXPECT_TRUE(tick().publish) << "idle's hold on the boundary";

  // The period's action first, then the STOP: nothing extra.
  safety_->on_episode_control(EpisodeCommand::start, 2);
  ticks(20);
  ASSERT_TRUE(act(2, 1, a).publish);
  ticks(20);
  ASSERT_TRUE(act(2, 2, a).publish);
  const int before = commands_;
  c = safety_->on_episode_control(EpisodeCommand::stop, 2);
  EXPECT_FALSE(c.publish) << "the period already has its command";
  EXPECT_EQ(safety_->status().stop_commands_at_once, 1u);
  ticks(20);
  EXPECT_EQ(commands_ - before, 1) << "idle's hold at the next boundary only";
}

// An action stamped after the newest joint state (the learner heard that joint state first, as
// in lock-step, where the simulator publishes a period's joint states at once) waits for it: its
// command is computed at the state the action was chosen for and carries that stamp. Without the
// joint state, the wall-clock check acts on the newest state after the joint-state age limit.
TEST_F(SafetyTest, ActionAheadOfTheJointStateWaitsForIt) {
  start(1);
  const std::vector<double> a{0.5, -0.2, 0.1, 0.3, -0.4, 0.2, 0.1};
  const std::int64_t ahead = t_ + 3 * kMs;
  Command c = act(1, 1, a, ahead);
  EXPECT_FALSE(c.publish) << "computed on a joint state older than the action's";
  EXPECT_EQ(safety_->status().actions_deferred, 1u);
  c = tick();
  EXPECT_FALSE(c.publish);
  c = tick();
  EXPECT_FALSE(c.publish);
  c = tick();  // the joint state at the action's stamp
  ASSERT_TRUE(c.publish);
  EXPECT_EQ(c.stamp_ns, ahead);
  EXPECT_EQ(c.step, 1u);
  EXPECT_EQ(c.fallback, Fallback::none);
  EXPECT_EQ(safety_->status().actions_accepted, 1u);
  for (int i = 0; i < 7; ++i) EXPECT_NEAR(safety_->filtered_action()[i], 0.3 * a[static_cast<std::size_t>(i)], 1e-15);
  EXPECT_EQ(guard(*safety_, Guard::late_action), 0u);

  // A newer action replaces a waiting one; a waiting action goes with the episode.
  ticks(17);
  act(1, 2, a, t_ + 2 * kMs);
  act(1, 3, a, t_ + 2 * kMs);
  ticks(2);
  EXPECT_EQ(last_.step, 3u);
  ticks(18);
  act(1, 4, a, t_ + 2 * kMs);
  safety_->on_episode_control(EpisodeCommand::stop, 1);
  const int before = commands_;
  ticks(2);
  EXPECT_EQ(last_.step, 3u) << "the stopped episode's waiting action was not computed";
  EXPECT_LE(commands_ - before, 1);

  // The joint state never comes: the wall-clock check computes the command on the newest state
  // once the action has waited longer than the joint-state age limit (10 ms).
  safety_->on_episode_control(EpisodeCommand::start, 2);
  ticks(20);
  const std::int64_t stamp = t_ + 5 * kMs;
  act(2, 1, a, stamp);
  EXPECT_FALSE(safety_->on_wall_clock(t_ + 5 * kMs).publish);
  const Command w = safety_->on_wall_clock(t_ + 11 * kMs);
  ASSERT_TRUE(w.publish);
  EXPECT_EQ(w.step, 1u);
  EXPECT_EQ(w.stamp_ns, stamp) << "stamped for the period it was decided for";
  expect_bounded(*safety_, w);
}

// The driver model (the action path's v_ref) is synchronised to the measured velocity at START;
// a bad sample there would make every braking command start from a velocity the arm does not
// have. The next action re-synchronises it when it disagrees with the measurement by more than
// three periods' reach, and counts it; the command is then within one period's reach of the
// measured velocity.
TEST_F(SafetyTest, DriverModelFollowsTheMeasuredVelocity) {
  ticks(20);
  JointArray fast{};
  fast[0] = 1.2;  // plausible, but the arm is at rest
  t_ += kMs;
  safety_->on_joint_state({t_, q_, fast}, t_);
  safety_->on_episode_control(EpisodeCommand::start, 1);
  EXPECT_DOUBLE_EQ(safety_->action_path().reference()[0], 1.2);
  tick();  // at rest again
  const std::vector<double> zero(7, 0.0);
  const Command c = act(1, 1, zero);
  ASSERT_TRUE(c.publish);
  EXPECT_EQ(safety_->status().reference_resyncs, 1u);
  const double reach = safety_->action_path().config().reference_step[0];
  EXPECT_LE(std::abs(c.velocity[0]), reach + 1e-12) << "the command brakes from the measured velocity, not 1.2 rad/s";
  // Consistent model and measurement: no further resync.
  ticks(20);
  act(1, 2, zero);
  EXPECT_EQ(safety_->status().reference_resyncs, 1u);
}

TEST_F(SafetyTest, IdleHoldsOncePerControlPeriod) {
  commands_ = 0;
  ticks(200);
  EXPECT_EQ(safety_->status().mode, Mode::idle);
  // 200 ms of joint states (1..200 ms): a hold at once, then one on every 20 ms boundary of the
  // joint clock (20, 40, ..., 200): the grid a lock-step simulator waits at.
  EXPECT_EQ(commands_, 11);
  EXPECT_EQ(last_.stamp_ns, 200 * kMs);
  EXPECT_EQ(last_.fallback, Fallback::hold);
  for (double v : last_.velocity) EXPECT_EQ(v, 0.0);
}

TEST_F(SafetyTest, LateActionFallsToZeroTangentAndIsCounted) {
  start(3);
  act(3, 1, {0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5});
  commands_ = 0;
  ticks(29);
  EXPECT_EQ(commands_, 0);
  EXPECT_EQ(guard(*safety_, Guard::late_action), 0u);
  tick();  // 30 ms after the last command: late
  EXPECT_EQ(commands_, 1);
  EXPECT_EQ(last_.fallback, Fallback::zero_tangent);
  EXPECT_EQ(guard(*safety_, Guard::late_action), 1u);
  // Away from the bounds, zero tangent = zero velocity (no drift, no contraction needed).
  for (double v : last_.velocity) EXPECT_NEAR(v, 0.0, 1e-9);
  ticks(40);  // one more per control period while late
  EXPECT_EQ(guard(*safety_, Guard::late_action), 3u);
  // A skipped step number that no late command covered counts as missing.
  act(3, 5, {0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1});
  EXPECT_EQ(guard(*safety_, Guard::late_action), 3u);  // steps 2-4: 3 late commands covered them
  act(3, 8, {0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1});
  EXPECT_EQ(guard(*safety_, Guard::late_action), 5u);  // steps 6, 7 missing
  EXPECT_EQ(last_.fallback, Fallback::none);
}

TEST_F(SafetyTest, MalformedActionsFallToZeroTangent) {
  start(4);
  act(4, 1, {0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5});
  ticks(20);
  Command c = act(4, 2, {0.1, 0.2, 0.3});  // wrong size
  EXPECT_TRUE(c.publish);
  EXPECT_EQ(c.fallback, Fallback::zero_tangent);
  c = act(4, 3, {0.1, kNan, 0.3, 0.0, 0.0, 0.0, 0.0});
  EXPECT_EQ(c.fallback, Fallback::zero_tangent);
  c = act(4, 4, {0.1, 0.0, kInf, 0.0, 0.0, 0.0, 0.0});
  EXPECT_EQ(c.fallback, Fallback::zero_tangent);
  c = act(4, 5, {0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 50.0});  // out of range
  EXPECT_EQ(c.fallback, Fallback::zero_tangent);
  EXPECT_EQ(guard(*safety_, Guard::malformed_action), 4u);
  // The filter restarts from zero after a dropped action.
  act(4, 6, {1.0, 0, 0, 0, 0, 0, 0});
  EXPECT_NEAR(safety_->filtered_action()[0], 0.3, 1e-15);
}

TEST_F(SafetyTest, UnknownEpisodeAndOutOfOrderAreIgnored) {
  std::vector<double> a(7, 0.2);
  commands_ = 0;
  ticks(1);
  Command c = act(9, 1, a);  // idle: no episode runs
  EXPECT_FALSE(c.publish);
  EXPECT_EQ(guard(*safety_, Guard::unknown_episode), 1u);
  start(10);
  c = act(11, 1, a);  // another episode's action
  EXPECT_FALSE(c.publish);
  EXPECT_EQ(guard(*safety_, Guard::unknown_episode), 2u);
  EXPECT_TRUE(act(10, 5, a).publish);
  EXPECT_FALSE(act(10, 5, a).publish);  // repeated
  EXPECT_FALSE(act(10, 3, a).publish);  // older
  EXPECT_EQ(guard(*safety_, Guard::out_of_order), 2u);
  EXPECT_EQ(safety_->status().step, 5u);
  // STOP of an episode that is not running is counted too.
  safety_->on_episode_control(EpisodeCommand::stop, 77);
  EXPECT_EQ(guard(*safety_, Guard::unknown_episode), 3u);
  EXPECT_EQ(safety_->status().mode, Mode::episode);
}

TEST_F(SafetyTest, StaleJointStateHolds) {
  start(5);
  act(5, 1, std::vector<double>(7, 0.5));
  ticks(20);
  // The learner acted on an observation 50 ms newer than our newest joint state.
  Command c = act(5, 2, std::vector<double>(7, 0.5), t_ + 50 * kMs);
  EXPECT_EQ(c.fallback, Fallback::hold);
  for (double v : c.velocity) EXPECT_EQ(v, 0.0);
  EXPECT_EQ(guard(*safety_, Guard::stale_joint_state), 1u);
  // A repeated joint state stamp is stale too (and ignored).
  JointStateInput js{t_, q_, cmd_};
  EXPECT_FALSE(safety_->on_joint_state(js, t_).publish);
  EXPECT_EQ(guard(*safety_, Guard::stale_joint_state), 2u);
  // Joint states that stop coming: hold once per period of the service's own clock.
  const std::int64_t wall0 = t_;
  int holds = 0;
  for (std::int64_t w = wall0; w < wall0 + 400 * kMs; w += kMs) {
    const Command h = safety_->on_wall_clock(w);
    expect_bounded(*safety_, h);
    if (h.publish) {
      ++holds;
      EXPECT_EQ(h.fallback, Fallback::hold);
    }
  }
  EXPECT_EQ(holds, 10);  // 200 ms of silence allowed, then one per 20 ms
  EXPECT_EQ(guard(*safety_, Guard::stale_joint_state), 12u);
}

TEST_F(SafetyTest, MalformedJointStatesAreIgnoredAndCounted) {
  ticks(5);
  JointArray bad = q_;
  bad[2] = kNan;
  EXPECT_FALSE(safety_->on_joint_state({t_ + kMs, bad, cmd_}, t_).publish);
  bad = q_;
  bad[1] = 4.0;  // beyond the hard limit by far
  EXPECT_FALSE(safety_->on_joint_state({t_ + kMs, bad, cmd_}, t_).publish);
  JointArray vel = cmd_;
  vel[6] = -kInf;
  EXPECT_FALSE(safety_->on_joint_state({t_ + kMs, q_, vel}, t_).publish);
  vel = cmd_;
  vel[0] = 1.6 * safety_->true_velocity_limit()[0];  // faster than the arm can move
  EXPECT_FALSE(safety_->on_joint_state({t_ + kMs, q_, vel}, t_).publish);
  EXPECT_EQ(guard(*safety_, Guard::malformed_joint_state), 4u);
  EXPECT_EQ(safety_->status().joint_states, 9u);
}

TEST_F(SafetyTest, ConstraintViolationContractsThenFaultStopsAndClears) {
  start(6);
  // Lift the mallet 5 mm above its band: a violation, below the fault threshold.
  JointArray q = safety_->home_position();
  kinematics::IiwaKinematics kin;
  kinematics::JointVector qv;
  for (int i = 0; i < 7; ++i) qv[i] = q[static_cast<std::size_t>(i)];
  Eigen::Vector3d p = kin.mallet_position(qv);
  p.z() += 0.025;
  kinematics::JointVector up;
  ASSERT_TRUE(kin.solve_mallet_ik(p, qv, up));
  for (int i = 0; i < 7; ++i) q_[static_cast<std::size_t>(i)] = up[i];
  tick();
  EXPECT_NEAR(safety_->status().max_constraint_current, 0.005, 1e-6);
  EXPECT_EQ(guard(*safety_, Guard::constraint_violation), 1u);
  EXPECT_EQ(safety_->status().violations_episode, 1u);
  Command c = act(6, 1, std::vector<double>(7, 0.5));
  EXPECT_EQ(c.fallback, Fallback::zero_tangent);
  // The contraction alone brings the mallet back into its band.
  for (int p2 = 0; p2 < 30; ++p2) {
    ticks(20);
    act(6, static_cast<std::uint32_t>(p2 + 2), std::vector<double>(7, 0.0));
  }
  EXPECT_LT(safety_->status().max_constraint_current, 1e-4);
  EXPECT_EQ(guard(*safety_, Guard::constraint_violation), 1u);  // one run, counted once
  EXPECT_EQ(safety_->status().mode, Mode::episode);

  // 3.5 cm above the band: beyond the fault threshold -> fault, controlled stop, latched.
  act(6, 40, std::vector<double>(7, 1.0));
  ticks(20);
  act(6, 41, std::vector<double>(7, 1.0));
  const JointArray moving = last_.velocity;
  p.z() += 0.03;
  ASSERT_TRUE(kin.solve_mallet_ik(p, qv, up));
  for (int i = 0; i < 7; ++i) q_[static_cast<std::size_t>(i)] = up[i];
  cmd_ = moving;
  tick();
  EXPECT_EQ(safety_->status().mode, Mode::fault);
  EXPECT_FALSE(safety_->status().fault_reason.empty());
  c = act(6, 42, std::vector<double>(7, 1.0));
  EXPECT_EQ(c.fallback, Fallback::stop);
  // Each stop command is closer to zero than the last, and reaches zero within stop_time_s.
  double prev = 1e9;
  for (int k = 0; k < 20; ++k) {
    ticks(20);
    double norm = 0;
    for (double v : last_.velocity) norm += std::abs(v);
    EXPECT_LE(norm, prev + 1e-12);
    prev = norm;
    EXPECT_EQ(last_.fallback, Fallback::stop);
  }
  EXPECT_EQ(prev, 0.0);
  safety_->on_episode_control(EpisodeCommand::start, 7);  // refused while faulted
  EXPECT_EQ(safety_->status().mode, Mode::fault);
  for (int i = 0; i < 7; ++i) q_[static_cast<std::size_t>(i)] = safety_->home_position()[static_cast<std::size_t>(i)];
  safety_->on_episode_control(EpisodeCommand::clear_fault, 0);
  EXPECT_EQ(safety_->status().mode, Mode::idle);
  tick();
  safety_->on_episode_control(EpisodeCommand::start, 7);
  EXPECT_EQ(safety_->status().mode, Mode::episode);
  EXPECT_EQ(safety_->status().violations_episode, 0u);
  EXPECT_GE(safety_->status().violations_total, 2u);
}

TEST_F(SafetyTest, RankDeficientJacobianFallsToZeroTangent) {
  // J_u = [J_q, A(mu)] keeps full row rank through its slack columns wherever alpha(mu) > 0, so
  // the air hockey set loses rank only numerically: pivots of the row-equilibrated J_u below
  // rank_threshold x the largest. With a threshold of 0.9 the home pose's J_u counts as
  // rank-deficient (the ATACOM status below confirms it), which exercises the guard.
  SafetyConfig c = default_config();
  c.nominal.constraints.atacom.rank_threshold = 0.9;
  make(c);
  start(8);
  const Command cmd = act(8, 1, std::vector<double>(7, 0.3));
  EXPECT_GE(guard(*safety_, Guard::rank_deficient), 1u);
  EXPECT_EQ(cmd.fallback, Fallback::zero_tangent);
  EXPECT_EQ(safety_->status().atacom_status, atacom::StepStatus::rank_deficient);
  // With the repository's threshold the same step is full rank and maps the action.
  make(default_config());
  start(9);
  EXPECT_EQ(act(9, 1, std::vector<double>(7, 0.3)).fallback, Fallback::none);
  EXPECT_EQ(guard(*safety_, Guard::rank_deficient), 0u);
}

TEST_F(SafetyTest, HomingThroughTheSafeController) {
  // From safe poses away from home (mallet elsewhere on the table) with an ideal velocity plant.
  const std::vector<std::array<double, 2>> targets{{0.9, 0.35}, {0.7, -0.38}, {1.3, 0.1}};
  kinematics::IiwaKinematics kin;
  for (const auto& xy : targets) {
    make(default_config());
    kinematics::JointVector seed, qv;
    for (int i = 0; i < 7; ++i) seed[i] = safety_->home_position()[static_cast<std::size_t>(i)];
    ASSERT_TRUE(kin.solve_mallet_ik(Eigen::Vector3d(xy[0], xy[1], 0.1645), seed, qv));
    for (int i = 0; i < 7; ++i) q_[static_cast<std::size_t>(i)] = qv[i];
    ticks(20);
    safety_->on_episode_control(EpisodeCommand::home, 0);
    EXPECT_EQ(safety_->status().mode, Mode::homing);
    int periods = 0;
    while (safety_->status().mode == Mode::homing && periods < 1000) {
      ticks(20);
      ++periods;
    }
    EXPECT_EQ(safety_->status().mode, Mode::idle) << periods << " " << safety_->status().fault_reason;
    for (int i = 0; i < 7; ++i)
      EXPECT_NEAR(q_[static_cast<std::size_t>(i)], safety_->home_position()[static_cast<std::size_t>(i)], 0.011);
    EXPECT_EQ(safety_->status().violations_episode, 0u);
    std::printf("homing from start took %d periods (%.2f s)\n", periods, periods * 0.02);
  }
}

// HOME names the next episode; its commands carry step 0, not the last episode's step, so that a
// reader of the commands (a plant's log, the campaign test) never takes them for that episode's
// actions.
TEST_F(SafetyTest, HomingCommandsCarryTheNextEpisodeAndNoStep) {
  make(default_config());
  start(4);
  for (std::uint32_t s = 1; s <= 5; ++s) {
    act(4, s, {0.1, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0});
    ticks(20);
  }
  EXPECT_EQ(last_.step, 5u);
  safety_->on_episode_control(EpisodeCommand::stop, 4);
  ticks(20);
  safety_->on_episode_control(EpisodeCommand::home, 5);
  const int before = commands_;
  ticks(60);
  ASSERT_GT(commands_, before);
  EXPECT_EQ(last_.episode_id, 5u);
  EXPECT_EQ(last_.step, 0u);
  EXPECT_EQ(safety_->status().step, 0u);
}

// Whatever arrives, every command is finite and within the true velocity limits.
TEST(SafetyFuzz, CommandsFiniteAndWithinLimitsForGarbageInput) {
  // With the acceleration-aware scaling off too: then the commands reach the final clamp.
  for (const auto& [scale, aware] : {std::pair{0.5, true}, std::pair{1.0, true}, std::pair{1.5, true},
                                     std::pair{1.0, false}, std::pair{1.5, false}}) {
    SafetyConfig cfg = default_config();
    cfg.nominal.velocity_limit_scale = scale;
    cfg.nominal.acceleration_aware = aware;
    SafetyController s(cfg);
    std::mt19937_64 rng(42);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    std::uniform_int_distribution<int> pick(0, 99);
    auto garbage = [&](double range) {
      const int k = pick(rng);
      if (k < 3) return kNan;
      if (k < 5) return (k == 3 ? 1 : -1) * kInf;
      if (k < 8) return u(rng) * 1e6;
      return u(rng) * range;
    };
    JointArray q = s.home_position(), qd{};
    std::int64_t t = 0;
    std::uint64_t commands = 0, episode = 1;
    std::uint32_t step = 0;
    double worst_ratio = 0.0;
    const int n = 200000;
    for (int i = 0; i < n; ++i) {
      Command c;
      const int what = pick(rng);
      t += (pick(rng) < 95 ? 1 : -3) * kMs;
      if (what < 70) {
        JointArray p = q;
        if (pick(rng) < 10) for (auto& x : p) x = garbage(3.0);
        else for (auto& x : p) x += 0.05 * u(rng);
        for (auto& x : qd) x = garbage(2.0);
        c = s.on_joint_state({t, p, qd}, t);
      } else if (what < 93) {
        std::vector<double> a(pick(rng) < 90 ? 7 : static_cast<std::size_t>(pick(rng) % 12));
        for (auto& x : a) x = pick(rng) < 80 ? u(rng) * 2.0 : garbage(5.0);
        ActionInput in{t + (pick(rng) < 5 ? 100 * kMs : 0), pick(rng) < 90 ? episode : episode + 1,
                       pick(rng) < 90 ? ++step : step - 2, a.data(), a.size()};
        c = s.on_action(in, t);
      } else if (what < 98) {
        c = s.on_wall_clock(t + pick(rng) * 10 * kMs);
      } else {
        const int k = pick(rng) % 5;
        if (k == 0) ++episode;
        c = s.on_episode_control(static_cast<EpisodeCommand>(k), episode);
      }
      if (c.publish) {
        ++commands;
        for (int j = 0; j < 7; ++j) {
          const auto uj = static_cast<std::size_t>(j);
          ASSERT_TRUE(std::isfinite(c.velocity[uj])) << i;
          ASSERT_LE(std::abs(c.velocity[uj]), s.true_velocity_limit()[uj]) << i;
          worst_ratio = std::max(worst_ratio, std::abs(c.velocity[uj]) / s.true_velocity_limit()[uj]);
        }
      }
    }
    const auto& g = s.status().guards;
    std::printf("nominal limit x%.1f, acceleration aware %d: %d random inputs, %llu commands, all finite, largest |v|/limit %.4f; "
                "guards late %llu malformed %llu unknown %llu order %llu stale %llu bad_js %llu violation %llu rank %llu\n",
                scale, aware ? 1 : 0, n, static_cast<unsigned long long>(commands), worst_ratio,
                static_cast<unsigned long long>(g[0]), static_cast<unsigned long long>(g[1]),
                static_cast<unsigned long long>(g[2]), static_cast<unsigned long long>(g[3]),
                static_cast<unsigned long long>(g[4]), static_cast<unsigned long long>(g[5]),
                static_cast<unsigned long long>(g[6]), static_cast<unsigned long long>(g[7]));
    EXPECT_GT(commands, 1000u);
    EXPECT_LE(worst_ratio, 1.0);
  }
}

TEST(SafetyConfigFile, RepositoryConfigLoadsAndBadKeysAreNamed) {
  const auto c = config::load_config_file<SafetyConfig>(default_config_path());
  EXPECT_NO_THROW(SafetyController{c});
  EXPECT_DOUBLE_EQ(c.action_filter_ratio, 0.3);
  EXPECT_EQ(c.nominal.constraints.atacom.velocity_limit.size(), 7u);
  const std::string dir = ::testing::TempDir();
  const std::string bad = dir + "/safety_bad.yaml";
  {
    std::FILE* f = std::fopen(bad.c_str(), "w");
    std::fputs("guards:\n  action_timeot_s: 0.05\n", f);
    std::fclose(f);
  }
  try {
    config::load_config_file<SafetyConfig>(bad);
    FAIL() << "unknown key accepted";
  } catch (const config::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("action_timeot_s"), std::string::npos) << e.what();
  }
  SafetyConfig inconsistent = default_config();
  inconsistent.guards.action_timeout_s = 0.01;  // shorter than a control period
  EXPECT_THROW(SafetyController{inconsistent}, std::invalid_argument);
}

// The reset interlock, this side: while the PA10 reports itself in the shared workspace, no command
// moves the arm (an action gets a hold), a moving arm ramps down as in the controlled stop, homing
// waits (its timeout too), and everything resumes once the PA10 is out.
TEST_F(SafetyTest, Pa10InTheSharedWorkspaceRefusesToMoveTheArm) {
  const std::vector<double> a{0.5, -0.2, 0.1, 0.3, -0.4, 0.2, 0.1};
  start(1);
  safety_->on_pa10_state(true);
  EXPECT_TRUE(safety_->status().pa10_in_workspace);
  const JointArray q0 = q_;
  Command c = act(1, 1, a);
  ASSERT_TRUE(c.publish);
  EXPECT_EQ(c.fallback, Fallback::hold);
  for (double v : c.velocity) EXPECT_EQ(v, 0.0);
  EXPECT_EQ(safety_->status().pa10_interlock_holds, 1u);
  for (std::uint32_t k = 2; k < 50; ++k) {
    ticks(20);
    c = act(1, k, a);
    EXPECT_EQ(c.fallback, Fallback::hold);
  }
  for (int i = 0; i < 7; ++i) EXPECT_EQ(q_[static_cast<std::size_t>(i)], q0[static_cast<std::size_t>(i)]) << i;
  EXPECT_GE(safety_->status().pa10_interlock_holds, 49u);
  EXPECT_EQ(safety_->status().mode, Mode::episode);

  // Out of the workspace: actions move the arm again.
  safety_->on_pa10_state(false);
  ticks(20);
  c = act(1, 50, a);
  EXPECT_EQ(c.fallback, Fallback::none);
  double speed = 0.0;
  for (double v : c.velocity) speed = std::max(speed, std::abs(v));
  EXPECT_GT(speed, 0.05);

  // The PA10 comes in while the arm moves: a controlled stop to rest, then holds.
  for (std::uint32_t k = 51; k < 60; ++k) {
    ticks(20);
    act(1, k, a);
  }
  safety_->on_pa10_state(true);
  JointArray previous = last_.velocity;
  bool stopped = false;
  int periods = 0;
  for (std::uint32_t k = 60; k < 100 && !stopped; ++k, ++periods) {
    ticks(20);
    c = act(1, k, a);
    for (int i = 0; i < 7; ++i) {
      const auto u = static_cast<std::size_t>(i);
      EXPECT_LE(std::abs(c.velocity[u]), std::abs(previous[u]) + 1e-12) << "never faster than the last command";
    }
    previous = c.velocity;
    stopped = c.fallback == Fallback::hold;
    if (!stopped) {
      EXPECT_EQ(c.fallback, Fallback::stop);
    }
  }
  EXPECT_TRUE(stopped);
  EXPECT_LE(periods, 13) << "at rest within the controlled stop's 0.25 s";
  for (double v : previous) EXPECT_EQ(v, 0.0);
}

TEST_F(SafetyTest, Pa10InTheSharedWorkspaceHoldsHomingAndItsTimeout) {
  q_[0] += 0.2;  // away from home
  ticks(20);
  safety_->on_pa10_state(true);
  safety_->on_episode_control(EpisodeCommand::home, 0);
  const JointArray q0 = q_;
  ticks(25 * 1000);  // longer than the homing timeout (20 s)
  EXPECT_EQ(safety_->status().mode, Mode::homing) << safety_->status().fault_reason;
  for (int i = 0; i < 7; ++i) EXPECT_EQ(q_[static_cast<std::size_t>(i)], q0[static_cast<std::size_t>(i)]) << i;
  EXPECT_GT(safety_->status().pa10_interlock_holds, 1000u);
  EXPECT_FALSE(safety_->homed_and_holding());
  safety_->on_pa10_state(false);
  for (int p = 0; p < 1000 && safety_->status().mode == Mode::homing; ++p) ticks(20);
  EXPECT_EQ(safety_->status().mode, Mode::idle) << safety_->status().fault_reason;
  ticks(20);
  EXPECT_TRUE(safety_->homed_and_holding());
}

TEST_F(SafetyTest, HomedAndHoldingOnlyIdleAtHomeAndAtRest) {
  EXPECT_FALSE(safety_->homed_and_holding()) << "no joint state yet";
  ticks(20);
  EXPECT_TRUE(safety_->homed_and_holding());
  safety_->on_episode_control(EpisodeCommand::start, 1);
  EXPECT_FALSE(safety_->homed_and_holding()) << "in an episode";
  safety_->on_episode_control(EpisodeCommand::stop, 1);
  EXPECT_TRUE(safety_->homed_and_holding());
  q_[3] += 0.02;  // beyond the 0.01 rad homing tolerance
  ticks(20);
  EXPECT_FALSE(safety_->homed_and_holding());
  q_[3] -= 0.02;
  cmd_[2] = 0.1;  // moving (faster than the 0.05 rad/s tolerance)
  tick();
  EXPECT_FALSE(safety_->homed_and_holding());
  safety_->latch_fault("test");
  cmd_.fill(0.0);
  ticks(20);
  EXPECT_FALSE(safety_->homed_and_holding()) << "in fault";
}

}  // namespace
}  // namespace airhockey::safety
