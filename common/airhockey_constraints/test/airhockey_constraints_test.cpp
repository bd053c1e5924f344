// The 21 air hockey constraints: values and Jacobians, the YAML config, and bad input.
#include <cstdlib>
#include <random>

#include <gtest/gtest.h>

#include "airhockey_constraints/airhockey_constraints.hpp"

namespace airhockey::airhockey_constraints {
namespace {

std::string repo_config() {
  const char* src = std::getenv("AIRHOCKEY_SOURCE_DIR");
  return std::string(src ? src : ".") + "/configs/atacom/airhockey_constraints.yaml";
}

TEST(AirHockeyConstraints, ValuesMatchTheirDefinitions) {
  AirHockeyConstraintConfig c;
  const atacom::ConstraintSet set = make_constraint_set(c);
  ASSERT_EQ(set.num_inequality(), kNumConstraints);
  kinematics::IiwaKinematics kin;
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-2.0, 2.0);
  for (int t = 0; t < 100; ++t) {
    kinematics::JointVector q;
    for (int i = 0; i < 7; ++i) q[i] = u(rng);
    const Eigen::VectorXd k = set.values(q);
    const auto f = kin.forward(q);
    for (int i = 0; i < 7; ++i) {
      EXPECT_DOUBLE_EQ(k[i], q[i] - 0.95 * c.joint_position_limit[static_cast<std::size_t>(i)]);
      EXPECT_DOUBLE_EQ(k[7 + i], -0.95 * c.joint_position_limit[static_cast<std::size_t>(i)] - q[i]);
    }
    EXPECT_NEAR(k[14], 0.58415 - f.mallet.x(), 1e-12);
    EXPECT_NEAR(k[15], -0.47085 - f.mallet.y(), 1e-12);
    EXPECT_NEAR(k[16], f.mallet.y() - 0.47085, 1e-12);
    EXPECT_NEAR(k[17], 0.1445 - f.mallet.z(), 1e-12);
    EXPECT_NEAR(k[18], f.mallet.z() - 0.1845, 1e-12);
    EXPECT_NEAR(k[19], 0.25 - f.link[7].translation().z(), 1e-12);
    EXPECT_NEAR(k[20], 0.25 - f.link[4].translation().z(), 1e-12);
  }
  EXPECT_EQ(row_name(18), "mallet_z_max");
  EXPECT_EQ(row_name(3), "joint_upper[3]");
}

TEST(AirHockeyConstraints, JacobiansMatchFiniteDifferences) {
  const atacom::ConstraintSet set = make_constraint_set({});
  std::mt19937 rng(4);
  std::uniform_real_distribution<double> u(-2.0, 2.0);
  Eigen::VectorXd v(21), vp(21), vm(21);
  Eigen::MatrixXd j(21, 7), jd(21, 7), jz(21, 0);
  double worst = 0;
  for (int t = 0; t < 200; ++t) {
    Eigen::VectorXd q(7);
    for (int i = 0; i < 7; ++i) q[i] = u(rng);
    set.evaluate(q, Eigen::VectorXd(), v, j, jz);
    for (int c = 0; c < 7; ++c) {
      Eigen::VectorXd qp = q, qm = q;
      qp[c] += 1e-6;
      qm[c] -= 1e-6;
      set.evaluate(qp, Eigen::VectorXd(), vp, jd, jz);
      set.evaluate(qm, Eigen::VectorXd(), vm, jd, jz);
      const double err = ((vp - vm) / 2e-6 - j.col(c)).cwiseAbs().maxCoeff();
      worst = std::max(worst, err);
    }
  }
  std::printf("21 constraints: largest |J - J_fd| %.2e\n", worst);
  EXPECT_LT(worst, 1e-7);
}

TEST(AirHockeyConstraints, RepositoryConfigLoadsAndTheStartPoseIsSafe) {
  const AirHockeyConstraintConfig c = load(repo_config());
  EXPECT_DOUBLE_EQ(c.mallet_z_set, 0.1645);
  EXPECT_EQ(c.atacom.velocity_limit.size(), 7u);
  EXPECT_TRUE(c.atacom.smooth_basis);
  auto ctl = make_controller(c);
  EXPECT_EQ(ctl->action_dim(), 7);
  // The robot start (IK to the mallet at (0.65, 0, 0.1645)) satisfies every constraint.
  kinematics::IiwaKinematics kin;
  kinematics::JointVector seed, q;
  seed << 0.0, 0.7, 0.0, -1.3, 0.0, 0.9, 0.0;
  ASSERT_TRUE(kin.solve_mallet_ik({0.65, 0.0, 0.1645}, seed, q));
  const Eigen::VectorXd k = make_constraint_set(c).values(q);
  for (int i = 0; i < kNumConstraints; ++i) EXPECT_LT(k[i], 0.0) << row_name(i);
}

TEST(AirHockeyConstraints, BadConfigNamesTheKey) {
  try {
    config::load_config_string<AirHockeyConstraintConfig>("beta:\n  joint: -1\n", "bad.yaml");
    FAIL() << "no error";
  } catch (const config::ConfigError& e) {
    EXPECT_EQ(e.key(), "beta.joint");
  }
  EXPECT_THROW(config::load_config_string<AirHockeyConstraintConfig>("mallet_z_tol: 0.1\n", "bad.yaml"),
               config::ConfigError);
  EXPECT_THROW(config::load_config_string<AirHockeyConstraintConfig>("atacom:\n  slack: quadratic\n", "bad.yaml"),
               config::ConfigError);
  AirHockeyConstraintConfig c;
  c.joint_limit_scale = 1.5;
  EXPECT_THROW(make_constraint_set(c), std::invalid_argument);
}

}  // namespace
}  // namespace airhockey::airhockey_constraints
