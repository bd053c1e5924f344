// safety::ActionPath, the one action -> safe velocity step of the safety service and the hitting
// environment: the filter, the zero-tangent fallback, the acceleration-aware scaling and the
// driver reference model, each checked against an independent computation over random inputs.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <random>

#include "airhockey_constraints/airhockey_constraints.hpp"
#include "atacom/constraint_set.hpp"
#include "safety/action_path.hpp"
#include "safety/safety_controller.hpp"

namespace airhockey::safety {
namespace {

struct Fixture {
  SafetyConfig cfg = default_config();
  JointArray limit{}, step{}, ref_limit{};
  ActionPathConfig pc;
  Fixture() {
    for (int i = 0; i < kNumJoints; ++i) {
      const auto u = static_cast<std::size_t>(i);
      limit[u] = cfg.nominal.constraints.atacom.velocity_limit[u];
      step[u] = cfg.nominal.acceleration_per_velocity * limit[u] * cfg.control_period_s;
      ref_limit[u] = cfg.nominal.reference_velocity_scale * limit[u];
    }
    pc.filter_ratio = cfg.action_filter_ratio;
    pc.velocity_limit = limit;
    pc.reference_step = step;
    pc.reference_velocity_limit = ref_limit;
    pc.braking_acceleration_scale = cfg.nominal.braking_acceleration_scale;  // the shipped 0.75
  }
  ActionPath make(bool aware, ReachRule rule = ReachRule::drift_cap) const {
    ActionPathConfig c = pc;
    c.acceleration_aware = aware;
    c.reach_rule = rule;
    return ActionPath(airhockey_constraints::make_controller(cfg.nominal.constraints), c);
  }
  /// The same path with another acceleration model: a_max,i = accel_per_velocity x v_max,i.
  ActionPath make(bool aware, ReachRule rule, double accel_per_velocity) const {
    ActionPathConfig c = pc;
    c.acceleration_aware = aware;
    c.reach_rule = rule;
    for (std::size_t u = 0; u < 7; ++u) c.reference_step[u] = accel_per_velocity * limit[u] * cfg.control_period_s;
    return ActionPath(airhockey_constraints::make_controller(cfg.nominal.constraints), c);
  }
};

TEST(ActionPath, FilterIsTheSharedActionFilterAndResetsOnFallback) {
  Fixture f;
  ActionPath p = f.make(true);
  observation::ActionFilter reference(f.cfg.action_filter_ratio);
  const SafetyController home(f.cfg);
  Eigen::VectorXd q(7);
  for (int i = 0; i < 7; ++i) q[i] = home.home_position()[static_cast<std::size_t>(i)];
  JointArray v{};
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int k = 0; k < 50; ++k) {
    observation::ActionVector a{};
    for (auto& x : a) x = u(rng);
    const PathResult r = p.map_action(q, a, v);
    ASSERT_EQ(r.outcome, PathOutcome::mapped);
    reference.apply(a);
    for (std::size_t i = 0; i < 7; ++i) EXPECT_DOUBLE_EQ(p.filter().state()[i], reference.state()[i]);
  }
  observation::ActionVector bad{};
  bad[3] = std::numeric_limits<double>::quiet_NaN();
  const PathResult r = p.map_action(q, bad, v);
  EXPECT_EQ(r.outcome, PathOutcome::invalid);
  for (std::size_t i = 0; i < 7; ++i) {
    EXPECT_EQ(p.filter().state()[i], 0.0);
    EXPECT_EQ(v[i], 0.0);
  }
}

// The residual margin: each row's largest recent one-period prediction error (measured at the next
// command), forgotten by e every residual_margin_periods, an error above residual_margin_max left
// out as a jump; ATACOM's rows tightened by min(scale x margin, max) for the learner's steps, never
// for homing, whose commands equal those of a path without the margin.
TEST(ActionPath, ResidualMarginTightensTheLearnersRowsWithinItsBound) {
  Fixture f;
  ActionPathConfig c = f.pc;
  c.acceleration_aware = true;
  c.reach_rule = ReachRule::braking_distance;
  c.residual_margin_periods = 50.0;
  c.residual_margin_scale = 3.0;
  c.residual_margin_max = 0.005;
  ActionPathConfig bad = c;
  bad.residual_margin_periods = 0.0;
  EXPECT_THROW(ActionPath(airhockey_constraints::make_controller(f.cfg.nominal.constraints), bad), std::invalid_argument);
  bad = c;
  bad.residual_margin_max = 0.0;
  EXPECT_THROW(ActionPath(airhockey_constraints::make_controller(f.cfg.nominal.constraints), bad), std::invalid_argument);
  ActionPath p(airhockey_constraints::make_controller(f.cfg.nominal.constraints), c);
  ActionPathConfig c_off = c;
  c_off.residual_margin_scale = 0.0;  // the same margin, ATACOM not tightened
  ActionPath off(airhockey_constraints::make_controller(f.cfg.nominal.constraints), c_off);

  const SafetyController home(f.cfg);
  Eigen::VectorXd q(7);
  for (int i = 0; i < 7; ++i) q[i] = home.home_position()[static_cast<std::size_t>(i)];
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> ua(-1.0, 1.0), noise(-2e-3, 2e-3);
  JointArray v{}, v_off{};
  Eigen::VectorXd previous = p.residual_margin();
  double largest = 0.0;
  int tightened_steps = 0;
  for (int k = 0; k < 400; ++k) {
    observation::ActionVector a{};
    for (auto& x : a) x = 0.3 * ua(rng);
    const PathResult r = p.map_action(q, a, v);
    ASSERT_NE(r.outcome, PathOutcome::invalid) << k;
    // The margin never falls faster than its memory, and never holds an error above the bound.
    const Eigen::VectorXd& m = p.residual_margin();
    for (int row = 0; row < m.size(); ++row) {
      ASSERT_GE(m[row], std::exp(-1.0 / c.residual_margin_periods) * previous[row] - 1e-15) << k << " row " << row;
      ASSERT_LE(m[row], c.residual_margin_max) << k << " row " << row;
      ASSERT_DOUBLE_EQ(p.row_tightening()[row], std::min(c.residual_margin_scale * m[row], c.residual_margin_max));
      largest = std::max(largest, p.row_tightening()[row]);
    }
    if (p.row_tightening().maxCoeff() > 0.0) ++tightened_steps;
    previous = m;
    p.commanded(v);
    // The plant: the command with a tracking error the model does not know; every 100 periods a
    // jump (a pose set from outside), which must not enter the margin.
    for (int i = 0; i < 7; ++i) q[i] += 0.02 * v[static_cast<std::size_t>(i)] + noise(rng);
    if (k % 100 == 99) q[0] += 0.3;
  }
  std::printf("residual margin: largest tightening %.3e over 400 steps, %d steps tightened\n", largest, tightened_steps);
  EXPECT_GT(tightened_steps, 300);
  EXPECT_GT(largest, 1e-4);

  // Homing: the same history in both paths (same measured states, same commands sent), then the
  // same homing command, bit for bit: neither ATACOM nor (B) uses the margin there.
  JointArray desired{};
  for (std::size_t i = 0; i < 7; ++i) desired[i] = 0.2 * f.limit[i] * (i % 2 == 0 ? 1.0 : -1.0);
  for (int k = 0; k < 50; ++k) {
    observation::ActionVector a{};
    for (auto& x : a) x = 0.3 * ua(rng);
    p.map_action(q, a, v);
    off.map_action(q, a, v_off);
    p.commanded(v);
    off.commanded(v);
    for (int i = 0; i < 7; ++i) q[i] += 0.02 * v[static_cast<std::size_t>(i)] + noise(rng);
  }
  ASSERT_EQ(p.residual_margin(), off.residual_margin());
  ASSERT_GT(p.residual_margin().maxCoeff(), 0.0);
  p.map_velocity(q, desired, f.limit, v);
  off.map_velocity(q, desired, f.limit, v_off);
  for (std::size_t i = 0; i < 7; ++i) EXPECT_EQ(v[i], v_off[i]) << i;
  // A learner's step there is tightened: a different command.
  observation::ActionVector a{};
  a.fill(0.5);
  p.map_action(q, a, v);
  off.map_action(q, a, v_off);
  double diff = 0.0;
  for (std::size_t i = 0; i < 7; ++i) diff = std::max(diff, std::abs(v[i] - v_off[i]));
  EXPECT_GT(diff, 0.0);
}

TEST(ActionPath, ReferenceModelFollowsTheDriversLimits) {
  Fixture f;
  ActionPath p = f.make(true);
  JointArray big{};
  for (std::size_t i = 0; i < 7; ++i) big[i] = 10.0 * f.limit[i];
  for (int k = 1; k <= 10; ++k) {
    p.commanded(big);
    for (std::size_t i = 0; i < 7; ++i)
      EXPECT_NEAR(p.reference()[i], std::min(k * f.step[i], f.ref_limit[i]), 1e-12) << k << " " << i;
  }
  JointArray nan{};
  nan.fill(std::numeric_limits<double>::quiet_NaN());
  p.commanded(nan);  // a non-finite command is a zero command for the model
  for (std::size_t i = 0; i < 7; ++i) EXPECT_TRUE(std::isfinite(p.reference()[i]));
}

// Rank loss: the zero-tangent command is u_drift alone, and it follows the same braking rule as a
// mapped step when u_drift is out of reach of the driver reference (straight line from v_ref).
TEST(ActionPath, ZeroTangentCommandBrakesAlongTheLineWhenOutOfReach) {
  Fixture f;
  f.cfg.nominal.constraints.atacom.rank_threshold = 0.9;  // J_u at home counts as rank-deficient
  ActionPath p = f.make(true);
  const SafetyController home(default_config());
  Eigen::VectorXd q(7), a = Eigen::VectorXd::Constant(7, 0.3);
  for (int i = 0; i < 7; ++i) q[i] = home.home_position()[static_cast<std::size_t>(i)];
  JointArray v_ref{}, v{};
  for (std::size_t i = 0; i < 7; ++i) v_ref[i] = (i % 2 == 0 ? 0.9 : -0.6) * f.ref_limit[i];
  p.sync_reference(v_ref);
  const PathResult r = p.map_tangent(q, a, v);
  ASSERT_EQ(r.outcome, PathOutcome::zero_tangent);
  ASSERT_TRUE(r.drift_unreachable);
  ASSERT_GT(r.brake_fraction, 0.0);
  ASSERT_LT(r.brake_fraction, 1.0);
  double excess = -1e9;
  for (int i = 0; i < 7; ++i) {
    const auto u = static_cast<std::size_t>(i);
    EXPECT_NEAR(v[u], v_ref[u] + r.brake_fraction * (p.drift_command()[i] - v_ref[u]), 1e-12) << i;
    excess = std::max(excess, std::abs(v[u] - v_ref[u]) - f.step[u]);
  }
  EXPECT_NEAR(excess, 0.0, 1e-12) << "one joint on its reach, none beyond";
  // Within reach: u_drift itself.
  p.sync_reference(JointArray{});
  const PathResult r2 = p.map_tangent(q, a, v);
  ASSERT_EQ(r2.outcome, PathOutcome::zero_tangent);
  EXPECT_FALSE(r2.drift_unreachable);
  for (int i = 0; i < 7; ++i) EXPECT_NEAR(v[static_cast<std::size_t>(i)], p.drift_command()[i], 1e-15);
}

// drift_cap (the 2026-12-12 rule, kept for comparison) below; braking_distance (the default) after.
// The scaled command against an independent computation: u_full from a path without the scaling,
// u_drift from a separate zero-action step; u must be u_drift + s (u_full - u_drift) with the
// largest s in [0, 1] that keeps every joint within one period's reach of v_ref and of u_drift,
// or, with u_drift out of reach of v_ref, v_ref + f (u_drift - v_ref) with the largest reachable f.
TEST(ActionPath, AccelerationAwareScalingIsTheLargestReachableTangentialScale) {
  Fixture f;
  ActionPath aware = f.make(true), plain = f.make(false), zero = f.make(false);
  const SafetyController home(f.cfg);
  std::mt19937_64 rng(17);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Eigen::VectorXd q(7), a(7);
  int samples = 0, scaled = 0, unreachable = 0, skipped = 0, reachable = 0, minimax = 0;
  double worst_drift_error = 0.0, worst_reach_excess = -1e9, worst_param_error = 0.0, worst_brake_error = 0.0;
  const int n = 20000;
  for (int k = 0; k < n; ++k) {
    for (int i = 0; i < 7; ++i) {
      const auto ui = static_cast<std::size_t>(i);
      q[i] = home.home_position()[ui] + 0.3 * u(rng);
      a[i] = 0.8 * f.limit[ui] * u(rng);
    }
    // The driver's reference near the drift command: within reach of it in ~28 % of the samples.
    JointArray v{}, v_full{}, v_drift{}, v_ref{};
    const PathResult rz = zero.map_zero(q, v_drift);
    // (A driver's reference never exceeds its own velocity limit.)
    for (std::size_t i = 0; i < 7; ++i)
      v_ref[i] = std::clamp(v_drift[i] + 1.2 * f.step[i] * u(rng), -f.ref_limit[i], f.ref_limit[i]);
    aware.sync_reference(v_ref);
    const PathResult r = aware.map_tangent(q, a, v);
    const PathResult rf = plain.map_tangent(q, a, v_full);
    ASSERT_EQ(r.outcome, rf.outcome);
    for (std::size_t i = 0; i < 7; ++i) {
      ASSERT_TRUE(std::isfinite(v[i]));
      ASSERT_LE(std::abs(v[i]), f.limit[i]);
    }
    if (r.outcome != PathOutcome::mapped || rz.outcome != PathOutcome::mapped) {
      ++skipped;
      continue;
    }
    ++samples;
    // The drift part from the same step equals a separate zero-action solve.
    for (int i = 0; i < 7; ++i)
      worst_drift_error = std::max(worst_drift_error, std::abs(aware.drift_command()[i] - v_drift[static_cast<std::size_t>(i)]));
    const double s = r.acceleration_scale;
    ASSERT_GE(s, 0.0);
    ASSERT_LE(s, 1.0);
    if (s < 1.0) ++scaled;
    bool clamped = false;
    for (std::size_t i = 0; i < 7; ++i) clamped = clamped || std::abs(v_full[i]) >= f.limit[i];
    if (r.drift_unreachable) {
      // No tangential part; the command brakes along the line from v_ref to u_drift, by the
      // largest fraction that every joint reaches (one joint on its reach).
      ++unreachable;
      EXPECT_EQ(s, 0.0) << k;
      ASSERT_GT(r.brake_fraction, 0.0);
      ASSERT_LT(r.brake_fraction, 1.0);
      double excess = -1e9;
      for (std::size_t i = 0; i < 7; ++i) {
        worst_brake_error = std::max(
            worst_brake_error, std::abs(v[i] - (v_ref[i] + r.brake_fraction * (v_drift[i] - v_ref[i]))));
        excess = std::max(excess, std::abs(v[i] - v_ref[i]) - f.step[i]);
      }
      worst_reach_excess = std::max(worst_reach_excess, excess);
      EXPECT_NEAR(excess, 0.0, 1e-9) << k;
      continue;
    }
    EXPECT_EQ(r.brake_fraction, 1.0);
    if (clamped) continue;
    // Reachable: u = u_drift + s (u_full - u_drift), every joint within a T of v_ref (reached
    // this period) and of u_drift (u_drift reachable next period), and s the largest such (some
    // joint sits on one of the two when s < 1).
    ++reachable;
    double excess = -1e9;
    for (std::size_t i = 0; i < 7; ++i) {
      worst_param_error = std::max(worst_param_error, std::abs(v[i] - (v_drift[i] + s * (v_full[i] - v_drift[i]))));
      excess = std::max(excess, std::abs(v[i] - v_ref[i]) - f.step[i]);
      excess = std::max(excess, std::abs(v[i] - v_drift[i]) - f.step[i]);
    }
    worst_reach_excess = std::max(worst_reach_excess, excess);
    if (s < 1.0) {
      ++minimax;
      EXPECT_NEAR(excess, 0.0, 1e-9) << k;
    }
  }
  std::printf("%d random (q, a, v_ref): %d mapped (%d rank loss / invalid), %d scaled, %d with the drift out of reach "
              "(braking: |u - (v_ref + f (u_drift - v_ref))| %.2e); %d with the drift reachable and no clamp, %d of "
              "them with s < 1; largest reach excess (|u - v_ref| and |u - u_drift| against aT) %+.2e; drift from the "
              "same step vs a zero-action solve %.2e; |u - (u_drift + s t)| %.2e\n",
              n, samples, skipped, scaled, unreachable, worst_brake_error, reachable, minimax, worst_reach_excess,
              worst_drift_error, worst_param_error);
  EXPECT_GT(samples, n / 2);
  EXPECT_GT(scaled, samples / 4);
  EXPECT_GT(unreachable, samples / 10);
  EXPECT_GT(reachable, samples / 10);
  EXPECT_GT(minimax, samples / 20);
  EXPECT_LT(worst_drift_error, 1e-9);
  EXPECT_LT(worst_param_error, 1e-9);
  EXPECT_LT(worst_brake_error, 1e-9);
  EXPECT_LT(worst_reach_excess, 1e-9);
}

// (B) of the braking_distance rule, written out from its specification (action_path.hpp) on an
// independent evaluation of the 21 constraints: the predicted rise of every row while braking
// from u to u_drift fits within its distance to the bound. Returns the largest excess.
double braking_excess(const atacom::ConstraintSet& set, const Eigen::VectorXd& q, const JointArray& u,
                      const JointArray& drift, const JointArray& step, double period, const ActionPathConfig& c) {
  Eigen::VectorXd k(set.size()), empty = Eigen::VectorXd::Zero(0);
  Eigen::MatrixXd jq(set.size(), 7), jz(set.size(), 0);
  set.evaluate(q, empty, k, jq, jz);
  Eigen::VectorXd ahead = q;
  for (int i = 0; i < 7; ++i) ahead[i] += period * u[static_cast<std::size_t>(i)];
  const Eigen::VectorXd k_ahead = set.values(ahead);
  double n = 0.0;
  // The braking ramp at braking_acceleration_scale of the driver's acceleration.
  for (std::size_t i = 0; i < 7; ++i) n = std::max(n, std::abs(u[i] - drift[i]) / (c.braking_acceleration_scale * step[i]));
  double worst = -1e9;
  for (int r = 0; r < k.size(); ++r) {
    double ju = 0.0, jt = 0.0;
    for (int i = 0; i < 7; ++i) {
      ju += jq(r, i) * u[static_cast<std::size_t>(i)];
      jt += jq(r, i) * (u[static_cast<std::size_t>(i)] - drift[static_cast<std::size_t>(i)]);
    }
    const double curvature = std::max(0.0, k_ahead[r] - k[r] - period * ju);
    worst = std::max(worst, (1.0 + c.braking_lag_periods) * period * ju + 0.5 * (n + 1.0) * period * jt +
                                (1.0 + 0.5 * (n + 1.0) * (n + 1.0)) * curvature -
                                c.braking_distance_fraction * std::max(0.0, -k[r]));
  }
  return worst;
}

// Over random (q, a, v_ref): every command is reached by the driver this period; on ATACOM's line
// it satisfies (B) and is the fastest such point (s + 0.005 fails (R), the driver's reference
// velocity limit or (B)); off the line
// (braking) it lies on the straight line from v_ref towards a point of ATACOM's line with one
// joint on its reach.
TEST(ActionPath, BrakingDistanceCommandIsTheFastestReachableSafePointOfTheLine) {
  Fixture f;
  ActionPath aware = f.make(true, ReachRule::braking_distance), plain = f.make(false), zero = f.make(false);
  const atacom::ConstraintSet set = airhockey_constraints::make_constraint_set(f.cfg.nominal.constraints);
  const double period = f.cfg.control_period_s;
  const SafetyController home(f.cfg);
  std::mt19937_64 rng(23);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Eigen::VectorXd q(7), a(7);
  int samples = 0, on_line = 0, scaled = 0, braking = 0, near_bound = 0;
  double worst_reach = -1e9, worst_b = -1e9, worst_line = 0.0, worst_brake_line = 0.0, worst_not_max = -1e9;
  const int n = 20000;
  for (int k = 0; k < n; ++k) {
    // Half the samples near the mallet's side bound (joint 1 turned far), half around home.
    const double spread = k % 2 == 0 ? 0.3 : 0.6;
    for (int i = 0; i < 7; ++i) {
      const auto ui = static_cast<std::size_t>(i);
      q[i] = home.home_position()[ui] + spread * u(rng);
      a[i] = f.limit[ui] * u(rng);
    }
    JointArray v{}, v_full{}, v_drift{}, v_ref{};
    const PathResult rz = zero.map_zero(q, v_drift);
    const PathResult rf = plain.map_tangent(q, a, v_full);
    // The driver's reference somewhere along ATACOM's line, give or take 1.2 periods' reach.
    const double s0 = 0.5 * (1.0 + u(rng));
    for (std::size_t i = 0; i < 7; ++i)
      v_ref[i] = std::clamp(v_drift[i] + s0 * (v_full[i] - v_drift[i]) + 1.2 * f.step[i] * u(rng), -f.ref_limit[i],
                            f.ref_limit[i]);
    aware.sync_reference(v_ref);
    const PathResult r = aware.map_tangent(q, a, v);
    if (r.outcome != PathOutcome::mapped || rf.outcome != PathOutcome::mapped || rz.outcome != PathOutcome::mapped)
      continue;
    bool clamped = false;
    for (std::size_t i = 0; i < 7; ++i) clamped = clamped || std::abs(v_full[i]) >= f.limit[i];
    if (clamped) continue;
    ++samples;
    if (set.values(q).maxCoeff() > -0.005) ++near_bound;
    double reach = -1e9;
    for (std::size_t i = 0; i < 7; ++i) reach = std::max(reach, std::abs(v[i] - v_ref[i]) - f.step[i]);
    worst_reach = std::max(worst_reach, reach);
    if (!r.braking) {
      ++on_line;
      const double s = r.acceleration_scale;
      if (s < 1.0) ++scaled;
      for (std::size_t i = 0; i < 7; ++i)
        worst_line = std::max(worst_line, std::abs(v[i] - (v_drift[i] + s * (v_full[i] - v_drift[i]))));
      worst_b = std::max(worst_b, braking_excess(set, q, v, v_drift, f.step, period, f.pc));
      if (s < 0.995) {
        // A little further along the line breaks (R) or (B).
        JointArray w{};
        double w_reach = -1e9;
        for (std::size_t i = 0; i < 7; ++i) {
          w[i] = v_drift[i] + (s + 0.005) * (v_full[i] - v_drift[i]);
          w_reach = std::max(w_reach, std::abs(w[i] - v_ref[i]) - f.step[i]);
          w_reach = std::max(w_reach, std::abs(w[i]) - f.ref_limit[i]);  // beyond the driver's clamp
        }
        const double w_b = braking_excess(set, q, w, v_drift, f.step, period, f.pc);
        worst_not_max = std::max(worst_not_max, -std::max(w_reach, w_b));
      }
    } else {
      ++braking;
      // v = v_ref + f (goal - v_ref), goal = u_drift + s_goal (u_full - u_drift) (s_goal may be 0).
      const double s = r.acceleration_scale, fr = r.brake_fraction;
      for (std::size_t i = 0; i < 7; ++i) {
        const double goal = v_drift[i] + s * (v_full[i] - v_drift[i]);
        worst_brake_line = std::max(worst_brake_line, std::abs(v[i] - (v_ref[i] + fr * (goal - v_ref[i]))));
      }
      if (fr < 1.0) {
        EXPECT_NEAR(reach, 0.0, 1e-9) << k;
      }
    }
  }
  std::printf("braking_distance, %d random (q, a, v_ref) mapped without clamp (%d within 5 mm of a bound): %d on "
              "ATACOM's line (%d of them scaled), %d braking; largest reach excess %+.2e, (B) excess on the line "
              "%+.2e, |u - (u_drift + s t)| %.2e, braking line error %.2e; s + 0.005 still feasible by %+.2e\n",
              samples, near_bound, on_line, scaled, braking, worst_reach, worst_b, worst_line, worst_brake_line,
              worst_not_max);
  EXPECT_GT(samples, n / 4);
  EXPECT_GT(near_bound, samples / 20);
  EXPECT_GT(scaled, samples / 20);
  EXPECT_GT(braking, samples / 20);
  EXPECT_LT(worst_reach, 1e-9);
  EXPECT_LT(worst_b, 1e-9);
  EXPECT_LT(worst_line, 1e-9);
  EXPECT_LT(worst_brake_line, 1e-9);
  EXPECT_LT(worst_not_max, 0.0);  // the 10 halvings find s to within 1/1024 < 0.005
}

// A held saturating action from rest, away from the bounds: braking_distance ramps the command by
// one period's reach every period up to ATACOM's command (within the driver's reference velocity
// limit) and holds it (no stutter); drift_cap with factor 1 and the 2026-12-12 acceleration model
// (the driver's own 9.5 x v_max) alternates between its cap and braking, as measured (docs/measurements/2026-12-24-safety-history.md, "Step 4").
TEST(ActionPath, AHeldSaturatingActionGivesASteadyCommand) {
  Fixture f;
  const SafetyController home(f.cfg);
  Eigen::VectorXd q(7), a = Eigen::VectorXd::Zero(7);
  for (int i = 0; i < 7; ++i) q[i] = home.home_position()[static_cast<std::size_t>(i)];
  a[0] = f.limit[0];
  for (ReachRule rule : {ReachRule::braking_distance, ReachRule::drift_cap}) {
    ActionPath p = rule == ReachRule::drift_cap ? f.make(true, rule, 9.5) : f.make(true, rule);
    JointArray v{}, previous{};
    int braking = 0, decreasing = 0;
    for (int k = 0; k < 20; ++k) {
      const PathResult r = p.map_tangent(q, a, v);
      ASSERT_EQ(r.outcome, PathOutcome::mapped);
      braking += r.braking ? 1 : 0;
      if (std::abs(v[0]) < std::abs(previous[0]) - 1e-12) ++decreasing;
      p.commanded(v);
      previous = v;
    }
    JointArray full{};
    f.make(false).map_tangent(q, a, full);
    std::printf("%s: held action on joint 1 for 20 periods: %d braking, %d decreasing, last |u_1| %.3f of ATACOM's "
                "%.3f rad/s\n",
                to_string(rule), braking, decreasing, std::abs(v[0]), std::abs(full[0]));
    if (rule == ReachRule::braking_distance) {
      EXPECT_EQ(braking, 0);
      EXPECT_EQ(decreasing, 0);
      // ATACOM's command, scaled along its line into the driver's reference velocity limit.
      EXPECT_NEAR(std::abs(v[0]), std::min(std::abs(full[0]), f.ref_limit[0]), 1e-6);
      for (std::size_t i = 0; i < 7; ++i) EXPECT_LE(std::abs(v[i]), f.ref_limit[i] + 1e-12) << i;
    } else {
      EXPECT_GT(braking, 0);  // the stutter of the old rule
      EXPECT_LT(std::abs(v[0]), 0.5 * std::abs(full[0]));
    }
  }
}

}  // namespace
}  // namespace airhockey::safety
