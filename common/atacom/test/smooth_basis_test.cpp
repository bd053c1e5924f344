// Algorithm 3: along a fine path the smooth basis moves continuously (changes bounded by a
// constant times the step), while the plain QR basis jumps.
#include <cmath>
#include <memory>

#include <gtest/gtest.h>

#include "atacom/controller.hpp"

namespace airhockey::atacom {
namespace {

using Eigen::MatrixXd;
using Eigen::VectorXd;

// Fig. 5: -(s1^2 + s2^2) + 1 <= 0 (connected) and cos(4 s1) + s2^2 - 0.8 <= 0 (disconnected).
ConstraintSet circle_set() {
  ConstraintSet set(2);
  set.add_inequality("circle", 1, [](const Eigen::Ref<const VectorXd>& s, const Eigen::Ref<const VectorXd>&,
                                     Eigen::Ref<VectorXd> v, Eigen::Ref<MatrixXd> j, Eigen::Ref<MatrixXd>) {
    v[0] = -(s[0] * s[0] + s[1] * s[1]) + 1.0;
    j << -2 * s[0], -2 * s[1];
  });
  return set;
}
ConstraintSet wave_set() {
  ConstraintSet set(2);
  set.add_inequality("wave", 1, [](const Eigen::Ref<const VectorXd>& s, const Eigen::Ref<const VectorXd>&,
                                   Eigen::Ref<VectorXd> v, Eigen::Ref<MatrixXd> j, Eigen::Ref<MatrixXd>) {
    v[0] = std::cos(4 * s[0]) + s[1] * s[1] - 0.8;
    j << -4 * std::sin(4 * s[0]), 2 * s[1];
  });
  return set;
}

struct PathStats {
  double max_ratio = 0;  // max |B(t+h) - B(t)|_F / |s(t+h) - s(t)|
  double max_jump = 0;   // max |B(t+h) - B(t)|_F
};

template <typename Path>
PathStats walk(const ConstraintSet& set, bool smooth, SlackType slack, Path path, int steps) {
  AtacomConfig cfg;
  cfg.smooth_basis = smooth;
  cfg.slack = slack;
  cfg.beta = 1.0;
  const int n = set.q_dim();
  AtacomController ctl(std::make_shared<VelocityControlledSystem>(n), set, cfg);
  VectorXd us(n);
  MatrixXd prev;
  VectorXd s_prev;
  PathStats st;
  for (int i = 0; i <= steps; ++i) {
    const VectorXd s = path(static_cast<double>(i) / steps);
    ctl.step(s, VectorXd::Zero(n), us);
    const MatrixXd b = ctl.tangent_basis();
    if (i > 0) {
      const double jump = (b - prev).norm();
      st.max_jump = std::max(st.max_jump, jump);
      st.max_ratio = std::max(st.max_ratio, jump / (s - s_prev).norm());
    }
    prev = b;
    s_prev = s;
  }
  return st;
}

TEST(SmoothBasis, ContinuousAroundTheCircleWhereQrJumps) {
  // A circle of radius 1.5 around the obstacle, 20000 steps (step 4.7e-4).
  auto path = [](double t) {
    VectorXd s(2);
    s << 1.5 * std::cos(2 * M_PI * t), 1.5 * std::sin(2 * M_PI * t);
    return s;
  };
  for (SlackType slack : {SlackType::linear, SlackType::exponential}) {
    const PathStats smooth = walk(circle_set(), true, slack, path, 20000);
    const PathStats plain = walk(circle_set(), false, slack, path, 20000);
    std::printf("circle (%s slack): smooth basis max |dB|/|ds| = %.3f (max jump %.2e); QR basis max jump = %.3f\n",
                slack == SlackType::linear ? "linear" : "exponential", smooth.max_ratio, smooth.max_jump, plain.max_jump);
    EXPECT_LT(smooth.max_ratio, 5.0);
    EXPECT_GT(plain.max_jump, 0.5);
  }
}

TEST(SmoothBasis, ContinuousAroundAComponentOfTheWaveManifold) {
  // A closed loop inside one component of the disconnected safe set (around s1 = pi/4, where
  // cos(4 s1) = -1); the first entry of J_k changes sign on it, which flips the QR basis.
  auto path = [](double t) {
    VectorXd s(2);
    s << M_PI / 4 + 0.25 * std::cos(2 * M_PI * t), 0.8 * std::sin(2 * M_PI * t);
    return s;
  };
  const PathStats smooth = walk(wave_set(), true, SlackType::exponential, path, 20000);
  const PathStats plain = walk(wave_set(), false, SlackType::exponential, path, 20000);
  std::printf("wave: smooth basis max |dB|/|ds| = %.3f; QR basis max jump = %.3f\n", smooth.max_ratio, plain.max_jump);
  // The wave curves faster than the circle (4 s1 in the cosine): a larger, still fixed, bound.
  EXPECT_LT(smooth.max_ratio, 10.0);
  EXPECT_GT(plain.max_jump, 0.5);
}

TEST(SmoothBasis, RandomPathsInHigherDimensionsStayContinuous) {
  // 5 controls, 4 constraints; a smooth random path; the smooth basis stays Lipschitz.
  ConstraintSet set(5);
  set.add_inequality("mix", 4, [](const Eigen::Ref<const VectorXd>& s, const Eigen::Ref<const VectorXd>&,
                                  Eigen::Ref<VectorXd> v, Eigen::Ref<MatrixXd> j, Eigen::Ref<MatrixXd>) {
    for (int i = 0; i < 4; ++i) {
      v[i] = std::sin(s[i] + 0.3 * s[i + 1]) - 2.0;
      j(i, i) = std::cos(s[i] + 0.3 * s[i + 1]);
      j(i, i + 1) = 0.3 * std::cos(s[i] + 0.3 * s[i + 1]);
    }
  });
  auto path = [](double t) {
    VectorXd s(5);
    for (int i = 0; i < 5; ++i) s[i] = 3.0 * std::sin(2 * M_PI * t * (i + 1) + i);
    return s;
  };
  const PathStats smooth = walk(set, true, SlackType::exponential, path, 20000);
  std::printf("5-D path: smooth basis max |dB|/|ds| = %.3f\n", smooth.max_ratio);
  EXPECT_LT(smooth.max_ratio, 5.0);
}

}  // namespace
}  // namespace airhockey::atacom
