// The command timing: the action path's prediction of where a command starts, and the on-line
// identification of the command latency and the tracking lag (safety/command_timing.hpp).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include "physics/simulation.hpp"
#include "safety/action_path.hpp"
#include "safety/command_timing.hpp"
#include "safety/safety_config.hpp"
#include "sim_loop.hpp"

namespace airhockey::safety {
namespace {

constexpr double kPeriod = 0.02;

void print_profile(const CommandTimingEstimator& est, const char* what) {
  std::printf("%s: fit over the latency (best lag per latency), every 2 ms:", what);
  for (int i = 0; i < est.latency_hypotheses(); i += 4) {
    double best = 1e300;
    for (int k = 0; k < est.lag_hypotheses(); ++k) best = std::min(best, est.fit(i, k));
    std::printf(" %.1f:%.2e", i * est.config().latency_step_s * 1e3, best);
  }
  std::printf("\n");
}

// The in-process plant: driver + MuJoCo, commands every period computed at the published joint
// state of the boundary and sent at once; the plant's command delay and the driver's mode are
// what the estimator is not told. Random velocity commands within the driver's reach.
struct PlantRun {
  TimingEstimate estimate;
  double true_latency_s = 0.0;
};

PlantRun run_plant(const std::string& profile, double command_delay_s, robot_driver::CommandStart start, int periods,
                   std::uint64_t seed) {
  physics::SimulationConfig sc = physics::load_default_simulation_config(profile);
  sc.camera_enabled = false;
  sc.profile.robot.command_delay_s = command_delay_s;
  sc.driver.command_start = start;
  physics::Simulation sim(sc);
  CommandTimingConfig tc;
  CommandTimingEstimator est(tc, kPeriod);
  std::mt19937_64 rng(seed);
  const auto& lim = sc.driver.limits;
  JointArray v{}, target{};
  for (int p = 0; p < periods; ++p) {
    // A new random target every 10 periods; the command ramps towards it within the reach.
    if (p % 10 == 0)
      for (std::size_t i = 0; i < 7; ++i) {
        std::uniform_real_distribution<double> u(-0.4 * lim.velocity[i], 0.4 * lim.velocity[i]);
        target[i] = u(rng);
      }
    const physics::JointStateSample& js = sim.joint_state();
    // Keep away from the joint limits: head back towards home beyond 0.6 rad.
    JointArray before = v;
    for (std::size_t i = 0; i < 7; ++i) {
      double t = target[i];
      if (js.q[i] - sim.home_pose()[i] > 0.6) t = -std::abs(t);
      if (js.q[i] - sim.home_pose()[i] < -0.6) t = std::abs(t);
      const double step = 0.5 * 0.95 * lim.acceleration[i] * kPeriod;
      v[i] = std::clamp(t, v[i] - step, v[i] + step);
    }
    est.on_command(js.stamp_ns, before, v);
    sim.set_joint_velocity_command(v, sim.time_ns());
    for (int k = 0; k < 20; ++k) {
      sim.step();
      est.on_joint_state(sim.joint_state().stamp_ns, sim.joint_state().q);
    }
  }
  PlantRun r;
  r.estimate = est.estimate();
  print_profile(est, (profile + " delay " + std::to_string(command_delay_s * 1e3).substr(0, 4) + " ms").c_str());
  return r;
}

TEST(CommandTiming, IdentifiesADelayItWasNotToldOfOnArrival) {
  for (const char* profile : {"nominal", "real_world"})
  for (double d : {0.0, 0.003, 0.007, 0.012}) {
    const PlantRun r = run_plant(profile, d, robot_driver::CommandStart::kOnArrival, 400, 3);
    std::printf("%s, on_arrival, injected delay %.1f ms: identified %d, latency %.2f ms, lag %.1f ms, contrast %.2f, "
                "rms %.2e rad, %llu informative\n",
                profile, d * 1e3, r.estimate.identified, r.estimate.latency_s * 1e3, r.estimate.tracking_lag_s * 1e3,
                r.estimate.contrast, r.estimate.rms_error, static_cast<unsigned long long>(r.estimate.informative_samples));
    // The command is computed at the published joint state, which is the profile's joint-state
    // latency older than the plant: that is part of the latency from the stamp.
    const double expected = d + physics::load_default_simulation_config(profile).profile.sensors.joint_state_latency_s;
    EXPECT_TRUE(r.estimate.identified) << profile << " " << d;
    EXPECT_NEAR(r.estimate.latency_s, expected, 0.001) << profile << " " << d;
  }
}

TEST(CommandTiming, ANextSegmentDriverIsAPeriodLate) {
  for (const char* profile : {"nominal", "real_world"}) {
    const PlantRun r = run_plant(profile, 0.004, robot_driver::CommandStart::kNextSegment, 400, 4);
    std::printf("%s, next_segment, 4 ms delay: identified %d, latency %.2f ms, lag %.1f ms, contrast %.2f\n", profile,
                r.estimate.identified, r.estimate.latency_s * 1e3, r.estimate.tracking_lag_s * 1e3, r.estimate.contrast);
    // The command misses the boundary it was computed for and starts at the next one: a period
    // after the boundary's joint state (plus the joint-state latency).
    const double expected =
        kPeriod + physics::load_default_simulation_config(profile).profile.sensors.joint_state_latency_s;
    EXPECT_TRUE(r.estimate.identified) << profile;
    EXPECT_NEAR(r.estimate.latency_s, expected, 0.001) << profile;
  }
}


// The path's prediction of the start state is exact against the driver it models: a driver that
// takes commands at its next segment, with the command a whole period (or two) late, tracked
// perfectly. Random commands within the reach; the predicted start from q_ref at the command's
// stamp equals q_ref where the command starts.
struct NoDynamics : robot_driver::DynamicsModel {
  robot_driver::JointArray inverse_dynamics(const robot_driver::JointArray&) override { return {}; }
};

TEST(CommandTiming, ThePredictedStartIsWhereTheDriverStartsTheCommand) {
  for (int late : {0, 1, 2}) {
    SafetyConfig sc = default_config();
    sc.timing.identify = false;
    auto path = make_action_path(sc);
    ASSERT_TRUE(path->set_timing(late * kPeriod, 0.0));
    robot_driver::DriverConfig dc = physics::load_default_simulation_config("nominal").driver;
    dc.command_start = robot_driver::CommandStart::kNextSegment;  // a command late by whole periods
    robot_driver::RobotDriver driver(dc);
    NoDynamics dyn;
    const physics::JointArray home{0.0, 0.7, 0.0, -1.3, 0.0, 1.0, 0.0};
    driver.reset(home, 0);
    path->sync_reference(JointArray{});
    std::mt19937_64 rng(17 + static_cast<std::uint64_t>(late));
    std::vector<Eigen::VectorXd> predicted;  // for the command sent at period k: its start state
    std::vector<physics::JointArray> q_ref_at_boundary;
    const int periods = 400;
    std::int64_t t = 0;
    const std::int64_t tick = 1000000;
    std::vector<std::pair<std::int64_t, physics::JointArray>> in_flight;
    physics::JointArray q = home;
    for (int k = 0; k < periods; ++k) {
      q_ref_at_boundary.push_back(q);
      // The command of period k: from the reference model, within the reach and the limits.
      JointArray v{};
      for (std::size_t i = 0; i < 7; ++i) {
        const double step = path->config().reference_step[i];
        const double lim = 0.5 * path->config().reference_velocity_limit[i];
        std::uniform_real_distribution<double> u(-step, step);
        double target = path->reference()[i] + u(rng);
        // Stay near home: steer back beyond 0.5 rad.
        if (q[i] - home[i] > 0.5) target = path->reference()[i] - step;
        if (q[i] - home[i] < -0.5) target = path->reference()[i] + step;
        v[i] = std::clamp(target, -lim, lim);
      }
      Eigen::VectorXd qk(7), start(7);
      for (int i = 0; i < 7; ++i) qk[i] = q[static_cast<std::size_t>(i)];
      path->predict_start(qk, start);
      predicted.push_back(start);
      path->commanded(v);
      // It reaches the driver 4 ms into the period `late` periods on (0: at the boundary itself).
      in_flight.emplace_back(t + (late == 0 ? 0 : late * 20 * tick - 16 * tick), v);
      for (int n = 0; n < 20; ++n) {
        while (!in_flight.empty() && in_flight.front().first <= t) {
          driver.set_command(in_flight.front().second, t);
          in_flight.erase(in_flight.begin());
        }
        driver.update(t, q, JointArray{}, dyn);
        // The reference a tick on (the segment is quadratic in time: exact), the next tick's start.
        const auto& st = driver.status();
        for (std::size_t i = 0; i < 7; ++i)
          q[i] = st.q_ref[i] + st.qd_ref[i] * 1e-3 + 0.5 * st.qdd_ref[i] * 1e-6;
        t += tick;
      }
    }
    double worst = 0.0;
    for (int k = 0; k + late < periods; ++k)
      for (int i = 0; i < 7; ++i)
        worst = std::max(worst, std::abs(predicted[static_cast<std::size_t>(k)][i] -
                                         q_ref_at_boundary[static_cast<std::size_t>(k + late)][static_cast<std::size_t>(i)]));
    std::printf("command %d period(s) late: largest error of the predicted start %.2e rad over %d commands "
                "(position clamps %llu, acceleration clamps %llu)\n",
                late, worst, periods - late, static_cast<unsigned long long>(driver.status().position_clamps),
                static_cast<unsigned long long>(driver.status().acceleration_clamps));
    EXPECT_LT(worst, 1e-9) << late;
  }
}

// The safety controller learns the real-world profile's timing from random episodes and predicts
// with it; until then it predicts with the configured assumption. The command is computed at the
// published joint state, 2 ms old, and reaches the driver 4 ms after the boundary: the shipped
// driver (on arrival) starts it then, 6 ms after its stamp; a driver that waits for its next
// segment a period after the boundary, 22 ms after its stamp. Both are tested.
TEST(CommandTiming, TheControllerIdentifiesTheRealWorldTimingFromItsOwnCommands) {
  for (const auto start : {robot_driver::CommandStart::kOnArrival, robot_driver::CommandStart::kNextSegment}) {
  physics::SimulationConfig sim = physics::load_default_simulation_config("real_world");
  sim.camera_enabled = false;
  sim.driver.command_start = start;
  const double expected = (start == robot_driver::CommandStart::kOnArrival ? sim.profile.robot.command_delay_s : kPeriod) +
                          sim.profile.sensors.joint_state_latency_s;
  const SafetyConfig sc = default_config();
  testing::SimLoop loop(sim, sc, 5);
  EXPECT_EQ(loop.safety().status().command_latency_s, sc.timing.latency_s);
  EXPECT_FALSE(loop.safety().status().timing_identified);
  EXPECT_EQ(loop.safety().action_path().command_latency_s(), sc.timing.latency_s);
  int episodes = 0;
  double worst = -1e9;
  while (episodes < 20) {
    const auto r = loop.random_episode(loop.random_start(), 150, 1e-4);
    worst = std::max(worst, r.max_true_constraint);
    ++episodes;
    if (loop.safety().status().timing_identified && episodes >= 4) break;
  }
  const Status& st = loop.safety().status();
  std::printf("driver %s: identified after %d random episodes: latency %.2f ms (expected %.1f), lag %.1f ms, contrast "
              "%.2f, %llu informative joint states; largest true constraint value meanwhile %+.2e\n",
              robot_driver::to_string(start), episodes, st.command_latency_s * 1e3, expected * 1e3,
              st.tracking_lag_s * 1e3, st.timing.contrast, static_cast<unsigned long long>(st.timing.informative_samples),
              worst);
  ASSERT_TRUE(st.timing_identified);
  EXPECT_NEAR(st.command_latency_s, expected, 0.001);
  EXPECT_EQ(loop.safety().action_path().command_latency_s(), st.command_latency_s);
  EXPECT_NE(st.mode, Mode::fault);
  }
}

// A robot that takes commands later than the bound: the controller refuses to run, saying why.
TEST(CommandTiming, TheControllerRefusesATimingBeyondItsBound) {
  physics::SimulationConfig sim = physics::load_default_simulation_config("real_world");
  sim.camera_enabled = false;
  sim.driver.command_start = robot_driver::CommandStart::kNextSegment;  // 22 ms from the stamp
  SafetyConfig sc = default_config();
  sc.timing.latency_s = 0.01;
  sc.timing.max_latency_s = 0.015;  // 22 ms is beyond it
  testing::SimLoop loop(sim, sc, 6);
  // The loop clears a fault at an episode's end: the reason is read while it lasts.
  std::string reason;
  loop.trace = [&](std::int64_t, double, int, double, const Command&) {
    if (reason.empty() && loop.safety().status().mode == Mode::fault) reason = loop.safety().status().fault_reason;
  };
  for (int e = 0; e < 20 && reason.empty(); ++e) loop.random_episode(loop.random_start(), 150, 1e-4);
  std::printf("refused: %s\n", reason.c_str());
  EXPECT_NE(reason.find("command timing beyond its bounds"), std::string::npos) << reason;
  EXPECT_NE(reason.find("max_latency_s"), std::string::npos) << reason;
}

}  // namespace
}  // namespace airhockey::safety
