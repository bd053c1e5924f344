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

}  // namespace
}  // namespace airhockey::safety
