// The simulator service's loop without DDS: lock-step advances exactly one control period per
// accepted command, every command check, timeout advance/hold, joint velocity moves the arm,
// camera frames are never dropped in lock-step, the real-time loop's stamps, the referee events,
// the PA10 gripper track, the lab's operator, the frame queue, the message conversions, the
// service config.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <thread>

#include "config/config.hpp"
#include "sim_messages.hpp"

namespace airhockey::simulator {
namespace {

struct Recording : Outputs {
  std::vector<physics::JointStateSample> joints;
  std::vector<GroundTruthSample> truths;
  std::vector<Pa10Sample> pa10;
  void joint_state(const physics::JointStateSample& s) override { joints.push_back(s); }
  void ground_truth(const GroundTruthSample& s) override { truths.push_back(s); }
  void pa10_state(const Pa10Sample& s) override { pa10.push_back(s); }
};

physics::SimulationConfig sim_config(bool camera) {
  physics::SimulationConfig c = physics::load_default_simulation_config("nominal");
  c.camera_enabled = camera;
  return c;
}

RunnerConfig lock_step(TimeoutAction on_timeout) {
  RunnerConfig r;
  r.mode = ClockMode::kLockStep;
  r.on_timeout = on_timeout;
  r.lock_step_timeout_ns = 30'000'000;
  r.republish_ns = 0;
  return r;
}

constexpr std::int64_t kMs = 1'000'000;

TEST(Runner, LockStepAdvancesOnePeriodPerAcceptedCommand) {
  physics::Simulation sim(sim_config(false));
  Recording out;
  Runner runner(sim, lock_step(TimeoutAction::kHold), out, nullptr);
  runner.publish_initial();
  ASSERT_EQ(out.joints.size(), 1u);
  EXPECT_EQ(out.joints[0].stamp_ns, 0);

  std::int64_t t = 0;
  for (int k = 0; k < 5; ++k) {
    const std::size_t before = out.joints.size(), truths = out.truths.size();
    runner.post_joint_velocity(physics::JointArray{}, t, 0.02);
    ASSERT_TRUE(runner.lock_step_cycle(30 * kMs));
    ASSERT_EQ(out.joints.size() - before, 20u);
    for (std::size_t i = 0; i < 20; ++i) EXPECT_EQ(out.joints[before + i].stamp_ns, t + static_cast<std::int64_t>(i + 1) * kMs);
    ASSERT_EQ(out.truths.size() - truths, 1u);
    EXPECT_EQ(out.truths.back().truth.stamp_ns, t + 20 * kMs);
    t += 20 * kMs;
    EXPECT_EQ(sim.time_ns(), t);
  }

  // Checks: none of these advances the clock (hold on timeout).
  const std::size_t before = out.joints.size();
  runner.post_joint_velocity(physics::JointArray{}, t - 20 * kMs, 0.02);  // repeat of the last stamp
  EXPECT_FALSE(runner.lock_step_cycle(30 * kMs));
  EXPECT_EQ(runner.stats().lock_step_duplicates.load(), 1u);
  runner.post_joint_velocity(physics::JointArray{}, t + 1'000 * kMs, 0.02);  // another clock
  EXPECT_FALSE(runner.lock_step_cycle(30 * kMs));
  EXPECT_EQ(runner.stats().rejected_future.load(), 1u);
  runner.post_joint_velocity(physics::JointArray{}, t, 0.01);  // wrong period
  EXPECT_FALSE(runner.lock_step_cycle(30 * kMs));
  EXPECT_EQ(runner.stats().rejected_period.load(), 1u);
  physics::JointArray bad{};
  bad[2] = std::numeric_limits<double>::quiet_NaN();
  runner.post_joint_velocity(bad, t, 0.02);
  EXPECT_FALSE(runner.lock_step_cycle(30 * kMs));
  EXPECT_EQ(runner.stats().rejected_nonfinite.load(), 1u);
  EXPECT_EQ(out.joints.size(), before);
  EXPECT_EQ(sim.time_ns(), t);
  EXPECT_EQ(runner.stats().commands_accepted.load(), 5u);
  EXPECT_EQ(runner.stats().rejected(), 3u);

  // Two commands queued: two periods, one per call.
  runner.post_joint_velocity(physics::JointArray{}, t, 0.02);
  runner.post_joint_velocity(physics::JointArray{}, t + 10 * kMs, 0.02);
  EXPECT_TRUE(runner.lock_step_cycle(30 * kMs));
  EXPECT_TRUE(runner.lock_step_cycle(30 * kMs));
  EXPECT_EQ(sim.time_ns(), t + 40 * kMs);

  // A command decided a whole period before the state the clock waits at belongs to a period that
  // already ran: dropped (else every later command would run a period behind the clock). One
  // decided a tick before it still runs the period.
  runner.post_joint_velocity(physics::JointArray{}, t + 20 * kMs, 0.02);
  EXPECT_FALSE(runner.lock_step_cycle(30 * kMs));
  EXPECT_EQ(runner.stats().lock_step_late.load(), 1u);
  EXPECT_EQ(sim.time_ns(), t + 40 * kMs);
  runner.post_joint_velocity(physics::JointArray{}, t + 39 * kMs, 0.02);
  EXPECT_TRUE(runner.lock_step_cycle(30 * kMs));
  EXPECT_EQ(sim.time_ns(), t + 60 * kMs);
}

TEST(Runner, LockStepTimeoutAdvancesOrHolds) {
  physics::Simulation sim(sim_config(false));
  Recording out;
  Runner advance(sim, lock_step(TimeoutAction::kAdvance), out, nullptr);
  advance.publish_initial();
  EXPECT_TRUE(advance.lock_step_cycle(10 * kMs));
  EXPECT_EQ(sim.time_ns(), 20 * kMs);
  EXPECT_EQ(advance.stats().lock_step_timeouts.load(), 1u);

  physics::Simulation sim2(sim_config(false));
  Recording out2;
  RunnerConfig hold = lock_step(TimeoutAction::kHold);
  hold.republish_ns = 5 * kMs;
  Runner holding(sim2, hold, out2, nullptr);
  holding.publish_initial();
  EXPECT_FALSE(holding.lock_step_cycle(40 * kMs));
  EXPECT_EQ(sim2.time_ns(), 0);
  // Republished while waiting: the same stamp again.
  EXPECT_GT(out2.joints.size(), 2u);
  for (const auto& j : out2.joints) EXPECT_EQ(j.stamp_ns, 0);
}

TEST(Runner, CommandedJointVelocityMovesTheArm) {
  physics::Simulation sim(sim_config(false));
  Recording out;
  Runner runner(sim, lock_step(TimeoutAction::kHold), out, nullptr);
  runner.publish_initial();
  const auto q0 = out.truths.back().truth.robot.q;
  physics::JointArray v{};
  v[0] = 0.3;
  for (int k = 0; k < 50; ++k) {
    runner.post_joint_velocity(v, sim.time_ns(), 0.02);
    ASSERT_TRUE(runner.lock_step_cycle(30 * kMs));
  }
  const auto q1 = out.truths.back().truth.robot.q;
  const double dq0 = q1[0] - q0[0];
  std::printf("joint 0 moved %.4f rad in 1 s at 0.3 rad/s commanded\n", dq0);
  EXPECT_GT(dq0, 0.27);
  EXPECT_LT(dq0, 0.31);
  for (std::size_t j = 1; j < 7; ++j) EXPECT_LT(std::abs(q1[j] - q0[j]), 0.01) << "joint " << j;
  EXPECT_NEAR(out.truths.back().truth.robot.qd[0], 0.3, 0.02);
}

TEST(Runner, LockStepRunsAreReproducible) {
  // The real-world profile (sensor noise, delays) twice with the same commands: the same states.
  const auto once = [] {
    physics::SimulationConfig cfg = physics::load_default_simulation_config("real_world");
    cfg.camera_enabled = false;
    physics::Simulation sim(cfg);
    Recording out;
    Runner runner(sim, lock_step(TimeoutAction::kHold), out, nullptr);
    runner.publish_initial();
    for (int k = 0; k < 30; ++k) {
      physics::JointArray v{};
      v[static_cast<std::size_t>(k % 7)] = 0.2 * std::sin(0.3 * k);
      runner.post_joint_velocity(v, sim.time_ns(), 0.02);
      EXPECT_TRUE(runner.lock_step_cycle(30 * kMs));
    }
    return out.joints;
  };
  const auto a = once(), b = once();
  // The initial state, 30 periods of 20 ticks, and the profile's 2 ticks of joint-state latency
  // (a lock-step period ends when the PUBLISHED state reaches the boundary).
  ASSERT_EQ(a.size(), 603u);
  ASSERT_EQ(b.size(), a.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    ASSERT_EQ(a[i].stamp_ns, b[i].stamp_ns);
    ASSERT_EQ(a[i].q, b[i].q) << "sample " << i;
    ASSERT_EQ(a[i].qd, b[i].qd) << "sample " << i;
  }
}

TEST(Runner, LockStepPublishesEveryCameraFrameInOrderAtItsDueTime) {
  const physics::SimulationConfig cfg = sim_config(false);
  physics::Simulation sim(cfg);
  Recording out;
  CameraJobQueue jobs(1);
  const CameraTiming timing = sim.camera_timing();
  ASSERT_EQ(timing.period_ns, 8'333'333);  // configs/sim/camera.yaml: 120 Hz, 4 ms, nominal: no latency
  ASSERT_EQ(timing.exposure_ns, 4'000'000);
  ASSERT_EQ(timing.latency_ns, 0);
  Runner runner(sim, lock_step(TimeoutAction::kAdvance), out, &jobs, timing);
  struct Seen { std::uint64_t sequence; std::int64_t stamp, exposure_start, sim_time; std::size_t bytes; };
  std::vector<Seen> seen;
  std::atomic<std::size_t> delivered{0};
  CameraPublisher camera(sim.camera_config(), jobs, [&](camera_model::CameraFrame& f) {
    seen.push_back({f.sequence, f.stamp_ns, f.exposure_start_ns, runner.stats().sim_time_ns.load(), f.bgr.size()});
    delivered = seen.size();
    std::this_thread::sleep_for(std::chrono::milliseconds(3));  // a slow publisher
  });
  std::atomic<bool> done{false};
  std::thread t([&] { camera.run(done, runner.stats().sim_time_ns); });
  runner.publish_initial();
  for (int k = 0; k < 10; ++k) ASSERT_TRUE(runner.lock_step_cycle(1 * kMs));
  // The camera thread renders and publishes at its own pace (a fixed 150 ms wait raced it on a
  // loaded machine): wait for the 24 expected, then 100 ms more for any that should not come.
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  while (delivered.load() < 24 && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  done = true;
  t.join();
  // 200 ms at 120 Hz: 24 exposures start before 200 ms; the 24th is due at 195.7 ms.
  EXPECT_EQ(runner.stats().exposures.load(), 24u);
  EXPECT_EQ(jobs.dropped(), 0u);
  ASSERT_EQ(seen.size(), 24u);
  for (std::size_t i = 0; i < seen.size(); ++i) {
    EXPECT_EQ(seen[i].sequence, i + 1);  // the camera counts from 1
    EXPECT_EQ(seen[i].bytes, 640u * 480u * 3u);
    EXPECT_EQ(seen[i].exposure_start, static_cast<std::int64_t>(i) * timing.period_ns);
    EXPECT_EQ(seen[i].stamp, seen[i].exposure_start + timing.exposure_ns / 2);
    EXPECT_GE(seen[i].sim_time, seen[i].exposure_start + timing.exposure_ns) << "delivered before it was due";
  }
}

// Lock-step vision pacing: a vision slower than the clock (15 ms of wall time per frame, every
// frame processed) holds each tick until the newest detection is at most the configured lag
// behind it; unpaced, the same clock runs far ahead (the control). A vision that stops costs one
// bounded wait, then the clock runs unpaced; the next detection resumes the pacing.
struct PacingRun {
  std::int64_t max_lag_ns = 0;      // over the ticks after the first detection
  std::uint64_t detections = 0, waits = 0, timeouts = 0;
};

PacingRun run_paced(std::int64_t lag_ns, int periods) {
  physics::Simulation sim(sim_config(false));
  struct LagRecording : Outputs {
    std::atomic<std::int64_t>* newest = nullptr;
    std::int64_t max_lag_ns = 0;
    void joint_state(const physics::JointStateSample& s) override {
      const std::int64_t n = newest->load();
      if (n >= 0) max_lag_ns = std::max(max_lag_ns, s.stamp_ns - n);
    }
    void ground_truth(const GroundTruthSample&) override {}
    void pa10_state(const Pa10Sample&) override {}
  } out;
  std::atomic<std::int64_t> newest{-1};
  out.newest = &newest;
  CameraJobQueue jobs(2);
  RunnerConfig rc = lock_step(TimeoutAction::kAdvance);
  rc.vision_lag_ns = lag_ns;
  rc.vision_wait_ns = 200 * kMs;
  Runner runner(sim, rc, out, &jobs, sim.camera_timing());
  // The "vision": every frame, 15 ms of wall time each, then its detection.
  BoundedQueue<std::int64_t> frames(1000);
  CameraPublisher camera(sim.camera_config(), jobs, [&](camera_model::CameraFrame& f) { frames.push(f.stamp_ns, false); });
  std::atomic<bool> done{false};
  std::atomic<std::uint64_t> detections{0};
  std::thread camera_thread([&] { camera.run(done, runner.stats().sim_time_ns); });
  std::thread vision([&] {
    std::int64_t stamp = 0;
    while (!done) {
      if (!frames.pop(stamp, std::chrono::milliseconds(20))) continue;
      std::this_thread::sleep_for(std::chrono::milliseconds(15));
      newest = std::max(newest.load(), stamp);  // first: a tick between the two is not the pacing's
      runner.post_detection(stamp);
      ++detections;
    }
  });
  // The vision is up before the clock starts (a detection of t = 0): pacing from the first tick.
  newest = 0;
  runner.post_detection(0);
  runner.publish_initial();
  for (int k = 0; k < periods; ++k) EXPECT_TRUE(runner.lock_step_cycle(1 * kMs));
  done = true;
  frames.close();
  vision.join();
  camera_thread.join();
  PacingRun r;
  r.max_lag_ns = out.max_lag_ns;
  r.detections = detections.load();
  r.waits = runner.stats().vision_waits.load();
  r.timeouts = runner.stats().vision_wait_timeouts.load();
  return r;
}

TEST(Runner, LockStepTicksWaitForTheVisionWithinTheConfiguredLag) {
  const PacingRun unpaced = run_paced(0, 30);
  const PacingRun paced = run_paced(45 * kMs, 30);
  std::printf("vision 15 ms/frame, 600 ms simulated: unpaced max lag %.1f ms (%llu detections), paced %.1f ms "
              "(%llu detections, %llu waits, %llu in vain)\n",
              static_cast<double>(unpaced.max_lag_ns) * 1e-6, static_cast<unsigned long long>(unpaced.detections),
              static_cast<double>(paced.max_lag_ns) * 1e-6, static_cast<unsigned long long>(paced.detections),
              static_cast<unsigned long long>(paced.waits), static_cast<unsigned long long>(paced.timeouts));
  EXPECT_GT(unpaced.max_lag_ns, 150 * kMs) << "the control: an unpaced clock outruns this vision";
  EXPECT_EQ(unpaced.waits, 0u);
  EXPECT_GT(paced.waits, 10u);
  EXPECT_EQ(paced.timeouts, 0u);
  // The tick after the wait: at most the lag and one tick (the detection's stamp is its frame's).
  EXPECT_LE(paced.max_lag_ns, 46 * kMs);
}

TEST(Runner, LockStepVisionPacingPausesWhenTheVisionStopsAndResumes) {
  physics::Simulation sim(sim_config(false));
  Recording out;
  RunnerConfig rc = lock_step(TimeoutAction::kAdvance);
  rc.vision_lag_ns = 45 * kMs;
  rc.vision_wait_ns = 100 * kMs;
  Runner runner(sim, rc, out, nullptr);
  runner.publish_initial();
  // No detection ever heard: no pacing.
  for (int k = 0; k < 5; ++k) ASSERT_TRUE(runner.lock_step_cycle(1 * kMs));
  EXPECT_EQ(runner.stats().vision_waits.load(), 0u);
  // One detection at 100 ms: the clock (at 100 ms) may run to 145 ms, then waits once in vain
  // and runs on unpaced.
  runner.post_detection(100 * kMs);
  const auto start = std::chrono::steady_clock::now();
  for (int k = 0; k < 10; ++k) ASSERT_TRUE(runner.lock_step_cycle(1 * kMs));
  const double waited_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_EQ(runner.stats().sim_time_ns.load(), 300 * kMs);
  EXPECT_EQ(runner.stats().vision_waits.load(), 1u);
  EXPECT_EQ(runner.stats().vision_wait_timeouts.load(), 1u);
  EXPECT_GE(waited_s, 0.09);
  // A detection again (the vision restarted): paced again, and a second wait in vain.
  runner.post_detection(310 * kMs);
  for (int k = 0; k < 5; ++k) ASSERT_TRUE(runner.lock_step_cycle(1 * kMs));
  EXPECT_EQ(runner.stats().vision_waits.load(), 2u);
  EXPECT_EQ(runner.stats().vision_wait_timeouts.load(), 2u);
}

TEST(Runner, RealTimeLoopPublishesEveryTickInOrder) {
  physics::Simulation sim(sim_config(false));
  Recording out;
  RunnerConfig cfg;  // real time
  cfg.time_scale = 4.0;  // quicker test; the same loop
  Runner runner(sim, cfg, out, nullptr);
  std::thread t([&] { runner.run(); });
  while (runner.stats().sim_time_ns.load() < 200 * kMs) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  runner.stop();
  t.join();
  ASSERT_GT(out.joints.size(), 200u);
  for (std::size_t i = 0; i < out.joints.size(); ++i) ASSERT_EQ(out.joints[i].stamp_ns, static_cast<std::int64_t>(i) * kMs);
  for (std::size_t i = 0; i < out.truths.size(); ++i) ASSERT_EQ(out.truths[i].truth.stamp_ns, static_cast<std::int64_t>(i) * 20 * kMs);
  const TimingReport r = runner.total_timing();
  std::printf("scaled x4: %llu periods, median %.1f us p99 %.1f us max %.1f us\n",
              static_cast<unsigned long long>(r.samples), r.median_us, r.p99_us, r.max_us);
  EXPECT_GT(r.samples, 100u);
}

TEST(Runner, PuckIsPlacedFromConfigAndPa10CommandsAreCounted) {
  physics::Simulation sim(sim_config(false));
  sim.reset(0.2, -0.1);
  Recording out;
  Runner runner(sim, lock_step(TimeoutAction::kAdvance), out, nullptr);
  runner.publish_initial();
  EXPECT_DOUBLE_EQ(out.truths.back().truth.puck.x, 0.2);
  EXPECT_DOUBLE_EQ(out.truths.back().truth.puck.y, -0.1);
  pa10::Command c;
  c.id = 7;
  c.pick_x = 0.2;
  c.pick_y = -0.1;
  c.place_x = -0.5;
  c.place_y = 0.1;
  runner.post_pa10(c);
  c.id = 8;
  runner.post_pa10(c);  // busy: refused
  EXPECT_TRUE(runner.lock_step_cycle(1 * kMs));
  EXPECT_EQ(runner.stats().pa10_accepted.load(), 1u);
  EXPECT_EQ(runner.stats().pa10_refused.load(), 1u);
  ASSERT_FALSE(out.pa10.empty());
  EXPECT_EQ(out.pa10.back().state.phase, pa10::Phase::kMovingToPick);
  EXPECT_EQ(out.pa10.back().state.command_id, 7u);
}

// The operator puts back a puck the PA10 cannot reach (here: in the opponent's goal) when the reset
// sequencer waits for it, delay_s later, and only with the PA10 idle outside the table.
TEST(Operator, PutsThePuckBackWhenTheResetSequencerWaits) {
  physics::Simulation sim(sim_config(false));
  sim.reset(0.9, 0.0);
  sim.set_puck_state(physics::PuckState{0.9, 0.0, 0.0, 3.0, 0.0, 0.0});  // into the goal
  Recording out;
  RunnerConfig rc = lock_step(TimeoutAction::kAdvance);
  rc.lab_operator.delay_s = 0.5;
  rc.lab_operator.place = {-0.4, 0.1};
  rc.goal_return.enabled = false;  // a table without a return
  Runner runner(sim, rc, out, nullptr);
  runner.publish_initial();
  for (int k = 0; k < 25; ++k) runner.lock_step_cycle(1 * kMs);  // 0.5 s
  ASSERT_FALSE(out.truths.back().puck_on_table);
  // Nobody asks: the operator does nothing.
  for (int k = 0; k < 50; ++k) runner.lock_step_cycle(1 * kMs);
  EXPECT_EQ(runner.stats().operator_placements.load(), 0u);
  const std::int64_t asked = sim.time_ns();
  runner.post_operator_request(true);
  while (runner.stats().operator_placements.load() == 0 && sim.time_ns() < asked + 2'000 * kMs)
    runner.lock_step_cycle(1 * kMs);
  EXPECT_EQ(runner.stats().operator_placements.load(), 1u);
  EXPECT_NEAR(static_cast<double>(sim.time_ns() - asked) * 1e-9, 0.5, 0.021);
  const auto& g = out.truths.back();
  EXPECT_TRUE(g.puck_on_table);
  EXPECT_EQ(g.truth.events.outcome, physics::Outcome::kNone);
  EXPECT_NEAR(g.truth.puck.x, -0.4, 1e-3);
  EXPECT_NEAR(g.truth.puck.y, 0.1, 1e-3);
  // Still asked: again every delay; no longer asked: never.
  for (int k = 0; k < 26; ++k) runner.lock_step_cycle(1 * kMs);
  EXPECT_EQ(runner.stats().operator_placements.load(), 2u);
  runner.post_operator_request(false);
  for (int k = 0; k < 100; ++k) runner.lock_step_cycle(1 * kMs);
  EXPECT_EQ(runner.stats().operator_placements.load(), 2u);
}

TEST(Operator, WaitsForThePa10AndCanBeDisabled) {
  OperatorServiceConfig cfg;
  cfg.delay_s = 1.0;
  SimOperator op(cfg);
  pa10::State idle, busy;
  busy.phase = pa10::Phase::kPicking;
  busy.in_table_workspace = true;
  EXPECT_FALSE(op.update(5'000 * kMs, idle)) << "not asked";
  op.on_request(true, 0);
  EXPECT_FALSE(op.update(999 * kMs, idle));
  EXPECT_FALSE(op.update(1'000 * kMs, busy)) << "the PA10 is over the table";
  EXPECT_TRUE(op.update(1'020 * kMs, idle));
  EXPECT_FALSE(op.update(1'040 * kMs, idle));
  op.on_request(true, 1'500 * kMs);  // the same request again: the timer keeps running
  EXPECT_TRUE(op.update(2'020 * kMs, idle));
  cfg.enabled = false;
  SimOperator off(cfg);
  off.on_request(true, 0);
  EXPECT_FALSE(off.update(10'000 * kMs, idle));
}

// The table's goal return: a puck scored into the opponent's goal is back on the table, at rest at
// place_away, delay_s after the goal, with nobody asking; the ground-truth referee keeps the goal.
TEST(GoalReturn, PutsAScoredPuckBackOnTheTable) {
  physics::Simulation sim(sim_config(false));
  sim.reset(0.9, 0.0);
  sim.set_puck_state(physics::PuckState{0.9, 0.0, 0.0, 3.0, 0.0, 0.0});  // into the far goal
  Recording out;
  RunnerConfig rc = lock_step(TimeoutAction::kAdvance);
  rc.lab_operator.enabled = false;
  rc.goal_return.delay_s = 1.0;
  Runner runner(sim, rc, out, nullptr);
  runner.publish_initial();
  std::int64_t goal_ns = -1;
  while (runner.stats().goal_returns.load() == 0 && sim.time_ns() < 3'000 * kMs) {
    runner.lock_step_cycle(1 * kMs);
    if (goal_ns < 0 && out.truths.back().truth.events.outcome == physics::Outcome::kGoalAway)
      goal_ns = out.truths.back().truth.events.outcome_stamp_ns;
  }
  ASSERT_GE(goal_ns, 0) << "the puck never reached the goal";
  ASSERT_EQ(runner.stats().goal_returns.load(), 1u);
  EXPECT_NEAR(static_cast<double>(sim.time_ns() - goal_ns) * 1e-9, 1.0, 0.021);
  const auto& g = out.truths.back();
  EXPECT_TRUE(g.puck_on_table);
  EXPECT_EQ(g.event, Referee::kGoalOpponent) << "the episode's verdict stays";
  EXPECT_NEAR(g.truth.puck.x, 0.75, 1e-3);
  EXPECT_NEAR(g.truth.puck.y, -0.25, 1e-3);
  // Once per goal: the puck stays where the return left it.
  for (int k = 0; k < 100; ++k) runner.lock_step_cycle(1 * kMs);
  EXPECT_EQ(runner.stats().goal_returns.load(), 1u);
  EXPECT_EQ(runner.stats().operator_placements.load(), 0u);
}

TEST(GoalReturn, WaitsForThePa10AndIgnoresAPuckOffTheTable) {
  GoalReturnConfig cfg;
  cfg.delay_s = 1.0;
  GoalReturn ret(cfg);
  pa10::State idle, over;
  over.phase = pa10::Phase::kMovingToPick;
  over.in_table_workspace = true;
  physics::RefereeEvents ev;
  std::array<double, 2> place{};
  ev.outcome = physics::Outcome::kOffTable;  // a person must fetch it
  ev.outcome_stamp_ns = 0;
  EXPECT_FALSE(ret.update(5'000 * kMs, ev, idle, place));
  ev.outcome = physics::Outcome::kGoalHome;
  EXPECT_FALSE(ret.update(999 * kMs, ev, idle, place));
  EXPECT_FALSE(ret.update(1'000 * kMs, ev, over, place)) << "the PA10 is over the table";
  ASSERT_TRUE(ret.update(1'020 * kMs, ev, idle, place));
  EXPECT_DOUBLE_EQ(place[0], cfg.place_home[0]);
  EXPECT_DOUBLE_EQ(place[1], cfg.place_home[1]);
  EXPECT_FALSE(ret.update(1'040 * kMs, ev, idle, place)) << "once per goal";
  ev.outcome = physics::Outcome::kGoalAway;  // the next goal
  ev.outcome_stamp_ns = 9'000 * kMs;
  ASSERT_TRUE(ret.update(10'000 * kMs, ev, idle, place));
  EXPECT_DOUBLE_EQ(place[0], cfg.place_away[0]);
  cfg.enabled = false;
  GoalReturn off(cfg);
  EXPECT_FALSE(off.update(20'000 * kMs, ev, idle, place));
}

TEST(Referee, LatchesTheFirstEventUntilCleared) {
  RefereeTracker r;
  physics::GroundTruth g;
  g.puck.x = 0.5;
  g.puck.vx = -0.01;  // drifting back slowly: not a return
  EXPECT_EQ(r.update(g), Referee::kNone);
  g.puck.vx = -0.5;
  g.puck_held = true;
  EXPECT_EQ(r.update(g), Referee::kNone);
  g.puck_held = false;
  EXPECT_EQ(r.update(g), Referee::kReturned);
  g.events.outcome = physics::Outcome::kGoalHome;
  EXPECT_EQ(r.update(g), Referee::kReturned) << "the first event stays";
  r.clear();
  EXPECT_EQ(r.update(g), Referee::kGoalOwn);
  r.clear();
  g.events.outcome = physics::Outcome::kGoalAway;
  EXPECT_EQ(r.update(g), Referee::kGoalOpponent);
  r.clear();
  g.events.outcome = physics::Outcome::kOffTable;
  EXPECT_EQ(r.update(g), Referee::kOffTable);
  EXPECT_EQ(to_msg(Referee::kGoalOpponent), msgs::REFEREE_GOAL_OPPONENT);
  EXPECT_EQ(to_msg(Referee::kGoalOwn), msgs::REFEREE_GOAL_OWN);
  EXPECT_EQ(to_msg(Referee::kOffTable), msgs::REFEREE_PUCK_OFF_TABLE);
  EXPECT_EQ(to_msg(Referee::kReturned), msgs::REFEREE_PUCK_RETURNED);
  EXPECT_EQ(to_msg(Referee::kNone), msgs::REFEREE_NONE);

  physics::GroundTruth on;
  EXPECT_TRUE(puck_on_table(on));
  on.puck.x = 1.2;
  EXPECT_FALSE(puck_on_table(on));
}

TEST(Gripper, FollowsThePhases) {
  Pa10ServiceConfig cfg;
  GripperTrack g(cfg);
  pa10::State s;
  EXPECT_EQ(g.update(s), cfg.home_position);
  pa10::Command c;
  c.pick_x = 0.3;
  c.pick_y = 0.1;
  c.place_x = -0.6;
  c.place_y = -0.2;
  g.on_accepted(c);
  s.phase = pa10::Phase::kMovingToPick;
  s.phase_start_ns = 1;
  s.phase_progress = 0.5;
  auto p = g.update(s);
  EXPECT_NEAR(p[0], 0.5 * (cfg.home_position[0] + 0.3), 1e-12);
  EXPECT_NEAR(p[2], 0.5 * (cfg.home_position[2] + cfg.transit_height), 1e-12);
  s.phase_progress = 1.0;
  g.update(s);
  s.phase = pa10::Phase::kPicking;
  s.phase_start_ns = 2;
  s.phase_progress = 0.5;
  p = g.update(s);
  EXPECT_NEAR(p[0], 0.3, 1e-12);
  EXPECT_NEAR(p[2], cfg.grip_height, 1e-12);
  s.phase = pa10::Phase::kTransporting;
  s.phase_start_ns = 3;
  s.phase_progress = 1.0;
  p = g.update(s);
  EXPECT_NEAR(p[0], -0.6, 1e-12);
  EXPECT_NEAR(p[1], -0.2, 1e-12);
  msgs::Pa10State m;
  to_msg(Pa10Sample{5, s, p}, m);
  EXPECT_EQ(m.phase(), msgs::PA10_CARRYING);
  EXPECT_DOUBLE_EQ(m.gripper_position_m().x(), -0.6);
  EXPECT_EQ(m.header().stamp_ns(), 5);
}

TEST(BoundedQueue, DropsTheOldestOrWaits) {
  BoundedQueue<int> q(2);
  for (int i = 0; i < 3; ++i) ASSERT_TRUE(q.push(i, false));
  EXPECT_EQ(q.dropped(), 1u);
  int out = -1;
  ASSERT_TRUE(q.pop(out, std::chrono::milliseconds(10)));
  EXPECT_EQ(out, 1);
  ASSERT_TRUE(q.push(3, false));
  std::atomic<bool> pushed{false};
  std::thread t([&] {
    q.push(4, true);  // full: waits for a pop
    pushed = true;
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  EXPECT_FALSE(pushed.load());
  ASSERT_TRUE(q.pop(out, std::chrono::milliseconds(10)));
  t.join();
  EXPECT_TRUE(pushed.load());
  EXPECT_EQ(q.dropped(), 1u);
  for (int expected : {3, 4}) {
    ASSERT_TRUE(q.pop(out, std::chrono::milliseconds(10)));
    EXPECT_EQ(out, expected);
  }
  EXPECT_FALSE(q.pop(out, std::chrono::milliseconds(1)));
  q.close();
  EXPECT_FALSE(q.push(5, true));
}

TEST(ServiceConfig, LoadsTheShippedFileAndRejectsBadValues) {
  const std::string shipped = physics::default_config_dir() + "/service.yaml";
  const auto c = config::load_config_file<SimulatorServiceConfig>(shipped);
  EXPECT_EQ(c.clock.mode, "real_time");
  EXPECT_EQ(resolve_config_dir(c), std::filesystem::path(physics::default_config_dir()).lexically_normal().string());
  const auto sim = load_simulation_config(c);
  EXPECT_EQ(sim.profile.name, "nominal");

  const std::string bad = ::testing::TempDir() + "/sim_service_bad.yaml";
  const auto expect_error = [&](const std::string& text, const std::string& key) {
    std::ofstream(bad) << text;
    try {
      config::load_config_file<SimulatorServiceConfig>(bad);
      ADD_FAILURE() << "accepted: " << text;
    } catch (const config::ConfigError& e) {
      EXPECT_EQ(e.key(), key) << e.what();
    }
  };
  expect_error("clock: {mode: fast}\n", "clock.mode");
  expect_error("clock: {mode: real_time, time_scale: 2.0}\n", "clock.time_scale");
  expect_error("clock: {mode: scaled, time_scale: 0}\n", "clock.time_scale");
  expect_error("clock: {lock_step_on_timeout: wait}\n", "clock.lock_step_on_timeout");
  expect_error("initial_puck: [3.0, 0.0]\n", "initial_puck[0]");
  expect_error("camera: {queue_depth: 0}\n", "camera.queue_depth");
  expect_error("speed: 3\n", "speed");
  expect_error("operator: {delay_s: -1}\n", "operator.delay_s");
  expect_error("operator: {place: [1.2, 0.0]}\n", "operator.place[0]");
  EXPECT_TRUE(c.lab_operator.enabled);
  std::ofstream(bad) << "profile: nowhere\nconfig_dir: " << physics::default_config_dir() << "\n";
  const auto missing = config::load_config_file<SimulatorServiceConfig>(bad);
  EXPECT_THROW(load_simulation_config(missing), config::ConfigError);
}

}  // namespace
}  // namespace airhockey::simulator
