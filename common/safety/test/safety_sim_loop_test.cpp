// The safety controller in closed loop with the simulated lab in one process (physics::Simulation:
// MuJoCo iiwa + robot driver at 1 kHz), wired as the services are over DDS. The complement of the
// DDS closed-loop test: same controller code, no transport.
#include <gtest/gtest.h>

#include <cstdio>

#include "sim_loop.hpp"

namespace airhockey::safety {
namespace {

physics::SimulationConfig sim_config(const std::string& profile) {
  auto c = physics::load_default_simulation_config(profile);
  c.camera_enabled = false;
  return c;
}

// Uniformly random actions (every component uniform in +-its velocity limit, new each step),
// nominal profile, exact velocity model. Such actions ask for about 3 x the driver's acceleration
// limit, which truncates them per joint: the velocity model of ATACOM no longer holds while it
// brakes, and the mallet overshoots its height band by up to ~1.4 cm (docs/safety.md). The stated
// tolerance is therefore the fault threshold: the true state never passes it, no fault latches.
constexpr double kTolerance = 0.02;  // [rad or m]

TEST(SafetySimLoop, RandomActionsExactModelStaySafe) {
  testing::SimLoop loop(sim_config("nominal"), default_config(), 11);
  const int episodes = 20, steps = 500;
  int violated = 0, faults = 0;
  double largest = -1e9;
  int row = -1;
  std::uint64_t fallback = 0, total = 0;
  for (int e = 0; e < episodes; ++e) {
    const auto r = loop.random_episode(loop.random_start(), steps, kTolerance);
    if (r.violated) ++violated;
    if (r.fault) ++faults;
    if (r.max_true_constraint > largest) {
      largest = r.max_true_constraint;
      row = r.max_row;
    }
    fallback += r.fallback_steps;
    total += r.steps;
  }
  const auto& st = loop.safety().status();
  std::printf("%d episodes x %d steps: largest true constraint %+.3e (%s), %d episodes above %.0e, faults %d, "
              "fallback commands %llu of %llu, service-side violations %llu, largest measured %+.3e\n",
              episodes, steps, largest, airhockey_constraints::row_name(row).c_str(), violated, kTolerance, faults,
              static_cast<unsigned long long>(fallback), static_cast<unsigned long long>(total),
              static_cast<unsigned long long>(st.violations_total), st.max_constraint_total);
  EXPECT_EQ(violated, 0);
  EXPECT_EQ(faults, 0);
  EXPECT_LT(largest, kTolerance);
}

TEST(SafetySimLoop, HomingFromRandomReachablePoses) {
  testing::SimLoop loop(sim_config("nominal"), default_config(), 5);
  const int poses = 10;
  int reached = 0, worst_periods = 0;
  double largest = -1e9;
  for (int i = 0; i < poses; ++i) {
    testing::EpisodeResult r;
    const int periods = loop.home_from(loop.random_start(), 1500, r, kTolerance);
    if (periods > 0) ++reached;
    worst_periods = std::max(worst_periods, periods);
    largest = std::max(largest, r.max_true_constraint);
    EXPECT_GT(periods, 0) << "pose " << i << " mode " << to_string(loop.safety().status().mode) << " "
                          << loop.safety().status().fault_reason;
    EXPECT_FALSE(r.violated) << "pose " << i << " " << r.max_true_constraint;
    const auto q = loop.sim().physics().robot_state().q;
    for (int j = 0; j < 7; ++j)
      EXPECT_NEAR(q[static_cast<std::size_t>(j)], loop.safety().home_position()[static_cast<std::size_t>(j)], 0.02);
    EXPECT_TRUE(loop.sim().iiwa_at_home());
  }
  std::printf("homing: %d of %d random poses reached home, slowest %d periods (%.1f s), largest true constraint %+.3e\n",
              reached, poses, worst_periods, worst_periods * 0.02, largest);
}

}  // namespace
}  // namespace airhockey::safety
