// The ATACOM core on random systems and constraints: the tangent basis is an orthonormal basis of
// ker J_u, the controller solves psi + lambda c + J_u [u_s; u_mu] = 0, the velocity-limit scaling
// stays in the tangent space, the action Jacobian matches finite differences, and bad input
// gets a defined answer.
#include <cmath>
#include <cstdio>
#include <memory>
#include <random>

#include <gtest/gtest.h>

#include "atacom/controller.hpp"

namespace airhockey::atacom {
namespace {

using Eigen::MatrixXd;
using Eigen::VectorXd;

// k_i(q, z) = sum_j A_ij sin(q_j + P_ij) + C_i z + b_i, a smooth random constraint.
struct RandomConstraint {
  MatrixXd a, p, c;
  VectorXd b;
  ConstraintFunction function() const {
    return [a = a, p = p, c = c, b = b](const Eigen::Ref<const VectorXd>& q, const Eigen::Ref<const VectorXd>& z,
                                       Eigen::Ref<VectorXd> v, Eigen::Ref<MatrixXd> jq, Eigen::Ref<MatrixXd> jz) {
      for (int i = 0; i < a.rows(); ++i) {
        v[i] = b[i];
        for (int j = 0; j < a.cols(); ++j) {
          v[i] += a(i, j) * std::sin(q[j] + p(i, j));
          jq(i, j) = a(i, j) * std::cos(q[j] + p(i, j));
        }
      }
      if (z.size() > 0) {
        v += c * z;
        jz = c;
      }
    };
  }
};

RandomConstraint random_constraint(std::mt19937& rng, int rows, int nq, int nz) {
  std::normal_distribution<double> n(0.0, 1.0);
  RandomConstraint r;
  r.a = MatrixXd::NullaryExpr(rows, nq, [&] { return n(rng); });
  r.p = MatrixXd::NullaryExpr(rows, nq, [&] { return n(rng); });
  r.c = MatrixXd::NullaryExpr(rows, nz, [&] { return n(rng); });
  r.b = VectorXd::NullaryExpr(rows, [&] { return n(rng); });
  return r;
}

std::shared_ptr<ControlAffineSystem> random_system(std::mt19937& rng, int nq, int nu) {
  std::normal_distribution<double> n(0.0, 1.0);
  MatrixXd f0 = MatrixXd::NullaryExpr(nq, nq, [&] { return n(rng); });
  MatrixXd g0 = MatrixXd::NullaryExpr(nq, nu, [&] { return n(rng); });
  return std::make_shared<FunctionSystem>(
      nq, nu, [f0](const Eigen::Ref<const VectorXd>& q, Eigen::Ref<VectorXd> f) { f = f0 * q.array().sin().matrix(); },
      [g0](const Eigen::Ref<const VectorXd>& q, Eigen::Ref<MatrixXd> g) {
        g = g0;
        for (int i = 0; i < std::min<int>(g.rows(), g.cols()); ++i) g(i, i) += 0.3 * std::cos(q[i]);
      });
}

TEST(AtacomCore, BasisIsOrthonormalKernelAndControllerSolvesTheLinearSystem) {
  std::mt19937 rng(1);
  std::normal_distribution<double> n(0.0, 1.0);
  std::uniform_int_distribution<int> dim(1, 6);
  double worst_kernel = 0, worst_ortho = 0, worst_residual = 0;
  int solvable = 0;
  for (int trial = 0; trial < 400; ++trial) {
    const int nu = dim(rng) + 1, nq = nu + dim(rng) % 3, nz = dim(rng) % 3, k = dim(rng) + (trial % 4) * 5;
    const int l = trial % 3 == 0 ? std::min(1, nu - 1) : 0;
    ConstraintSet set(nq, nz);
    const RandomConstraint ci = random_constraint(rng, k, nq, nz);
    set.add_inequality("random", k, ci.function());
    if (l > 0) set.add_equality("random_eq", l, random_constraint(rng, l, nq, nz).function());
    AtacomConfig cfg;
    cfg.slack = trial % 2 ? SlackType::linear : SlackType::exponential;
    cfg.beta = 0.5 + (trial % 5);
    cfg.lambda = 2.0;
    cfg.drift_clipping = trial % 2 == 0;
    cfg.basis = trial % 3 == 1 ? BasisMethod::svd : BasisMethod::qr;
    cfg.smooth_basis = trial % 4 != 3;
    AtacomController ctl(random_system(rng, nq, nu), set, cfg);
    ASSERT_EQ(ctl.action_dim(), nu - l);
    const VectorXd q = VectorXd::NullaryExpr(nq, [&] { return n(rng); });
    const VectorXd z = VectorXd::NullaryExpr(nz, [&] { return n(rng); });
    const VectorXd zd = VectorXd::NullaryExpr(nz, [&] { return n(rng); });
    const VectorXd a = VectorXd::NullaryExpr(nu - l, [&] { return n(rng); });
    VectorXd us(nu);
    const StepResult r = ctl.step(q, z, zd, a, us);
    ASSERT_NE(r.status, StepStatus::invalid_input);
    const MatrixXd& b = ctl.tangent_basis();
    const MatrixXd& ju = ctl.jacobian_u();
    ASSERT_EQ(b.rows(), nu + k);
    ASSERT_EQ(b.cols(), nu - l);
    worst_ortho = std::max(worst_ortho, (b.transpose() * b - MatrixXd::Identity(b.cols(), b.cols())).cwiseAbs().maxCoeff());
    EXPECT_LT(worst_ortho, 1e-9) << trial;
    if (r.status == StepStatus::ok) {
      ++solvable;
      // J_u B_u = 0 row by row, relative to the row's size (slack rates reach 1e9).
      const VectorXd row_norm = ju.rowwise().norm();
      const MatrixXd jb = row_norm.cwiseInverse().asDiagonal() * (ju * b);
      worst_kernel = std::max(worst_kernel, jb.cwiseAbs().maxCoeff());
      EXPECT_LT(jb.cwiseAbs().maxCoeff(), 1e-9) << trial;
      // psi + lambda c + J_u [u_s; u_mu] = 0 with the whole augmented control.
      const VectorXd res = ctl.drift() + cfg.lambda * ctl.manifold_error() + ju * ctl.augmented_control();
      // Row by row relative to the row's size, as for the kernel.
      const VectorXd b_rel = row_norm.cwiseInverse().asDiagonal() * (ctl.drift() + cfg.lambda * ctl.manifold_error());
      const double rel = (row_norm.cwiseInverse().asDiagonal() * res).norm() /
                         (1.0 + b_rel.norm() + ctl.augmented_control().norm());
      worst_residual = std::max(worst_residual, rel);
      EXPECT_LT(rel, 1e-9) << trial;
      EXPECT_LT((us - ctl.augmented_control().head(nu)).norm(), 1e-15);
      // The slack follows Algorithm 2 and c vanishes on satisfied rows.
      for (int i = 0; i < k; ++i) {
        EXPECT_DOUBLE_EQ(ctl.slack()[i], std::max(-ctl.constraint_values()[i], cfg.slack_tolerance));
        if (ctl.constraint_values()[i] < -cfg.slack_tolerance) {
          EXPECT_NEAR(ctl.manifold_error()[i], 0.0, 1e-15);
        }
      }
    }
  }
  std::printf("random trials solvable: %d/400; max |J_u B_u| (per unit row) %.2e, max |B^T B - I| %.2e, max rel. residual %.2e\n",
              solvable, worst_kernel, worst_ortho, worst_residual);
  EXPECT_GT(solvable, 300);
}

TEST(AtacomCore, DriftClippingKeepsOnlyTheDriftTowardsTheBoundary) {
  // q' = f + u with constant f; constraints q0 <= 1 and -q0 <= 1: f = +1 pushes row 0 outwards.
  auto sys = std::make_shared<FunctionSystem>(
      1, 1, [](const Eigen::Ref<const VectorXd>&, Eigen::Ref<VectorXd> f) { f[0] = 1.0; },
      [](const Eigen::Ref<const VectorXd>&, Eigen::Ref<MatrixXd> g) { g(0, 0) = 1.0; });
  ConstraintSet set(1);
  set.add_inequality("box", 2, [](const Eigen::Ref<const VectorXd>& q, const Eigen::Ref<const VectorXd>&,
                                  Eigen::Ref<VectorXd> v, Eigen::Ref<MatrixXd> j, Eigen::Ref<MatrixXd>) {
    v << q[0] - 1.0, -q[0] - 1.0;
    j << 1.0, -1.0;
  });
  for (bool clip : {true, false}) {
    AtacomConfig cfg;
    cfg.drift_clipping = clip;
    AtacomController ctl(sys, set, cfg);
    VectorXd us(1);
    ctl.step(VectorXd::Zero(1), VectorXd::Zero(1), us);
    EXPECT_DOUBLE_EQ(ctl.drift()[0], 1.0);
    EXPECT_DOUBLE_EQ(ctl.drift()[1], clip ? 0.0 : -1.0);
  }
}

TEST(AtacomCore, VelocityLimitScalingStaysInTheTangentSpace) {
  std::mt19937 rng(3);
  std::normal_distribution<double> n(0.0, 1.0);
  for (int trial = 0; trial < 200; ++trial) {
    const int nu = 4, k = 6;
    ConstraintSet set(nu);
    set.add_inequality("random", k, random_constraint(rng, k, nu, 0).function());
    AtacomConfig cfg;
    cfg.velocity_limit = std::vector<double>{0.5, 1.0, 1.5, 2.0};
    cfg.lambda = 1.0;
    AtacomController ctl(std::make_shared<VelocityControlledSystem>(nu), set, cfg);
    const VectorXd q = VectorXd::NullaryExpr(nu, [&] { return n(rng); });
    const VectorXd a = 5.0 * VectorXd::NullaryExpr(nu, [&] { return n(rng); });
    VectorXd us(nu);
    const StepResult r = ctl.step(q, a, us);
    for (int i = 0; i < nu; ++i) EXPECT_LE(std::abs(us[i]), cfg.velocity_limit[static_cast<std::size_t>(i)] * (1 + 1e-12));
    if (r.status == StepStatus::ok) {
      const VectorXd res = ctl.drift() + cfg.lambda * ctl.manifold_error() + ctl.jacobian_u() * ctl.augmented_control();
      EXPECT_LT(res.norm(), 1e-9 * (1 + ctl.manifold_error().norm()));
      EXPECT_GE(r.tangent_scale, 0.0);
      EXPECT_LE(r.tangent_scale, 1.0);
    }
  }
}

TEST(AtacomCore, ActionJacobianMatchesFiniteDifferences) {
  std::mt19937 rng(5);
  std::normal_distribution<double> n(0.0, 1.0);
  double worst = 0;
  int scaled = 0;
  for (int trial = 0; trial < 100; ++trial) {
    const int nu = 3, k = 4;
    ConstraintSet set(nu);
    // Shifted so that every state is strictly safe: c = 0 and only the tangential term moves.
    RandomConstraint rc = random_constraint(rng, k, nu, 0);
    rc.b = -(rc.a.cwiseAbs().rowwise().sum().array() + 0.5).matrix();
    set.add_inequality("random", k, rc.function());
    AtacomConfig cfg;
    if (trial % 2) cfg.velocity_limit = std::vector<double>{0.4, 0.6, 0.8};
    AtacomController ctl(std::make_shared<VelocityControlledSystem>(nu), set, cfg);
    const VectorXd q = VectorXd::NullaryExpr(nu, [&] { return n(rng); });
    const VectorXd a = 3.0 * VectorXd::NullaryExpr(nu, [&] { return n(rng); });
    VectorXd us(nu), up(nu), um(nu);
    const StepResult r = ctl.step(q, a, us);
    if (r.status != StepStatus::ok) continue;
    if (r.tangent_scale < 1.0) ++scaled;
    const MatrixXd jac = ctl.action_jacobian();
    MatrixXd fd(nu, nu);
    const double h = 1e-7;
    for (int j = 0; j < nu; ++j) {
      VectorXd ap = a, am = a;
      ap[j] += h;
      am[j] -= h;
      ctl.step(q, ap, up);
      ctl.step(q, am, um);
      fd.col(j) = (up - um) / (2 * h);
    }
    worst = std::max(worst, (jac - fd).cwiseAbs().maxCoeff());
    EXPECT_LT((jac - fd).cwiseAbs().maxCoeff(), 1e-5) << trial;
  }
  std::printf("action Jacobian vs finite differences: max error %.2e (%d cases with active velocity scaling)\n", worst, scaled);
  EXPECT_GT(scaled, 5);
}

ConstraintSet line_set(double offset_second) {
  // k0 = q0, k1 = 2 q0 - offset: parallel gradients.
  ConstraintSet set(1);
  set.add_inequality("lines", 2, [offset_second](const Eigen::Ref<const VectorXd>& q, const Eigen::Ref<const VectorXd>&,
                                                  Eigen::Ref<VectorXd> v, Eigen::Ref<MatrixXd> j, Eigen::Ref<MatrixXd>) {
    v << q[0], 2 * q[0] - offset_second;
    j << 1.0, 2.0;
  });
  return set;
}

TEST(AtacomCore, RankLossGivesTheLeastSquaresSolutionAndAStatus) {
  auto sys = std::make_shared<VelocityControlledSystem>(1);
  VectorXd u(3);
  const VectorXd none(0), a = VectorXd::Ones(1);
  {
    // Both rows active at q = 0 with mu = 0: J_u = [[1,0,0],[2,0,0]] has rank 1, c = 0: solvable.
    AtacomController ctl(sys, line_set(0.0));
    const StepResult r = ctl.augmented_step(VectorXd::Zero(1), none, none, VectorXd::Zero(2), a, u);
    EXPECT_EQ(r.status, StepStatus::rank_deficient);
    EXPECT_EQ(r.rank, 1);
    // The tangential motion may not move q (any q motion would change both active rows).
    EXPECT_NEAR(u[0], 0.0, 1e-12);
    EXPECT_LT((ctl.jacobian_u() * ctl.tangent_basis()).norm(), 1e-12);
  }
  {
    // k0 = q, k1 = 2q - 2 at q = 1.5 with mu = 0: c = (1.5, 1.0) is not in range([1; 2]). The
    // answer is the least-squares solution of the row-equilibrated system [1; 1] x = -(1.5, 0.5).
    AtacomConfig cfg;
    cfg.lambda = 1.0;
    AtacomController ctl(sys, line_set(2.0), cfg);
    const StepResult r = ctl.augmented_step(VectorXd::Constant(1, 1.5), none, none, VectorXd::Zero(2), VectorXd::Zero(1), u);
    EXPECT_EQ(r.status, StepStatus::infeasible);
    EXPECT_NEAR(u[0], -1.0, 1e-12);
    // The residual is reported unscaled: |J_u x + b| = |(0.5, -1.0)|.
    EXPECT_NEAR(r.residual, std::sqrt(1.25), 1e-12);
  }
}

TEST(AtacomCore, BadInputGetsADefinedAnswer) {
  ConstraintSet set(2);
  set.add_inequality("x", 1, [](const Eigen::Ref<const VectorXd>& q, const Eigen::Ref<const VectorXd>&,
                                Eigen::Ref<VectorXd> v, Eigen::Ref<MatrixXd> j, Eigen::Ref<MatrixXd>) {
    v[0] = q[0] - 1.0;
    j(0, 0) = 1.0;
  });
  AtacomController ctl(std::make_shared<VelocityControlledSystem>(2), set);
  VectorXd us = VectorXd::Constant(2, 7.0);
  VectorXd q(2);
  q << std::nan(""), 0.0;
  EXPECT_EQ(ctl.step(q, VectorXd::Ones(2), us).status, StepStatus::invalid_input);
  EXPECT_EQ(us, VectorXd::Zero(2));
  us.setConstant(7.0);
  EXPECT_EQ(ctl.step(VectorXd::Zero(3), VectorXd::Ones(2), us).status, StepStatus::dimension_mismatch);
  EXPECT_EQ(us, VectorXd::Constant(2, 7.0));
  VectorXd a(2);
  a << 1.0, std::numeric_limits<double>::infinity();
  EXPECT_EQ(ctl.step(VectorXd::Zero(2), a, us).status, StepStatus::invalid_input);
  // Construction errors throw with a message.
  AtacomConfig bad;
  bad.lambda = -1.0;
  EXPECT_THROW(AtacomController(std::make_shared<VelocityControlledSystem>(2), set, bad), std::invalid_argument);
  bad = {};
  bad.velocity_limit = std::vector<double>{1.0};
  EXPECT_THROW(AtacomController(std::make_shared<VelocityControlledSystem>(2), set, bad), std::invalid_argument);
  EXPECT_THROW(AtacomController(std::make_shared<VelocityControlledSystem>(3), set), std::invalid_argument);
  EXPECT_THROW(set.add_inequality("bad", 2, {}), std::invalid_argument);
  EXPECT_THROW(set.add_inequality("bad", 1, set.blocks()[0].function, {1.0, 2.0}), std::invalid_argument);
}

TEST(AtacomCore, SlackFloorLetsTheStateLeaveItsBound) {
  // q' = u in 2-D, one bound q0 <= 1 (k = q0 - 1), exponential slack with beta 4.
  auto sys = std::make_shared<VelocityControlledSystem>(2);
  ConstraintSet set(2);
  set.add_inequality("wall", 1, [](const Eigen::Ref<const VectorXd>& q, const Eigen::Ref<const VectorXd>&,
                                   Eigen::Ref<VectorXd> v, Eigen::Ref<MatrixXd> j, Eigen::Ref<MatrixXd>) {
    v[0] = q[0] - 1.0;
    j(0, 0) = 1.0;
    j(0, 1) = 0.0;
  });
  AtacomConfig cfg;
  cfg.lambda = 10.0;
  cfg.beta = 4.0;
  AtacomController ctl(sys, set, cfg);
  const double floor = std::log1p(0.1) / 4.0;  // alpha(floor) = 0.1
  EXPECT_THROW(ctl.enable_slack_floor(true), std::logic_error);
  EXPECT_THROW(ctl.set_slack_floor(VectorXd::Constant(2, floor)), std::invalid_argument);
  EXPECT_THROW(ctl.set_slack_floor(VectorXd::Constant(1, 1e-9)), std::invalid_argument);
  ctl.set_slack_floor(VectorXd::Constant(1, floor));

  // On the bound: without the floor the tangent space barely moves q0 (|B_top row 0| ~ alpha(tol)).
  VectorXd on_bound(2), us(2);
  on_bound << 1.0, 0.3;
  ctl.step(on_bound, VectorXd::Zero(2), us);
  EXPECT_LT(ctl.tangent_basis().row(0).head(2).norm(), 1e-5);
  EXPECT_NEAR(us[0], -cfg.lambda * cfg.slack_tolerance, 1e-12);
  // With it: the contraction moves q0 inwards, -lambda floor / (1 + alpha^2), and the tangent
  // space can move q0 at a tenth of the action.
  ctl.enable_slack_floor(true);
  ctl.step(on_bound, VectorXd::Zero(2), us);
  EXPECT_NEAR(us[0], -cfg.lambda * floor / (1.0 + 0.01), 1e-12);
  EXPECT_GT(ctl.tangent_basis().row(0).head(2).norm(), 0.09);

  // Farther than the floor from the bound the floor changes nothing, bit for bit.
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> ux(-3.0, 1.0 - floor - 1e-9), ua(-2.0, 2.0);
  AtacomController plain(sys, set, cfg);
  VectorXd q(2), a(2), u1(2), u2(2);
  for (int i = 0; i < 1000; ++i) {
    q << ux(rng), ua(rng);
    a << ua(rng), ua(rng);
    plain.step(q, a, u1);
    ctl.step(q, a, u2);
    ASSERT_EQ(u1, u2) << "at q0 = " << q[0];
  }

  // Closed loop from the bound, random actions, Euler at 50 Hz: never beyond the bound, and
  // after the first second at least half the floor inside it.
  int worst_step = -1;
  double worst = -1e9, worst_after = -1e9;
  q = on_bound;
  for (int s = 0; s < 5000; ++s) {
    a << ua(rng), ua(rng);
    ctl.step(q, a, us);
    q += 0.02 * us;
    if (q[0] - 1.0 > worst) {
      worst = q[0] - 1.0;
      worst_step = s;
    }
    if (s >= 50) worst_after = std::max(worst_after, q[0] - 1.0);
  }
  std::printf("slack floor %.4f: 5000 random steps from the bound, largest k %+.3e (step %d), after 1 s %+.3e\n", floor,
              worst, worst_step, worst_after);
  EXPECT_LE(worst, 1e-12);
  EXPECT_LT(worst_after, -0.5 * floor);
}

// The row margin (set_row_margin): ATACOM works with k + m <= 0. Zero is the plain controller bit
// for bit; a margin keeps a random closed loop m inside the bound, and is the controller of a
// bound moved inwards by m, exactly; StepResult::max_constraint stays k.
TEST(AtacomCore, RowMarginKeepsTheStateThatFarInside) {
  // q' = u in 2-D, two bounds: q0 <= 1 and q1 <= 0.5 (k = q - b), exponential slack, beta 4.
  auto sys = std::make_shared<VelocityControlledSystem>(2);
  auto walls = [](double b0, double b1) {
    ConstraintSet set(2);
    set.add_inequality("walls", 2, [b0, b1](const Eigen::Ref<const VectorXd>& q, const Eigen::Ref<const VectorXd>&,
                                            Eigen::Ref<VectorXd> v, Eigen::Ref<MatrixXd> j, Eigen::Ref<MatrixXd>) {
      v[0] = q[0] - b0;
      v[1] = q[1] - b1;
      j(0, 0) = 1.0;
      j(1, 1) = 1.0;
    });
    return set;
  };
  AtacomConfig cfg;
  cfg.lambda = 10.0;
  cfg.beta = 4.0;
  AtacomController ctl(sys, walls(1.0, 0.5), cfg), plain(sys, walls(1.0, 0.5), cfg);
  const double m0 = 0.01, m1 = 0.003;
  AtacomController moved(sys, walls(1.0 - m0, 0.5 - m1), cfg);
  EXPECT_THROW(ctl.set_row_margin(VectorXd::Zero(1)), std::invalid_argument);
  EXPECT_THROW(ctl.set_row_margin(VectorXd::Constant(2, -1e-3)), std::invalid_argument);
  EXPECT_THROW(ctl.set_row_margin(VectorXd::Constant(2, std::nan(""))), std::invalid_argument);

  std::mt19937 rng(11);
  std::uniform_real_distribution<double> ux(-2.0, 1.2), ua(-2.0, 2.0);
  VectorXd q(2), a(2), u1(2), u2(2), u3(2);
  // Zero margin: bit for bit the plain controller.
  ctl.set_row_margin(VectorXd::Zero(2));
  for (int i = 0; i < 1000; ++i) {
    q << ux(rng), ux(rng);
    a << ua(rng), ua(rng);
    plain.step(q, a, u1);
    ctl.step(q, a, u2);
    ASSERT_EQ(u1, u2) << "at q = " << q.transpose();
  }
  // A margin: the controller of the bounds moved inwards by it (to rounding), over 1000 random
  // states and actions; the reported largest value is the row's own.
  VectorXd m(2);
  m << m0, m1;
  ctl.set_row_margin(m);
  double worst_diff = 0.0;
  for (int i = 0; i < 1000; ++i) {
    q << ux(rng), ux(rng);
    a << ua(rng), ua(rng);
    const StepResult r = ctl.step(q, a, u2);
    moved.step(q, a, u3);
    worst_diff = std::max(worst_diff, (u2 - u3).cwiseAbs().maxCoeff());
    ASSERT_DOUBLE_EQ(r.max_constraint, std::max(q[0] - 1.0, q[1] - 0.5));
  }
  EXPECT_LT(worst_diff, 1e-9);
  // Closed loop from inside, random actions, Euler at 50 Hz: never within the margin of a bound.
  double worst0 = -1e9, worst1 = -1e9;
  q << 0.0, 0.0;
  for (int s = 0; s < 5000; ++s) {
    a << ua(rng), ua(rng);
    ctl.step(q, a, u2);
    q += 0.02 * u2;
    worst0 = std::max(worst0, q[0] - 1.0 + m0);
    worst1 = std::max(worst1, q[1] - 0.5 + m1);
  }
  std::printf("row margin %.3f / %.3f: 5000 random steps, largest k + m %+.3e / %+.3e\n", m0, m1, worst0, worst1);
  EXPECT_LE(worst0, 1e-12);
  EXPECT_LE(worst1, 1e-12);
}

}  // namespace
}  // namespace airhockey::atacom
