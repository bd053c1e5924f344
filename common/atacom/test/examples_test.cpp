// The paper's Examples 1 to 5 (Sections IV and V-A).
#include <cmath>
#include <memory>

#include <gtest/gtest.h>

#include "atacom/controller.hpp"

namespace airhockey::atacom {
namespace {

using Eigen::MatrixXd;
using Eigen::VectorXd;

// A scalar constraint k(s) with derivative dk for the 1-D system s' = u.
ConstraintSet scalar_set(double (*k)(double), double (*dk)(double)) {
  ConstraintSet set(1);
  set.add_inequality("k", 1, [k, dk](const Eigen::Ref<const VectorXd>& s, const Eigen::Ref<const VectorXd>&,
                                      Eigen::Ref<VectorXd> v, Eigen::Ref<MatrixXd> j, Eigen::Ref<MatrixXd>) {
    v[0] = k(s[0]);
    j(0, 0) = dk(s[0]);
  });
  return set;
}
double k_lin(double s) { return s; }
double dk_lin(double) { return 1.0; }
double k_ex3(double s) { return -s * s + 1.0; }
double dk_ex3(double s) { return -2.0 * s; }
double k_ex3r(double s) { return s * s - 1.0; }
double dk_ex3r(double s) { return 2.0 * s; }

TEST(PaperExamples, Example1TangentBasisOfJc) {
  // k(s) = s, c = s + mu, J_c = [1 1]: B = [1, -1] / sqrt(2) up to sign.
  TangentSpaceSolver solver(1, 2, 1);
  MatrixXd jc(1, 2);
  jc << 1.0, 1.0;
  for (BasisMethod m : {BasisMethod::qr, BasisMethod::svd}) {
    solver.compute(jc, m);
    const MatrixXd b = solver.plain_basis();
    EXPECT_NEAR(std::abs(b(0, 0)), 1.0 / std::sqrt(2.0), 1e-15);
    EXPECT_NEAR(b(0, 0), -b(1, 0), 1e-15);
  }
}

TEST(PaperExamples, Example2SingularSetIsEmptyAndTheStateReturns) {
  // k(s) = s, s' = u: J_G = [1]; J_u^T c != 0 whenever c != 0, even with mu = 0.
  AtacomConfig cfg;
  cfg.lambda = 2.0;
  AtacomController ctl(std::make_shared<VelocityControlledSystem>(1), scalar_set(k_lin, dk_lin), cfg);
  const VectorXd none(0);
  VectorXd u(2);
  for (double s = 0.05; s < 3.0; s += 0.05) {
    ctl.augmented_step(VectorXd::Constant(1, s), none, none, VectorXd::Zero(1), VectorXd::Zero(1), u);
    EXPECT_GT((ctl.jacobian_u().transpose() * ctl.manifold_error()).norm(), 0.0);
  }
  // From a violating start with zero action the contraction brings s back to k <= 0.
  VectorXd s = VectorXd::Constant(1, 0.5), us(1);
  double v_prev = 1e9;
  for (int i = 0; i < 10000; ++i) {
    ctl.step(s, VectorXd::Zero(1), us);
    const double v = 0.5 * ctl.manifold_error().squaredNorm();
    EXPECT_LE(v, v_prev + 1e-15);
    v_prev = v;
    s += 1e-3 * us;
  }
  EXPECT_LT(s[0], 1e-6);
}

TEST(PaperExamples, Example3SingularPointOfTheLeftManifold) {
  // k(s) = -s^2 + 1 <= 0 (safe for |s| >= 1): J_G = [-2 s]; the singular set is {(0, 0)}.
  AtacomConfig cfg;
  cfg.lambda = 1.0;
  AtacomController ctl(std::make_shared<VelocityControlledSystem>(1), scalar_set(k_ex3, dk_ex3), cfg);
  VectorXd us(1);
  // At s = 0 the contraction term on s vanishes: with zero tangential term the state stays.
  VectorXd s = VectorXd::Zero(1);
  for (int i = 0; i < 1000; ++i) {
    ctl.step(s, VectorXd::Zero(1), us);
    EXPECT_EQ(us[0], 0.0);
    s += 1e-3 * us;
  }
  EXPECT_EQ(s[0], 0.0);
  EXPECT_NEAR(ctl.constraint_values()[0], 1.0, 1e-15);
  // Anywhere else the contraction pushes s away from the singular point towards |s| = 1.
  for (double s0 : {-0.9, -0.3, -0.01, 0.01, 0.3, 0.9}) {
    s[0] = s0;
    for (int i = 0; i < 20000; ++i) {
      ctl.step(s, VectorXd::Zero(1), us);
      EXPECT_GE(us[0] * s0, 0.0);
      s += 1e-3 * us;
    }
    EXPECT_NEAR(std::abs(s[0]), 1.0, 1e-3) << s0;
  }
}

TEST(PaperExamples, Example3SingularPointOfTheRightManifold) {
  // k(s) = s^2 - 1 <= 0 (safe for |s| <= 1): the singular point (s, mu) = (0, 0) has c = -1 != 0
  // and J_u = [0, alpha(0)] = 0. On the augmented system, held at zero tangential input, the state
  // does not approach the manifold; from (0, mu > 0) it does (mu -> 1).
  AtacomConfig cfg;
  cfg.slack = SlackType::linear;
  cfg.beta = 1.0;
  AtacomController ctl(std::make_shared<VelocityControlledSystem>(1), scalar_set(k_ex3r, dk_ex3r), cfg);
  const VectorXd none(0);
  VectorXd u(2);
  double s = 0.0, mu = 0.0;
  StepResult r;
  for (int i = 0; i < 1000; ++i) {
    r = ctl.augmented_step(VectorXd::Constant(1, s), none, none, VectorXd::Constant(1, mu), VectorXd::Zero(1), u);
    s += 1e-3 * u[0];
    mu += 1e-3 * ctl.slack_rate(0, mu) * u[1];
  }
  EXPECT_EQ(r.status, StepStatus::infeasible);
  EXPECT_EQ(r.rank, 0);
  EXPECT_EQ(s, 0.0);
  EXPECT_EQ(mu, 0.0);
  EXPECT_NEAR(ctl.manifold_error()[0], -1.0, 1e-15);
  s = 0.0;
  mu = 0.5;
  for (int i = 0; i < 20000; ++i) {
    ctl.augmented_step(VectorXd::Constant(1, s), none, none, VectorXd::Constant(1, mu), VectorXd::Zero(1), u);
    s += 1e-3 * u[0];
    mu += 1e-3 * ctl.slack_rate(0, mu) * u[1];
  }
  EXPECT_NEAR(s * s - 1.0 + mu, 0.0, 1e-6);
}

TEST(PaperExamples, Example4RegionOfContractionExcludesTheSingularPoint) {
  // For k = -s^2 + 1, V = c^2 / 2 is non-increasing (Eq. (14)) and every start in the region of
  // contraction (V below its value at the singular point, i.e. s != 0) reaches the manifold.
  AtacomConfig cfg;
  cfg.lambda = 1.0;
  AtacomController ctl(std::make_shared<VelocityControlledSystem>(1), scalar_set(k_ex3, dk_ex3), cfg);
  VectorXd s(1), us(1);
  ctl.step(VectorXd::Zero(1), VectorXd::Zero(1), us);
  const double v_singular = 0.5 * ctl.manifold_error().squaredNorm();
  for (double s0 = -0.95; s0 < 0.96; s0 += 0.1) {
    s[0] = s0;
    ctl.step(s, VectorXd::Zero(1), us);
    EXPECT_LT(0.5 * ctl.manifold_error().squaredNorm(), v_singular);
    double v_prev = 1e9;
    for (int i = 0; i < 20000; ++i) {
      ctl.step(s, VectorXd::Zero(1), us);
      const double v = 0.5 * ctl.manifold_error().squaredNorm();
      EXPECT_LE(v, v_prev + 1e-12);
      v_prev = v;
      s += 1e-3 * us;
    }
    EXPECT_LT(v_prev, 1e-6) << s0;
  }
}

TEST(PaperExamples, Example5TangentBasisAndItsLimits) {
  // k(s) = s, s' = u_s: J_u = [1 alpha(mu)], B_u = [-alpha, 1]^T / sqrt(1 + alpha^2) up to sign.
  for (SlackType type : {SlackType::linear, SlackType::exponential}) {
    AtacomConfig cfg;
    cfg.slack = type;
    cfg.beta = 2.0;
    cfg.smooth_basis = true;
    AtacomController ctl(std::make_shared<VelocityControlledSystem>(1), scalar_set(k_lin, dk_lin), cfg);
    VectorXd us(1);
    for (double s : {-1e-7, -1e-3, -0.1, -0.5, -1.0, -2.0, -5.0}) {
      ctl.step(VectorXd::Constant(1, s), VectorXd::Ones(1), us);
      const double alpha = ctl.slack_rate(0, ctl.slack()[0]);
      const MatrixXd& b = ctl.tangent_basis();
      const double norm = std::sqrt(1 + alpha * alpha);
      // The smooth basis picks the sign closest to T = [1; 0]: B = [alpha, -1] / sqrt(1 + alpha^2).
      EXPECT_NEAR(b(0, 0), alpha / norm, 1e-12) << s;
      EXPECT_NEAR(b(1, 0), -1.0 / norm, 1e-12) << s;
      // The safe velocity: the tangential part plus the contraction -lambda J_u^+ c (c != 0 only
      // within the slack tolerance of the boundary).
      const double c = ctl.manifold_error()[0];
      EXPECT_NEAR(us[0], alpha / norm - cfg.lambda * c / (1 + alpha * alpha), 1e-12);
    }
    // alpha -> 0 at the boundary: B -> [0, 1] (the action no longer moves s);
    // alpha -> infinity far inside: B -> [1, 0] (aligned with u_s).
    ctl.step(VectorXd::Constant(1, -1e-9), VectorXd::Ones(1), us);
    EXPECT_LT(std::abs(ctl.tangent_basis()(0, 0)), 1e-5);
    ctl.step(VectorXd::Constant(1, -40.0), VectorXd::Ones(1), us);
    EXPECT_GT(ctl.tangent_basis()(0, 0), 1.0 - 1e-3);
  }
  // The plain QR basis spans the same line.
  TangentSpaceSolver solver(1, 2, 1);
  MatrixXd ju(1, 2);
  ju << 1.0, 3.0;
  solver.compute(ju, BasisMethod::qr);
  const MatrixXd b = solver.plain_basis();
  EXPECT_NEAR(std::abs(b(0, 0)), 3.0 / std::sqrt(10.0), 1e-14);
  EXPECT_NEAR(b(0, 0) * b(1, 0), -3.0 / 10.0, 1e-14);
}

}  // namespace
}  // namespace airhockey::atacom
