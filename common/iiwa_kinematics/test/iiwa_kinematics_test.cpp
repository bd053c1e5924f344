// Forward kinematics of the iiwa 14 with its striker, and the analytic Jacobians against
// central finite differences at random configurations.
#include <random>

#include <gtest/gtest.h>

#include "iiwa_kinematics/iiwa_kinematics.hpp"

namespace airhockey::kinematics {
namespace {

JointVector random_q(std::mt19937& rng) {
  const JointLimits l = iiwa14_limits();
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  JointVector q;
  for (int i = 0; i < kNumJoints; ++i) q[i] = u(rng) * l.position_upper[i];
  return q;
}

TEST(IiwaKinematics, ZeroConfigurationPointsStraightUp) {
  IiwaKinematics kin;
  const LinkFrames f = kin.forward(JointVector::Zero());
  // Heights of the joint frames: 0.1575, 0.36, 0.5645, 0.78, 0.9645, 1.18, 1.261.
  const double z[] = {0.0, 0.1575, 0.36, 0.5645, 0.78, 0.9645, 1.18, 1.261};
  for (int i = 0; i <= kNumJoints; ++i) {
    EXPECT_NEAR(f.link[static_cast<std::size_t>(i)].translation().z(), z[i], 1e-12) << i;
    EXPECT_NEAR(f.link[static_cast<std::size_t>(i)].translation().head<2>().norm(), 0.0, 1e-12);
  }
  // The lab's robot: the universal joint 0.585 m from the joint 7 frame (flange 0.07 + striker 0.515).
  EXPECT_NEAR(f.mallet.z(), 1.261 + 0.585, 1e-12);
  EXPECT_NEAR(f.flange.translation().z(), 1.261 + 0.07, 1e-12);
  // Joint axes alternate between vertical and horizontal.
  EXPECT_NEAR(f.link[1].linear().col(2).z(), 1.0, 1e-12);
  EXPECT_NEAR(std::abs(f.link[2].linear().col(2).y()), 1.0, 1e-12);
  EXPECT_NEAR(f.link[3].linear().col(2).z(), 1.0, 1e-12);
  EXPECT_NEAR(std::abs(f.link[4].linear().col(2).y()), 1.0, 1e-12);
  EXPECT_NEAR(f.link[7].linear().col(2).z(), 1.0, 1e-12);
}

TEST(IiwaKinematics, PositiveJointTwoLeansTowardsPlusX) {
  IiwaKinematics kin;
  JointVector q = JointVector::Zero();
  q[1] = 0.3;
  EXPECT_GT(kin.mallet_position(q).x(), 0.1);
}

TEST(IiwaKinematics, RotationsStayOrthonormal) {
  std::mt19937 rng(7);
  IiwaKinematics kin;
  for (int trial = 0; trial < 100; ++trial) {
    const LinkFrames f = kin.forward(random_q(rng));
    for (const auto& t : f.link) {
      EXPECT_LT((t.linear().transpose() * t.linear() - Eigen::Matrix3d::Identity()).norm(), 1e-12);
      EXPECT_NEAR(t.linear().determinant(), 1.0, 1e-12);
    }
    // The distance shoulder (link 2) -> elbow (link 4) is 0.42 m, elbow -> wrist (link 6) 0.40 m.
    EXPECT_NEAR((f.link[4].translation() - f.link[2].translation()).norm(), 0.42, 1e-12);
    EXPECT_NEAR((f.link[6].translation() - f.link[4].translation()).norm(), 0.40, 1e-12);
    EXPECT_NEAR((f.mallet - f.link[7].translation()).norm(), 0.585, 1e-12);
  }
}

TEST(IiwaKinematics, JacobiansMatchFiniteDifferences) {
  std::mt19937 rng(42);
  IiwaKinematics kin;
  constexpr double h = 1e-6;
  double worst = 0.0;
  for (int trial = 0; trial < 200; ++trial) {
    const JointVector q = random_q(rng);
    for (int link = 0; link <= kNumJoints + 1; ++link) {
      // link == 8 stands for the mallet.
      auto pos = [&](const JointVector& x) {
        return link == 8 ? kin.mallet_position(x) : kin.link_position(x, link);
      };
      const PositionJacobian j = link == 8 ? kin.mallet_jacobian(q) : kin.link_jacobian(q, link);
      PositionJacobian fd;
      for (int c = 0; c < kNumJoints; ++c) {
        JointVector qp = q, qm = q;
        qp[c] += h;
        qm[c] -= h;
        fd.col(c) = (pos(qp) - pos(qm)) / (2 * h);
      }
      const double err = (j - fd).cwiseAbs().maxCoeff();
      worst = std::max(worst, err);
      ASSERT_LT(err, 1e-7) << "link " << link << " trial " << trial;
    }
    // The one-pass constraint points agree with the separate calls.
    IiwaKinematics::Points pts;
    kin.constraint_points(q, pts);
    EXPECT_LT((pts.mallet_jacobian - kin.mallet_jacobian(q)).norm(), 1e-12);
    EXPECT_LT((pts.wrist_jacobian - kin.link_jacobian(q, 7)).norm(), 1e-12);
    EXPECT_LT((pts.elbow_jacobian - kin.link_jacobian(q, 4)).norm(), 1e-12);
  }
  std::printf("largest |J - J_fd| over 200 configurations and 9 points: %.3e\n", worst);
}

TEST(IiwaKinematics, MalletIkReachesTheStartPose) {
  IiwaKinematics kin;
  JointVector seed;
  seed << 0.0, 0.7, 0.0, -1.3, 0.0, 0.9, 0.0;
  JointVector q;
  const Eigen::Vector3d target(0.65, 0.0, 0.1645);
  ASSERT_TRUE(kin.solve_mallet_ik(target, seed, q));
  EXPECT_LT((kin.mallet_position(q) - target).norm(), 1e-6);
  const JointLimits l = iiwa14_limits();
  EXPECT_TRUE((q.cwiseAbs().array() <= l.position_upper.array()).all());
}

TEST(IiwaKinematics, BadArgumentsThrow) {
  IiwaKinematics kin;
  EXPECT_THROW(kin.link_position(JointVector::Zero(), 8), std::out_of_range);
  EXPECT_THROW(kin.link_jacobian(JointVector::Zero(), -1), std::out_of_range);
  StrikerGeometry g;
  g.striker_length = std::nan("");
  EXPECT_THROW(IiwaKinematics{g}, std::invalid_argument);
}

TEST(IiwaKinematics, TableFrameConversionRoundTrips) {
  const Eigen::Vector3d p(0.3, -0.2, 0.05);
  EXPECT_LT((robot_to_table(table_to_robot(p)) - p).norm(), 1e-15);
  EXPECT_NEAR(robot_to_table(Eigen::Vector3d(0, 0, 0)).x(), -1.51, 1e-15);
}

}  // namespace
}  // namespace airhockey::kinematics
