// Section VI: second-order systems (Table I), equality constraints, the dynamic environment with
// drift clipping (Example 7) and velocity observation, and the YAML config.
#include <cmath>
#include <memory>
#include <random>

#include <gtest/gtest.h>

#include "atacom/config_io.hpp"
#include "atacom/controller.hpp"
#include "atacom/second_order.hpp"

namespace airhockey::atacom {
namespace {

using Eigen::MatrixXd;
using Eigen::VectorXd;

// Outside a unit disc at the origin: 1 - |p|^2 <= 0 (2-D).
ConstraintSet disc_set() {
  ConstraintSet set(2);
  set.add_inequality("disc", 1, [](const Eigen::Ref<const VectorXd>& p, const Eigen::Ref<const VectorXd>&,
                                   Eigen::Ref<VectorXd> v, Eigen::Ref<MatrixXd> j, Eigen::Ref<MatrixXd>) {
    v[0] = 1.0 - p.squaredNorm();
    j = -2.0 * p.transpose();
  });
  return set;
}

TEST(SecondOrder, JacobianAndDriftFollowTableI) {
  const double gain = 3.0;
  ConstraintSet so = second_order_constraints(disc_set(), gain);
  AtacomController ctl(std::make_shared<AccelerationControlledSystem>(2), so);
  VectorXd x(4), u(2);
  x << 1.6, -0.4, -0.7, 0.3;
  ctl.step(x, VectorXd::Zero(2), u);
  const Eigen::Vector2d p = x.head(2), v = x.tail(2);
  const Eigen::RowVector2d jk = -2.0 * p.transpose();
  // k* = zeta k + J_k v, J_u = [J_k G, A] = [J_k, alpha], psi = (J_zeta J_k + grad(J_k v)) v
  // with grad_p(J_k v) = -2 v^T.
  EXPECT_NEAR(ctl.constraint_values()[0], gain * (1 - p.squaredNorm()) + jk * v, 1e-9);
  EXPECT_NEAR((ctl.jacobian_u().leftCols(2) - jk).norm(), 0.0, 1e-9);
  const double psi = (gain * jk - 2.0 * v.transpose()) * v;
  EXPECT_NEAR(ctl.drift()[0], std::max(psi, 0.0), 1e-6);
}

TEST(SecondOrder, RandomAccelerationsStaySafe) {
  // p'' = u, |p| >= 1, integrated at 1 kHz from random safe starts with random held actions.
  ConstraintSet so = second_order_constraints(disc_set(), 5.0);
  AtacomConfig cfg;
  cfg.lambda = 20.0;
  cfg.beta = 10.0;
  AtacomController ctl(std::make_shared<AccelerationControlledSystem>(2), so, cfg);
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u01(-1.0, 1.0);
  double worst = -1e9;
  for (int ep = 0; ep < 50; ++ep) {
    VectorXd x(4), acc(2), a(2);
    const double ang = M_PI * u01(rng);
    x << 1.5 * std::cos(ang), 1.5 * std::sin(ang), 0.0, 0.0;
    for (int i = 0; i < 3000; ++i) {
      if (i % 20 == 0) a << 5 * u01(rng), 5 * u01(rng);
      ctl.step(x, a, acc);
      x.head(2) += 1e-3 * x.tail(2) + 0.5e-6 * acc;
      x.tail(2) += 1e-3 * acc;
      worst = std::max(worst, 1.0 - x.head(2).squaredNorm());
    }
  }
  std::printf("second order: largest position constraint value %.3e\n", worst);
  EXPECT_LT(worst, 1e-3);
}

TEST(EqualityConstraints, MotionStaysOnTheSphereAndBelowThePlane) {
  // s' = u in 3-D, l(s) = |s|^2 - 1 = 0 and k(s) = s_z - 0.5 <= 0: U = 2 actions.
  ConstraintSet set(3);
  set.add_equality("sphere", 1, [](const Eigen::Ref<const VectorXd>& s, const Eigen::Ref<const VectorXd>&,
                                   Eigen::Ref<VectorXd> v, Eigen::Ref<MatrixXd> j, Eigen::Ref<MatrixXd>) {
    v[0] = s.squaredNorm() - 1.0;
    j = 2.0 * s.transpose();
  });
  set.add_inequality("plane", 1, [](const Eigen::Ref<const VectorXd>& s, const Eigen::Ref<const VectorXd>&,
                                    Eigen::Ref<VectorXd> v, Eigen::Ref<MatrixXd> j, Eigen::Ref<MatrixXd>) {
    v[0] = s[2] - 0.5;
    j(0, 2) = 1.0;
  });
  AtacomConfig cfg;
  cfg.lambda = 10.0;
  cfg.beta = 5.0;
  AtacomController ctl(std::make_shared<VelocityControlledSystem>(3), set, cfg);
  ASSERT_EQ(ctl.action_dim(), 2);
  std::mt19937 rng(2);
  std::uniform_real_distribution<double> u01(-1.0, 1.0);
  VectorXd s(3), us(3), a(2);
  s << 1.0, 0.0, 0.0;
  double worst_l = 0, worst_k = -1;
  for (int i = 0; i < 20000; ++i) {
    if (i % 20 == 0) a << u01(rng), u01(rng);
    ctl.step(s, a, us);
    EXPECT_LT((ctl.jacobian_u() * ctl.tangent_basis()).cwiseAbs().maxCoeff(), 1e-9);
    s += 1e-3 * us;
    worst_l = std::max(worst_l, std::abs(s.squaredNorm() - 1.0));
    worst_k = std::max(worst_k, s[2] - 0.5);
  }
  std::printf("equality: max |l| %.3e, max k %.3e\n", worst_l, worst_k);
  EXPECT_LT(worst_l, 1e-3);
  EXPECT_LT(worst_k, 1e-4);
}

// Example 7: a robot with constant action [1, 0] and an obstacle moving diagonally through its path.
struct Example7 {
  double final_y = 0;
  double heading_error = 0;  // integral of |heading - 0| while the obstacle recedes [rad s]
  double worst = -1e9;
};
Example7 run_example7(bool clipping, VelocityObservation obs) {
  const double eta = 0.5;
  ConstraintSet set(2, 2);
  set.add_inequality("obstacle", 1, [eta](const Eigen::Ref<const VectorXd>& q, const Eigen::Ref<const VectorXd>& z,
                                          Eigen::Ref<VectorXd> v, Eigen::Ref<MatrixXd> jq, Eigen::Ref<MatrixXd> jz) {
    const Eigen::Vector2d d = q - z;
    const double n = d.norm();
    v[0] = -n + eta;
    jq = -d.transpose() / n;
    jz = d.transpose() / n;
  });
  AtacomConfig cfg;
  cfg.drift_clipping = clipping;
  cfg.velocity_observation = obs;
  cfg.period = 0.01;
  cfg.lambda = 10.0;
  cfg.beta = 4.0;
  AtacomController ctl(std::make_shared<VelocityControlledSystem>(2), set, cfg);
  VectorXd q(2), z(2), zd(2), us(2), a(2);
  q << -1.0, 0.0;
  z << 1.0, 1.0;
  zd << -0.5, -0.5;
  a << 1.0, 0.0;
  Example7 out;
  for (int i = 0; i < 500; ++i) {
    ctl.step(q, z, zd, a, us);
    // Once the obstacle moves away (drift < 0), measure how far the heading is off [1, 0].
    if (ctl.drift()[0] <= 0.0 && ctl.constraint_values()[0] < 0.0 && (q - z).dot(zd) < 0.0)
      out.heading_error += 0.01 * std::abs(std::atan2(us[1], us[0]));
    q += 0.01 * us;
    z += 0.01 * zd;
    out.worst = std::max(out.worst, eta - (q - z).norm());
  }
  out.final_y = q[1];
  return out;
}

TEST(DynamicEnvironment, Example7DriftClippingRecoversTheOriginalDirection) {
  const Example7 clip = run_example7(true, VelocityObservation::exact);
  const Example7 noclip = run_example7(false, VelocityObservation::exact);
  std::printf("Example 7: heading error while the obstacle recedes: with clipping %.4f rad s, without %.4f; "
              "final y %.3f / %.3f; max k %.2e / %.2e\n", clip.heading_error, noclip.heading_error, clip.final_y,
              noclip.final_y, clip.worst, noclip.worst);
  EXPECT_LT(clip.worst, 1e-3);
  EXPECT_LT(noclip.worst, 1e-3);
  // With clipping the receding obstacle does not pull the robot along: the heading is restored.
  EXPECT_LT(clip.heading_error, noclip.heading_error);
}

TEST(DynamicEnvironment, VelocityObservationModes) {
  ConstraintSet set(1, 1);
  set.add_inequality("gap", 1, [](const Eigen::Ref<const VectorXd>& q, const Eigen::Ref<const VectorXd>& z,
                                  Eigen::Ref<VectorXd> v, Eigen::Ref<MatrixXd> jq, Eigen::Ref<MatrixXd> jz) {
    v[0] = z[0] - q[0];  // stay at or above the moving floor z
    jq(0, 0) = -1.0;
    jz(0, 0) = 1.0;
  });
  VectorXd us(1);
  const VectorXd q = VectorXd::Constant(1, 1.0), a = VectorXd::Zero(1);
  for (auto obs : {VelocityObservation::exact, VelocityObservation::finite_difference, VelocityObservation::none}) {
    AtacomConfig cfg;
    cfg.velocity_observation = obs;
    cfg.period = 0.1;
    AtacomController ctl(std::make_shared<VelocityControlledSystem>(1), set, cfg);
    ctl.step(q, VectorXd::Constant(1, 0.0), VectorXd::Constant(1, 2.0), a, us);
    ctl.step(q, VectorXd::Constant(1, 0.3), VectorXd::Constant(1, 2.0), a, us);
    const double expected = obs == VelocityObservation::exact ? 2.0 : obs == VelocityObservation::finite_difference ? 3.0 : 0.0;
    EXPECT_NEAR(ctl.drift()[0], expected, 1e-12) << to_string(obs);
    ctl.reset();
  }
}

TEST(AtacomConfigIo, ReadsEveryKeyAndRejectsBadValues) {
  const AtacomConfig c = config::load_config_string<AtacomConfig>(
      "lambda: 3\nslack: linear\nbeta: 4\nslack_tolerance: 1e-7\ndrift_compensation: true\n"
      "drift_clipping: false\nbasis: svd\nsmooth_basis: false\nrank_threshold: 1e-9\n"
      "feasibility_tolerance: 1e-7\nvelocity_observation: finite_difference\nperiod: 0.01\n"
      "velocity_limit: [1, 2]\n",
      "test.yaml");
  EXPECT_EQ(c.lambda, 3.0);
  EXPECT_EQ(c.slack, SlackType::linear);
  EXPECT_EQ(c.beta, 4.0);
  EXPECT_FALSE(c.drift_clipping);
  EXPECT_EQ(c.basis, BasisMethod::svd);
  EXPECT_FALSE(c.smooth_basis);
  EXPECT_EQ(c.velocity_observation, VelocityObservation::finite_difference);
  EXPECT_EQ(c.velocity_limit.size(), 2u);
  EXPECT_THROW(config::load_config_string<AtacomConfig>("slack: cubic\n", "t.yaml"), config::ConfigError);
  EXPECT_THROW(config::load_config_string<AtacomConfig>("lambda: -1\n", "t.yaml"), config::ConfigError);
  EXPECT_THROW(config::load_config_string<AtacomConfig>("lamda: 1\n", "t.yaml"), config::ConfigError);
}

}  // namespace
}  // namespace airhockey::atacom
