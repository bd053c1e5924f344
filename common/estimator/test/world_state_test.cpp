// World-state assembly: the control rate on the joint-state clock, the 33-number observation
// (layout, forward kinematics of the mallet against the MuJoCo model's own mallet position),
// latency compensation of the puck, stale / lost flags, and the input checks (non-finite, range,
// from the future, stale, sequence gaps, clock reset, wrong action size).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include <yaml-cpp/yaml.h>

#include "config/config.hpp"
#include "estimator/world_state.hpp"
#include "physics/simulation.hpp"

namespace airhockey::estimator {
namespace {

JointInput joints(std::int64_t stamp, std::uint64_t seq, const JointArray& q = {0, 0.5, 0, -1.2, 0, 1.0, 0},
                  const JointArray& qd = {}) {
  JointInput in;
  in.stamp_ns = stamp;
  in.seq = seq;
  in.source = "sim";
  in.q = q;
  in.qd = qd;
  return in;
}

DetectionInput detection(std::int64_t stamp, std::uint64_t seq, double x, double y) {
  DetectionInput d;
  d.stamp_ns = stamp;
  d.seq = seq;
  d.source = "vision";
  d.detected = true;
  d.x = x;
  d.y = y;
  d.confidence = 0.9;
  return d;
}

TEST(WorldState, ControlRateOnTheJointClock) {
  WorldStateAssembler a;
  std::vector<std::int64_t> stamps;
  for (int ms = 3; ms <= 1002; ++ms) {
    ASSERT_EQ(a.on_joint_state(joints(ms * 1'000'000LL, static_cast<std::uint64_t>(ms))), InputStatus::kAccepted);
    if (a.due()) stamps.push_back(a.assemble(a.now_ns()).stamp_ns);
  }
  // The first joint state, then every 20 ms tick.
  ASSERT_EQ(stamps.size(), 51u);
  EXPECT_EQ(stamps[0], 3'000'000);
  for (std::size_t i = 1; i < stamps.size(); ++i) EXPECT_EQ(stamps[i], static_cast<std::int64_t>(i) * 20'000'000);
}

TEST(WorldState, ObservationLayoutAndMalletFromForwardKinematics) {
  // The physics model's mallet (MuJoCo) against the estimator's forward kinematics.
  auto cfg = physics::load_default_simulation_config("nominal");
  cfg.camera_enabled = false;
  physics::Simulation sim(cfg);
  sim.reset(-0.5, 0.1);
  WorldStateAssembler a;
  double worst = 0, worst_v = 0;
  for (int k = 0; k < 400; ++k) {
    // Sweep the arm with a slow joint velocity command.
    if (k % 20 == 0) sim.set_joint_velocity_command({0.3 * std::sin(0.01 * k), 0.2, 0.0, -0.2, 0.0, 0.1, 0.0},
                                                    sim.time_ns());
    sim.step();
    const auto& js = sim.joint_state();
    JointInput in;
    in.stamp_ns = js.stamp_ns;
    in.seq = static_cast<std::uint64_t>(k + 1);
    in.q = js.q;
    in.qd = js.qd;
    ASSERT_EQ(a.on_joint_state(in), InputStatus::kAccepted);
    const auto gt = sim.ground_truth();
    const auto w = a.assemble(js.stamp_ns);
    for (int i = 0; i < 3; ++i) {
      worst = std::max(worst, std::abs(w.mallet_position[static_cast<std::size_t>(i)] - gt.mallet.position[static_cast<std::size_t>(i)]));
      worst_v = std::max(worst_v, std::abs(w.mallet_velocity[static_cast<std::size_t>(i)] - gt.mallet.velocity[static_cast<std::size_t>(i)]));
    }
  }
  std::printf("mallet from forward kinematics vs MuJoCo: position %.2e m, velocity %.2e m/s\n", worst, worst_v);
  EXPECT_LT(worst, 1e-6);
  EXPECT_LT(worst_v, 1e-4);

  // The layout of the 33 numbers.
  a.start_episode(7);
  ActionInput act;
  act.stamp_ns = a.now_ns();
  act.episode_id = 7;
  act.action = {0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7};
  ASSERT_EQ(a.on_action(act), InputStatus::kAccepted);
  ASSERT_EQ(a.on_detection(detection(a.now_ns(), 1, 0.2, -0.1)), InputStatus::kAccepted);
  const auto w = a.assemble(a.now_ns());
  const auto& o = w.observation;
  EXPECT_EQ(w.episode_id, 7u);
  EXPECT_EQ(w.step, 1u) << "an episode's steps count from 1";
  EXPECT_NEAR(o[0], 0.2, 1e-9);
  EXPECT_NEAR(o[1], -0.1, 1e-9);
  for (std::size_t i = 0; i < 7; ++i) {
    EXPECT_EQ(o[6 + i], w.q[i]);
    EXPECT_EQ(o[13 + i], w.qd[i]);
    // The filtered action (r_u = 0.3 from zero), not the raw sample.
    EXPECT_NEAR(o[26 + i], 0.3 * act.action[i], 1e-12);
  }
  EXPECT_NEAR(o[20], o[0] - w.mallet_position[0], 1e-12);
  EXPECT_NEAR(o[21], o[1] - w.mallet_position[1], 1e-12);
  EXPECT_NEAR(o[22], 0.005 - w.mallet_position[2], 1e-12);
  EXPECT_NEAR(o[23], o[3] - w.mallet_velocity[0], 1e-12);
  EXPECT_NEAR(o[25], -w.mallet_velocity[2], 1e-12);
  // A second action: u = 0.3 a + 0.7 u_prev.
  ASSERT_EQ(a.on_action(act), InputStatus::kAccepted);
  const auto w1 = a.assemble(a.now_ns());
  EXPECT_EQ(w1.step, 2u);
  for (std::size_t i = 0; i < 7; ++i) EXPECT_NEAR(w1.observation[26 + i], 0.51 * act.action[i], 1e-12);
  a.start_episode(8);
  const auto w8 = a.assemble(a.now_ns());
  EXPECT_EQ(w8.step, 1u);
  EXPECT_EQ(w8.observation[26], 0.0) << "the previous action starts at zero";
}

// The estimator's action filter must be the safety service's (which the hitting task reads too):
// the repository's two configs agree on r_u.
TEST(WorldState, RepositoryConfigsAgreeOnTheActionFilterRatio) {
  const std::string root = AIRHOCKEY_REPO_ROOT;
  const auto ratio = [&](const std::string& file, const std::string& section) {
    YAML::Node y = config::parse_yaml_file(root + "/" + file);
    if (!section.empty()) y = y[section];
    EXPECT_TRUE(y["action_filter_ratio"]) << file << ": action_filter_ratio missing";
    return y["action_filter_ratio"].as<double>();
  };
  const double estimator = ratio("configs/estimator/estimator.yaml", "world_state");
  EXPECT_EQ(estimator, ratio("configs/safety/safety.yaml", ""));
  EXPECT_EQ(estimator, WorldStateConfig{}.action_filter_ratio);
}

TEST(WorldState, PuckPredictedToTheStampAndFlags) {
  WorldStateAssembler a;
  // The puck moving at 1.5 m/s along y; detections 25 ms old when the world state is made.
  std::int64_t t = 0;
  std::uint64_t seq = 0;
  for (int k = 0; k < 40; ++k) {
    const std::int64_t stamp = k * 8'333'333LL;
    const double y = -0.3 + 1.5 * (1 - std::exp(-0.5 * stamp * 1e-9)) / 0.5;
    while (t < stamp + 25'000'000) {
      t += 1'000'000;
      a.on_joint_state(joints(t, ++seq));
    }
    a.on_detection(detection(stamp, static_cast<std::uint64_t>(k + 1), 0.1, y));
  }
  const auto w = a.assemble(a.now_ns());
  const double truth = -0.3 + 1.5 * (1 - std::exp(-0.5 * w.stamp_ns * 1e-9)) / 0.5;
  std::printf("prediction over %.1f ms: error %.3f mm\n", (w.stamp_ns - a.last_detection_ns()) * 1e-6,
              1e3 * std::abs(w.puck.state[1] - truth));
  EXPECT_NEAR(w.puck.state[1], truth, 0.001);
  EXPECT_FALSE(w.puck_stale);
  EXPECT_FALSE(w.puck_lost);
  EXPECT_FALSE(w.joints_stale);
  // No detections for 60 ms: stale; for 0.6 s: lost. Joints older than 10 ms: stale.
  const std::int64_t last = a.last_detection_ns();
  EXPECT_TRUE(a.assemble(last + 60'000'000).puck_stale);
  EXPECT_FALSE(a.assemble(last + 60'000'000).puck_lost);
  EXPECT_TRUE(a.assemble(last + 600'000'000).puck_lost);
  EXPECT_TRUE(a.assemble(a.now_ns() + 20'000'000).joints_stale);
}

TEST(WorldState, InputChecks) {
  WorldStateAssembler a;
  ASSERT_EQ(a.on_joint_state(joints(1'000'000, 1)), InputStatus::kAccepted);
  auto bad = joints(2'000'000, 2);
  bad.q[3] = std::nan("");
  EXPECT_EQ(a.on_joint_state(bad), InputStatus::kNonFinite);
  bad = joints(2'000'000, 3);
  bad.q[1] = 2.5;  // beyond joint 2's limit of 2.09 rad + 0.1
  EXPECT_EQ(a.on_joint_state(bad), InputStatus::kOutOfRange);
  bad = joints(2'000'000, 4);
  bad.qd[6] = 10.0;
  EXPECT_EQ(a.on_joint_state(bad), InputStatus::kOutOfRange);
  EXPECT_EQ(a.on_joint_state(joints(1'000'000, 5)), InputStatus::kStale);
  EXPECT_EQ(a.on_joint_state(joints(9'000'000, 9)), InputStatus::kAccepted);
  EXPECT_EQ(a.joint_counters().sequence_gaps, 3u) << "seq 6, 7, 8 never came";
  EXPECT_EQ(a.joint_counters().rejected(), 4u);

  // Detections: from the future, out of the table, non-finite, not detected, stale.
  EXPECT_EQ(a.on_detection(detection(20'000'000, 1, 0.0, 0.0)), InputStatus::kFromTheFuture);
  EXPECT_EQ(a.on_detection(detection(8'000'000, 2, 3.0, 0.0)), InputStatus::kOutOfRange);
  EXPECT_EQ(a.on_detection(detection(8'000'000, 3, std::nan(""), 0.0)), InputStatus::kNonFinite);
  auto none = detection(8'000'000, 4, 0, 0);
  none.detected = false;
  EXPECT_EQ(a.on_detection(none), InputStatus::kNotDetected);
  EXPECT_EQ(a.on_detection(detection(8'000'000, 5, 0.1, 0.1)), InputStatus::kAccepted);
  EXPECT_EQ(a.on_detection(detection(7'000'000, 6, 0.1, 0.1)), InputStatus::kStale);
  EXPECT_EQ(a.on_detection(detection(9'000'000, 9, 0.1, 0.1)), InputStatus::kAccepted);
  EXPECT_EQ(a.detection_counters().sequence_gaps, 2u);

  // Actions: the size of the action space, finite values.
  ActionInput act;
  act.stamp_ns = 9'000'000;
  act.action = {1, 2, 3};
  EXPECT_EQ(a.on_action(act), InputStatus::kOutOfRange);
  act.action = {1, 2, 3, 4, 5, 6, std::nan("")};
  EXPECT_EQ(a.on_action(act), InputStatus::kNonFinite);

  // A joint clock far ahead is refused, until it persists (a clock that moved on).
  EXPECT_EQ(a.on_joint_state(joints(100'000'000'000, 10)), InputStatus::kFromTheFuture);
  EXPECT_EQ(a.on_joint_state(joints(100'001'000'000, 11)), InputStatus::kFromTheFuture);
  EXPECT_EQ(a.on_joint_state(joints(100'002'000'000, 12)), InputStatus::kClockReset);
  EXPECT_FALSE(a.filter().has_track()) << "the restart forgets the puck";
  // A simulator reset: the clock starts again near 0.
  EXPECT_EQ(a.on_joint_state(joints(1'000'000, 1)), InputStatus::kClockReset);
  EXPECT_EQ(a.now_ns(), 1'000'000);
  EXPECT_EQ(a.joint_counters().clock_resets, 2u);
}

}  // namespace

// Lock-step frame synchronisation over 2000 control ticks of a 120 Hz camera (4 ms exposure, the
// real-world profile's 12 ms camera and 2 ms joint-state latency): with every frame the camera had
// delivered by a tick's joint state detected, the world state may go out; with the newest of them
// still missing, it waits. A detection message without a puck counts as the frame's; a timed-out
// wait suspends waiting until the next detection; with frame_sync off nothing waits.
TEST(WorldState, FrameSyncWaitsForTheNewestDeliveredFrame) {
  const double exposure_s = 0.004, camera_latency_s = 0.012, joint_latency_s = 0.002, period_s = 1.0 / 120.0;
  WorldStateConfig c;
  c.frame_sync.enabled = true;
  c.frame_sync.frame_age_s = exposure_s / 2 + camera_latency_s - joint_latency_s + period_s;  // as the campaign
  const auto ns = [](double s) { return static_cast<std::int64_t>(std::llround(s * 1e9)); };
  // Frame k: exposure from k * period; delivered once the plant time passes its end + latency;
  // stamped mid-exposure.
  const auto stamp_of = [&](int k) { return ns(k * period_s + exposure_s / 2); };
  const auto due_of = [&](int k) { return ns(k * period_s + exposure_s + camera_latency_s); };
  std::uint64_t seq = 1, frame_seq = 1;
  int ticks = 0;
  for (int tick = 2; tick < 2002; ++tick) {
    // The tick's joint state and the plant time at which it is published.
    const std::int64_t joint_stamp = tick * 20'000'000LL;
    const std::int64_t plant_ns = joint_stamp + ns(joint_latency_s);
    int newest = 0;
    while (due_of(newest + 1) <= plant_ns) ++newest;
    WorldStateAssembler t(c);
    ASSERT_EQ(t.on_joint_state(joints(joint_stamp, 1)), InputStatus::kAccepted);
    for (int k = newest - 3; k < newest; ++k) t.on_detection(detection(stamp_of(k), static_cast<std::uint64_t>(k + 1), -0.5, 0.1));
    EXPECT_FALSE(t.frames_ready(joint_stamp)) << "tick " << tick << ": the newest delivered frame is missing";
    DetectionInput d = detection(stamp_of(newest), static_cast<std::uint64_t>(newest + 1), -0.5, 0.1);
    d.detected = tick % 2 == 0;  // with or without a puck in it
    t.on_detection(d);
    EXPECT_TRUE(t.frames_ready(joint_stamp)) << "tick " << tick;
    ++ticks;
  }
  std::printf("frame sync: %d ticks, each waits for exactly the newest frame delivered by its joint state\n", ticks);

  // The running assembler: frames arrive, the tick is due.
  WorldStateAssembler a(c);
  for (int k = 0; k < 10; ++k) a.on_detection(detection(stamp_of(k), frame_seq++, -0.5, 0.1));
  ASSERT_EQ(a.on_joint_state(joints(stamp_of(9) + 5'000'000, seq++)), InputStatus::kAccepted);
  EXPECT_TRUE(a.frames_ready(a.now_ns()));
  // A camera that stopped: one timed-out wait, then no waiting until a detection comes again.
  const std::int64_t later = a.now_ns() + 100'000'000;
  ASSERT_EQ(a.on_joint_state(joints(later, seq++)), InputStatus::kAccepted);
  EXPECT_FALSE(a.frames_ready(later));
  a.frame_wait_timed_out(later);
  EXPECT_TRUE(a.frames_ready(later));
  EXPECT_TRUE(a.frames_ready(later + 20'000'000));
  const DetectionInput old = detection(later - 90'000'000, frame_seq++, -0.5, 0.1);
  a.on_detection(old);
  EXPECT_FALSE(a.frames_ready(later + 20'000'000));
  EXPECT_EQ(a.frame_wait_timeouts(), 1u);

  // Off: never waits.
  WorldStateAssembler off;
  ASSERT_EQ(off.on_joint_state(joints(1'000'000'000, 1)), InputStatus::kAccepted);
  EXPECT_TRUE(off.frames_ready(off.now_ns()));
}

// Lock-step: during an episode the world state of step k + 1 waits for the learner's action on
// step k (from the first, step 1); an action of another episode or an older stamp does not count; STOP ends the
// waiting; a timed-out action wait is counted apart from the frames and suspends nothing.
TEST(WorldState, FrameSyncWaitsForTheActionOnThePreviousWorldState) {
  WorldStateConfig c;
  c.frame_sync.enabled = true;
  c.frame_sync.frame_age_s = 1.0;  // every frame counts: only the action is looked at here
  WorldStateAssembler a(c);
  const auto action = [&](std::uint64_t episode, std::int64_t stamp, std::uint64_t seq) {
    ActionInput in;
    in.stamp_ns = stamp;
    in.seq = seq;
    in.source = "learner";
    in.episode_id = episode;
    in.action = {0.1, 0, 0, 0, 0, 0, 0};
    return a.on_action(in);
  };
  ASSERT_EQ(a.on_joint_state(joints(1'000'000'000, 1)), InputStatus::kAccepted);
  a.on_detection(detection(995'000'000, 1, -0.5, 0.1));
  a.start_episode(7);
  EXPECT_TRUE(a.action_ready()) << "the first world state: nothing to wait for";
  EXPECT_EQ(a.assemble(1'000'000'000).step, 1u);
  EXPECT_FALSE(a.action_ready()) << "step 2 waits for the action on step 1";
  EXPECT_EQ(action(7, 1'000'000'000, 1), InputStatus::kAccepted);
  EXPECT_TRUE(a.action_ready()) << "the action on step 1";
  ASSERT_EQ(a.on_joint_state(joints(1'020'000'000, 2)), InputStatus::kAccepted);
  EXPECT_EQ(a.assemble(1'020'000'000).step, 2u);
  EXPECT_FALSE(a.action_ready()) << "step 3 waits for the action on step 2";
  EXPECT_EQ(action(6, 1'020'000'000, 2), InputStatus::kStale);
  EXPECT_FALSE(a.action_ready()) << "an earlier episode's action";
  EXPECT_EQ(action(7, 1'000'000'000, 3), InputStatus::kAccepted);
  EXPECT_FALSE(a.action_ready()) << "an older stamp";
  EXPECT_EQ(action(7, 1'020'000'000, 4), InputStatus::kAccepted);
  EXPECT_TRUE(a.action_ready());
  const auto ws3 = a.assemble(1'040'000'000);
  // The three accepted actions through the filter (r_u 0.3): 0.03, 0.051, 0.3 x 0.1 + 0.7 x 0.051.
  EXPECT_NEAR(ws3.observation[observation::obs::kPreviousAction], 0.0657, 1e-12) << "the filtered action";
  EXPECT_FALSE(a.action_ready());
  // A learner that does not answer: the wait times out, counted as the action's.
  a.frame_wait_timed_out(1'040'000'000);
  EXPECT_EQ(a.action_wait_timeouts(), 1u);
  EXPECT_EQ(a.frame_wait_timeouts(), 0u);
  EXPECT_TRUE(a.frames_ready(1'060'000'000)) << "frame waiting not suspended by it (and not needed: age 1 s)";
  a.end_episode();
  EXPECT_TRUE(a.action_ready()) << "STOP: nothing to wait for";
  // Off: never waits.
  WorldStateAssembler off;
  off.start_episode(1);
  ASSERT_EQ(off.on_joint_state(joints(1'000'000'000, 1)), InputStatus::kAccepted);
  off.assemble(1'000'000'000);
  off.assemble(1'020'000'000);
  EXPECT_TRUE(off.action_ready());
}

}  // namespace airhockey::estimator


namespace airhockey::estimator {

// A world state that waits for its frame while the joint states of the same period go on (in
// lock-step the simulator publishes a few past the boundary before it waits for the command):
// those joint states are not a new tick, and the world state keeps its tick's joints.
TEST(WorldState, JointStatesAfterTheTickAreNotATickAndTheWorldStateKeepsItsTicksJoints) {
  WorldStateAssembler a;
  const JointArray q_tick{0, 0.5, 0, -1.2, 0, 1.0, 0};
  const JointArray q_after{0.01, 0.5, 0, -1.2, 0, 1.0, 0};
  ASSERT_EQ(a.on_joint_state(joints(1'000'000'000, 1, q_tick)), InputStatus::kAccepted);
  EXPECT_TRUE(a.joint_state_crossed_tick());
  EXPECT_TRUE(a.due());
  ASSERT_EQ(a.on_joint_state(joints(1'001'000'000, 2, q_after)), InputStatus::kAccepted);
  EXPECT_FALSE(a.joint_state_crossed_tick()) << "1 ms after the tick: the same period";
  EXPECT_TRUE(a.due()) << "the tick's world state is still to be assembled";
  const auto w = a.assemble(1'000'000'000);
  EXPECT_EQ(w.stamp_ns, 1'000'000'000);
  EXPECT_EQ(w.q, q_tick) << "the joints of the tick, not the newest";
  EXPECT_FALSE(a.due());
  // Assembled at the newest joint state's stamp: its joints.
  EXPECT_EQ(a.assemble(1'001'000'000).q, q_after);
  // Up to the next boundary nothing is a tick; the boundary is.
  for (std::int64_t t = 2; t < 20; ++t) {
    ASSERT_EQ(a.on_joint_state(joints(1'000'000'000 + t * 1'000'000, static_cast<std::uint64_t>(t + 1))),
              InputStatus::kAccepted);
    EXPECT_FALSE(a.joint_state_crossed_tick()) << t;
  }
  ASSERT_EQ(a.on_joint_state(joints(1'020'000'000, 21)), InputStatus::kAccepted);
  EXPECT_TRUE(a.joint_state_crossed_tick());
}

}  // namespace airhockey::estimator
