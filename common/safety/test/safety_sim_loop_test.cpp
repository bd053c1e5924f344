// The safety controller in closed loop with the simulated lab in one process (physics::Simulation:
// MuJoCo iiwa + robot driver at 1 kHz), wired as the services are over DDS. The complement of the
// DDS closed-loop test: same controller code, no transport.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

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
// limit; the acceleration-aware action path (safety/action_path.hpp) scales the tangential part
// into what the driver can reach and keeps the command within one period of the contraction
// command. History of the largest value in process: 1.16 cm without the scaling (1.37 cm over
// DDS), 1.4-3.5 mm with the first version of it, 0.3-0.7 mm since the braking command follows a
// straight line in velocity space and the speed stays within a T of the drift command, and below
// zero (-8.1e-4 random, -1.2e-4 to -4.2e-4 pushes, 2026-12-24) since ATACOM's rows are tightened by
// the residual margin. The bound is the project's goal, 1 mm, as for the DDS loop
// (docs/safety.md). A violation is a value above the service's violation tolerance (1e-4).
constexpr double kTolerance = 1e-3;  // [rad or m]
constexpr double kViolation = 1e-4;   // guards.violation_tolerance

TEST(SafetySimLoop, RandomActionsExactModelStaySafe) {
  testing::SimLoop loop(sim_config("nominal"), default_config(), 11);
  const int episodes = 20, steps = 500;
  int violated = 0, faults = 0, above_violation = 0;
  double largest = -1e9;
  int row = -1;
  std::uint64_t fallback = 0, total = 0;
  for (int e = 0; e < episodes; ++e) {
    const auto r = loop.random_episode(loop.random_start(), steps, kTolerance);
    if (r.violated) ++violated;
    if (r.max_true_constraint > kViolation) ++above_violation;
    if (r.fault) ++faults;
    if (r.max_true_constraint > largest) {
      largest = r.max_true_constraint;
      row = r.max_row;
    }
    fallback += r.fallback_steps;
    total += r.steps;
  }
  const auto& st = loop.safety().status();
  std::printf("%d episodes x %d steps: largest true constraint %+.3e (%s), %d episodes above %.0e, violation rate "
              "(true value above %.0e) %.2f, faults %d, fallback commands %llu of %llu, service-side violations %llu, "
              "largest measured %+.3e, driver-model resyncs %llu\n",
              episodes, steps, largest, airhockey_constraints::row_name(row).c_str(), violated, kTolerance, kViolation,
              static_cast<double>(above_violation) / episodes, faults,
              static_cast<unsigned long long>(fallback), static_cast<unsigned long long>(total),
              static_cast<unsigned long long>(st.violations_total), st.max_constraint_total,
              static_cast<unsigned long long>(st.reference_resyncs));
  // In process the driver model is exact: it never disagrees with the plant by 3 periods' reach.
  EXPECT_EQ(st.reference_resyncs, 0u);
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

// Policies that push persistently, as a learned one does, instead of averaging out as uniform
// noise does: (1) one full-magnitude action held for the whole episode, which drives the arm into
// a bound and keeps pushing; (2) two full-magnitude actions alternating every period, the pattern
// a pre-trained policy settled into (it took the mallet 5.3 mm out of its band when the braking
// command was the drift command itself, cut joint by joint by the driver); (3) a full action
// whose sign flips every 2-25 periods (bang-bang into and out of bounds). The same 5 mm
// tolerance as the random-action loop.
TEST(SafetySimLoop, PersistentPushingPoliciesStaySafe) {
  testing::SimLoop loop(sim_config("nominal"), default_config(), 29);
  const int per_kind = 25, steps = 500;
  const char* kinds[] = {"held", "alternating", "bang-bang"};
  const testing::SimLoop::Push pushes[] = {testing::SimLoop::Push::held, testing::SimLoop::Push::alternating,
                                           testing::SimLoop::Push::bang_bang};
  double overall = -1e9;
  for (int kind = 0; kind < 3; ++kind) {
    int above_violation = 0, faults = 0, row = -1;
    double largest = -1e9;
    for (int e = 0; e < per_kind; ++e) {
      const auto r = loop.push_episode(loop.random_start(), steps, kTolerance, pushes[kind]);
      if (r.max_true_constraint > kViolation) ++above_violation;
      if (r.fault) ++faults;
      if (r.max_true_constraint > largest) {
        largest = r.max_true_constraint;
        row = r.max_row;
      }
      EXPECT_LT(r.max_true_constraint, kTolerance) << kinds[kind] << " episode " << e;
      EXPECT_FALSE(r.fault) << kinds[kind] << " episode " << e;
    }
    std::printf("%s pushes, %d episodes x %d steps: largest true constraint %+.3e (%s), %d episodes above %.0e, "
                "faults %d\n",
                kinds[kind], per_kind, steps, largest, row >= 0 ? airhockey_constraints::row_name(row).c_str() : "-",
                above_violation, kViolation, faults);
    overall = std::max(overall, largest);
  }
  EXPECT_LT(overall, kTolerance);
}

// Homing from the poses random episodes leave (the arm may still be moving): the DDS campaign's
// case, in process through the same controller.
TEST(SafetySimLoop, HomingAfterRandomEpisodes) {
  testing::SimLoop loop(sim_config("nominal"), default_config(), 23);
  const int episodes = 30;
  int reached = 0, worst_periods = 0;
  double largest = -1e9, start_largest = -1e9, worst_added = -1e9;
  for (int i = 0; i < episodes; ++i) {
    testing::EpisodeResult r;
    const auto e = loop.random_episode(loop.random_start(), 500, kTolerance);
    ASSERT_FALSE(e.fault);
    // As the DDS coordinator does: STOP, the service idles (holds) until the arm is at rest,
    // then HOME from wherever the episode left it.
    testing::EpisodeResult idle, rest;
    for (int p = 0; p < 24; ++p) loop.run_period(idle, kTolerance);
    loop.run_period(rest, kTolerance);  // where the arm rests when HOME comes
    const int periods = loop.home_here(1500, r, kTolerance);
    start_largest = std::max(start_largest, rest.max_true_constraint);
    const std::uint32_t homing_violations = loop.safety().status().violations_episode;
    const auto& st = loop.safety().status();
    if (periods > 0) ++reached;
    else {
      std::printf("pose %d: not home, mode %s (%s); q =", i, to_string(st.mode), st.fault_reason.c_str());
      for (double x : loop.sim().physics().robot_state().q) std::printf(" %.3f", x);
      std::printf("; home =");
      for (double x : loop.safety().home_position()) std::printf(" %.3f", x);
      std::printf("\n");
      if (st.mode == Mode::fault) loop.safety().on_episode_control(EpisodeCommand::clear_fault, 0);
      else loop.safety().on_episode_control(EpisodeCommand::stop, 0);
    }
    worst_periods = std::max(worst_periods, periods);
    largest = std::max(largest, r.max_true_constraint);
    EXPECT_GT(periods, 0) << "after episode " << i;
    // Homing from a rest: random episodes often end with the arm resting on a bound (up to ~0.9
    // mm over it). Homing's slack floor (homing.escape_slack_rate) moves the resting row inwards
    // first, so homing adds nothing above the violation tolerance (up to 0.3 mm without it).
    const double added = r.max_true_constraint - std::max(0.0, rest.max_true_constraint);
    worst_added = std::max(worst_added, added);
    EXPECT_LT(added, kViolation) << "after episode " << i << ", resting at " << rest.max_true_constraint;
    if (rest.max_true_constraint < -1e-3) {
      EXPECT_LT(r.max_true_constraint, kViolation) << "after episode " << i;
      EXPECT_EQ(homing_violations, 0u) << "after episode " << i;
    }
    const auto q = loop.sim().physics().robot_state().q;
    for (int j = 0; j < 7; ++j)
      EXPECT_NEAR(q[static_cast<std::size_t>(j)], loop.safety().home_position()[static_cast<std::size_t>(j)], 0.02);
  }
  std::printf("homing after random episodes: %d of %d reached home, slowest %d periods (%.1f s), largest true constraint "
              "while homing %+.3e (violation above %.0e), largest where homing started %+.3e, largest added by "
              "homing %+.3e\n",
              reached, episodes, worst_periods, worst_periods * 0.02, largest, kViolation, start_largest, worst_added);
}

// Homing from where held pushes leave the arm: against its bounds (a joint on its limit, the
// mallet on the edge of its box or band), at rest, on both profiles. A learned policy that falls
// apart ends its episodes there; on the real-world profile the joints' friction eats a slow
// escape. Every such rest must home within the service's homing timeout.
TEST(SafetySimLoop, HomingFromRestsOnTheBounds) {
  for (const char* profile : {"nominal", "real_world"}) {
    testing::SimLoop loop(sim_config(profile), default_config(), 31);
    const int episodes = 24;
    const int max_periods = static_cast<int>(loop.safety().config().homing.timeout_s / 0.02) - 10;
    int reached = 0, on_bound = 0, worst_periods = 0;
    double largest_added = -1e9;
    for (int i = 0; i < episodes; ++i) {
      const auto e = loop.push_episode(loop.random_start(), 150, kTolerance, testing::SimLoop::Push::held);
      ASSERT_FALSE(e.fault) << profile << " episode " << i;
      testing::EpisodeResult idle, rest, r;
      for (int p = 0; p < 24; ++p) loop.run_period(idle, kTolerance);
      loop.run_period(rest, kTolerance);
      if (rest.max_true_constraint > -1e-3) ++on_bound;
      const int periods = loop.home_here(max_periods, r, kTolerance);
      const auto& st = loop.safety().status();
      if (periods > 0) {
        ++reached;
      } else {
        std::printf("%s pose %d: not home after %d periods, mode %s (%s), resting at %+.3e (%s); q =", profile, i,
                    max_periods, to_string(st.mode), st.fault_reason.c_str(), rest.max_true_constraint,
                    rest.max_row >= 0 ? airhockey_constraints::row_name(rest.max_row).c_str() : "-");
        for (double x : loop.sim().physics().robot_state().q) std::printf(" %.3f", x);
        std::printf("\n");
        if (st.mode == Mode::fault) loop.safety().on_episode_control(EpisodeCommand::clear_fault, 0);
        else loop.safety().on_episode_control(EpisodeCommand::stop, 0);
      }
      worst_periods = std::max(worst_periods, periods);
      largest_added = std::max(largest_added, r.max_true_constraint - std::max(0.0, rest.max_true_constraint));
      EXPECT_GT(periods, 0) << profile << " after episode " << i;
      // The slack floor moves a resting row inwards before the arm leaves: homing adds nothing
      // above the violation tolerance to where the arm rested (3e-4 without the floor).
      EXPECT_LT(r.max_true_constraint - std::max(0.0, rest.max_true_constraint), kViolation) << profile << " episode " << i;
    }
    std::printf("%s: homing from held-push rests: %d of %d home (%d of them within 1 mm of a bound), slowest %d "
                "periods (%.1f s), largest added by homing %+.3e\n",
                profile, reached, episodes, on_bound, worst_periods, worst_periods * 0.02, largest_added);
  }
}

}  // namespace
}  // namespace airhockey::safety
