// The MuJoCo physics core: model geometry, puck damping, rim restitution, drift field, referee,
// and the robot driver tracking, limits, safe stop and a scripted hit on the real model.
#include <gtest/gtest.h>

#include <mujoco/mujoco.h>

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include "iiwa_kinematics/iiwa_kinematics.hpp"
#include "physics/physics_core.hpp"
#include "physics/simulation.hpp"

namespace ph = airhockey::physics;
namespace rd = airhockey::robot_driver;
using ph::JointArray;

namespace {

// The home pose: the mallet at (0.65, 0, 0.1645) in the robot frame.
JointArray home_pose(const ph::PhysicsCore& core) {
  JointArray q{};
  const JointArray seed{0, 0.7, 0, -1.3, 0, 1.0, 0};
  EXPECT_TRUE(core.solve_mallet_ik({0.65 - 1.51, 0.0, 0.1645 - 0.1}, seed, q));
  return q;
}

// Straight normal impact on the +y rim at speed v; returns |vy after| / |vy before| measured on
// the ticks just before the first and just after the last contact tick.
double measure_restitution(ph::PhysicsCore& core, double v) {
  core.reset();
  core.set_puck_state({0.0, 0.519 - 0.03165 - 0.02, 0.0, 0.0, v, 0.0});
  std::vector<ph::Contact> contacts;
  double before = 0.0;
  bool touched = false;
  for (int k = 0; k < 2000; ++k) {
    const double vy = core.puck_state().vy;
    core.tick(JointArray{});
    core.contacts(contacts);
    if (!contacts.empty() && !touched) {
      touched = true;
      before = vy;
    }
    if (touched && contacts.empty()) return -core.puck_state().vy / before;
  }
  return -1.0;
}

}  // namespace

TEST(PhysicsModel, ChainMatchesTheFactsSheet) {
  ph::PhysicsCore core;
  EXPECT_EQ(core.timestep(), 0.001);
  core.set_robot_state(JointArray{}, JointArray{});
  const ph::MalletPose m = core.mallet_pose();
  // Arm straight up: base z -0.1, links 1.261, flange + striker 0.585 to the universal joint.
  EXPECT_NEAR(m.position[0], -1.51, 1e-9);
  EXPECT_NEAR(m.position[1], 0.0, 1e-9);
  EXPECT_NEAR(m.position[2], -0.1 + 1.261 + 0.585, 1e-9);
  EXPECT_NEAR(m.elbow[2], -0.1 + 0.1575 + 0.2025 + 0.2045 + 0.2155, 1e-9);
  // A positive joint 2 angle leans the arm towards +x.
  JointArray q{};
  q[1] = 0.3;
  core.set_robot_state(q, JointArray{});
  EXPECT_GT(core.mallet_pose().position[0], -1.51 + 0.1);
  EXPECT_EQ(core.torque_limits()[0], 320.0);
  EXPECT_NEAR(core.position_upper_limits()[6], 3.05433, 1e-12);
}

namespace {
// Largest distances between the kinematics' points and the MuJoCo model's bodies and site over
// random configurations within the joint limits; `tip_checked` counts the configurations in
// which the mallet can hang vertically (link 7's z axis pointing down), where the kinematics'
// tip (vertical mallet) applies.
struct ChainErrors {
  double universal_joint = 0.0, tip = 0.0, wrist = 0.0, elbow = 0.0;
  int tip_checked = 0;
};
ChainErrors compare_with_kinematics(ph::PhysicsCore& core, const airhockey::kinematics::StrikerGeometry& g,
                                    int samples, unsigned seed) {
  namespace kin = airhockey::kinematics;
  const kin::IiwaKinematics k(g);
  const Eigen::Vector3d robot_in_table(-1.51, 0.0, -0.1);  // robot base frame origin, table frame
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  const JointArray upper = core.position_upper_limits();
  ChainErrors e;
  for (int n = 0; n < samples; ++n) {
    JointArray q{};
    kin::JointVector qk;
    for (std::size_t i = 0; i < 7; ++i) {
      q[i] = 0.98 * upper[i] * unit(rng);
      qk[static_cast<int>(i)] = q[i];
    }
    core.set_robot_state(q, JointArray{});
    const ph::MalletPose m = core.mallet_pose();
    const kin::LinkFrames f = k.forward(qk);
    auto dist = [&](const ph::Vec3& mj, const Eigen::Vector3d& robot) {
      return (Eigen::Vector3d(mj[0], mj[1], mj[2]) - (robot + robot_in_table)).norm();
    };
    e.universal_joint = std::max(e.universal_joint, dist(m.position, f.mallet));
    e.wrist = std::max(e.wrist, dist(m.wrist, f.link[7].translation()));
    e.elbow = std::max(e.elbow, dist(m.elbow, f.link[4].translation()));
    if (f.link[7].linear().col(2).z() < -0.05) {
      ++e.tip_checked;
      e.tip = std::max(e.tip, dist(m.tip, f.mallet_tip));
    }
  }
  return e;
}
}  // namespace

// The one source of the striker geometry: the shipped constraints file places the model's
// universal joint, and the kinematics (constraints, safety, task) computes the same points.
TEST(PhysicsModel, StrikerMatchesTheKinematicsOverRandomConfigurations) {
  const airhockey::kinematics::StrikerGeometry shipped = ph::load_default_simulation_config("nominal").striker;
  // The lab's robot: universal joint 0.585 m from the joint 7 frame, tip 0.0645 m below it.
  EXPECT_NEAR(shipped.universal_joint_distance(), 0.585, 1e-12);
  EXPECT_NEAR(shipped.mallet_tip_offset, 0.0645, 1e-12);
  ph::PhysicsCore core(ph::default_model_path(), ph::Profile{}, shipped);
  const ChainErrors e = compare_with_kinematics(core, shipped, 2000, 11);
  std::printf("RESULT striker_vs_mujoco universal_joint=%.3e tip=%.3e wrist=%.3e elbow=%.3e tip_checked=%d of 2000\n",
              e.universal_joint, e.tip, e.wrist, e.elbow, e.tip_checked);
  EXPECT_LT(e.universal_joint, 1e-9);
  EXPECT_LT(e.tip, 1e-9);
  EXPECT_LT(e.wrist, 1e-9);
  EXPECT_LT(e.elbow, 1e-9);
  EXPECT_GT(e.tip_checked, 500);
}

TEST(PhysicsModel, TheModelFollowsTheStrikerConfigNotTheFile) {
  // Another striker: the model's universal joint moves with it (the MJCF holds 0.585).
  airhockey::kinematics::StrikerGeometry longer;
  longer.flange_length = 0.045;
  longer.striker_length = 0.585;
  ph::PhysicsCore core(ph::default_model_path(), ph::Profile{}, longer);
  const ChainErrors e = compare_with_kinematics(core, longer, 300, 12);
  EXPECT_LT(e.universal_joint, 1e-9);
  EXPECT_LT(e.tip, 1e-9);
  // And the 0.585 m model does not match the 0.63 m kinematics: the comparison sees 4.5 cm.
  ph::PhysicsCore shipped_core;
  const ChainErrors wrong = compare_with_kinematics(shipped_core, longer, 300, 12);
  EXPECT_NEAR(wrong.universal_joint, 0.045, 1e-9);
  // A mallet tip that disagrees with the model's mallet is refused; so is a non-positive striker.
  airhockey::kinematics::StrikerGeometry bad_tip;
  bad_tip.mallet_tip_offset = 0.07;
  EXPECT_THROW(ph::PhysicsCore(ph::default_model_path(), ph::Profile{}, bad_tip), std::runtime_error);
  airhockey::kinematics::StrikerGeometry none;
  none.flange_length = 0.0;
  none.striker_length = 0.0;
  EXPECT_THROW(ph::PhysicsCore(ph::default_model_path(), ph::Profile{}, none), std::invalid_argument);
}

TEST(PhysicsModel, HomePoseHasTheMalletOnTheTableAndHangingVertically) {
  ph::PhysicsCore core;
  const JointArray q = home_pose(core);
  core.set_robot_state(q, JointArray{});
  const ph::MalletPose m = core.mallet_pose();
  EXPECT_NEAR(m.position[0], -0.86, 1e-4);
  EXPECT_NEAR(m.position[2], 0.0645, 1e-4);
  EXPECT_NEAR(m.tip[2], 0.0, 1e-4);  // mallet tip on the surface
  EXPECT_NEAR(m.tip[0], m.position[0], 1e-6);
  EXPECT_GT(m.wrist[2] + 0.1, 0.25);  // robot frame, the paper's wrist/elbow constraints
  EXPECT_GT(m.elbow[2] + 0.1, 0.25);
}

TEST(PhysicsModel, InverseDynamicsMatchesTheForwardDynamics) {
  // Apply tau = ID(qdd) with no damping/friction: MuJoCo's forward dynamics gives back qdd.
  ph::Profile p;
  p.robot.joint_damping_scale = 0.0;
  p.robot.joint_friction_scale = 0.0;
  ph::PhysicsCore core(ph::default_model_path(), p);
  core.set_robot_state(home_pose(core), JointArray{0.1, -0.2, 0.3, 0.1, -0.1, 0.2, 0.3});
  const JointArray qdd{0.5, -1.0, 2.0, 0.3, -0.7, 1.5, -2.0};
  const JointArray tau = core.inverse_dynamics(qdd);
  const JointArray qd0 = core.robot_state().qd;
  core.tick(tau);
  const JointArray qd1 = core.robot_state().qd;
  for (std::size_t i = 0; i < 7; ++i) EXPECT_NEAR((qd1[i] - qd0[i]) / 0.001, qdd[i], 0.05) << i;
}

TEST(Puck, DeceleratesAsTheDampingPredicts) {
  ph::PhysicsCore core;  // nominal: damping 0.005 N s/m, mass 0.01 kg -> rate 0.5 1/s
  core.set_puck_state({-0.8, 0.0, 0.0, 1.0, 0.0, 0.0});
  const double rate = core.profile().puck.linear_damping / 0.01;
  for (int k = 1; k <= 1500; ++k) {
    core.tick(JointArray{});
    if (k == 500 || k == 1500) {
      const double t = k * 1e-3;
      EXPECT_NEAR(core.puck_state().vx, std::exp(-rate * t), 2e-3) << "t = " << t;
      EXPECT_NEAR(core.puck_state().x, -0.8 + (1.0 - std::exp(-rate * t)) / rate, 2e-3);
    }
  }
  EXPECT_NEAR(core.puck_state().vy, 0.0, 1e-12);
}

TEST(Puck, RimRestitutionMatchesTheProfileWithinTolerance) {
  // Stated tolerance: +-0.05 on the normal restitution over 0.3 .. 4 m/s (the soft contact's
  // first-touch phase within the 1 ms step makes it vary by a few hundredths).
  for (double e : {0.7424, 0.9}) {
    ph::Profile p;
    p.puck.rim_restitution = e;
    ph::PhysicsCore core(ph::default_model_path(), p);
    for (double v : {0.3, 1.0, 2.0, 4.0}) {
      const double measured = measure_restitution(core, v);
      EXPECT_NEAR(measured, e, 0.05) << "e " << e << " at " << v << " m/s";
    }
  }
}

TEST(Puck, RimFrictionTurnsTangentialVelocityIntoSpin) {
  ph::PhysicsCore core;
  core.set_puck_state({0.0, 0.3, 0.0, 1.0, 1.0, 0.0});
  for (int k = 0; k < 600; ++k) core.tick(JointArray{});
  const ph::PuckState s = core.puck_state();
  EXPECT_LT(s.vy, 0.0);                     // bounced off the +y rim
  EXPECT_GT(std::abs(s.yaw_rate), 1.0);     // picked up spin from the rim's friction
  EXPECT_LT(s.vx, 1.0 * std::exp(-0.5 * 0.6) - 0.01);  // lost tangential speed to the rim
  EXPECT_GE(core.events().rim_hits, 1);
}

TEST(Puck, DriftFieldMovesARestingPuckAsConfigured) {
  ph::Profile p;
  p.drift.accel_left = {0.0, 0.03};
  p.drift.accel_right = {0.0, 0.01};
  p.drift.blend_width = 0.05;
  ph::PhysicsCore core(ph::default_model_path(), p);
  const double k = p.puck.linear_damping / 0.01;
  const double t = 2.0;
  for (double y0 : {0.2, -0.3}) {
    core.reset();
    core.set_puck_state({0.0, y0, 0.0, 0.0, 0.0, 0.0});
    for (int i = 0; i < 2000; ++i) core.tick(JointArray{});
    // The configured acceleration of that half (accel_left on +y, accel_right on -y), not the
    // function under test: at 4 blend widths and more from y = 0 the blend adds under 0.1 %.
    const double a = y0 > 0 ? p.drift.accel_left[1] : p.drift.accel_right[1];
    // x(t) = a/k (t - (1 - e^{-kt}) / k) under constant acceleration a and damping rate k.
    const double expected = a / k * (t - (1.0 - std::exp(-k * t)) / k);
    EXPECT_NEAR(core.puck_state().y - y0, expected, 0.03 * expected) << "y0 " << y0;
    EXPECT_NEAR(core.puck_state().x, 0.0, 1e-9);
  }
  // The +y side drifts about three times as much as the -y side, as configured.
  ph::PhysicsCore nominal;
  nominal.set_puck_state({0.0, 0.2, 0.0, 0.0, 0.0, 0.0});
  for (int i = 0; i < 2000; ++i) nominal.tick(JointArray{});
  EXPECT_NEAR(nominal.puck_state().y, 0.2, 1e-12);
}

TEST(Referee, ReportsAGoalIntoTheFarGoal) {
  ph::PhysicsCore core;
  core.set_puck_state({0.5, 0.02, 0.0, 2.0, 0.0, 0.0});
  for (int i = 0; i < 600; ++i) core.tick(JointArray{});
  EXPECT_EQ(core.events().outcome, ph::Outcome::kGoalAway);
  EXPECT_GT(core.events().outcome_stamp_ns, 0);
  core.set_puck_state({-0.5, 0.0, 0.0, -2.0, 0.0, 0.0});
  core.clear_events();
  for (int i = 0; i < 600; ++i) core.tick(JointArray{});
  EXPECT_EQ(core.events().outcome, ph::Outcome::kGoalHome);
}

TEST(Referee, APuckAtTheRimIsNoGoal) {
  ph::PhysicsCore core;
  core.set_puck_state({0.5, 0.3, 0.0, 2.0, 0.0, 0.0});  // hits the short rim beside the goal
  for (int i = 0; i < 600; ++i) core.tick(JointArray{});
  EXPECT_EQ(core.events().outcome, ph::Outcome::kNone);
  EXPECT_LT(core.puck_state().vx, 0.0);
}

TEST(Physics, RejectsBadStates) {
  ph::PhysicsCore core;
  EXPECT_THROW(core.set_puck_state({std::nan(""), 0, 0, 0, 0, 0}), std::invalid_argument);
  JointArray q{};
  q[1] = 2.5;
  EXPECT_THROW(core.set_robot_state(q, JointArray{}), std::invalid_argument);
  EXPECT_THROW(ph::PhysicsCore("/nonexistent.xml"), std::runtime_error);
}

// ---- the driver on the MuJoCo model -------------------------------------------------------

namespace {
struct Arm {
  ph::PhysicsCore core;
  rd::RobotDriver driver;
  ph::CoreDynamics dynamics{core};
  explicit Arm(const ph::Profile& p = {}, const rd::DriverConfig& c = {})
      : core(ph::default_model_path(), p), driver(c) {}
  void start(const JointArray& q) {
    core.set_robot_state(q, JointArray{});
    driver.reset(q, core.time_ns());
  }
  void tick() {
    const ph::RobotState s = core.robot_state();
    core.tick(driver.update(core.time_ns(), s.q, s.qd, dynamics));
  }
  void period(const JointArray& cmd, bool send = true) {
    if (send) driver.set_command(cmd, core.time_ns());
    for (int k = 0; k < 20; ++k) tick();
  }
};
}  // namespace

TEST(DriverOnModel, TracksACommandedVelocityProfileWithBoundedError) {
  Arm arm;
  arm.start(home_pose(arm.core));
  double peak = 0.0;
  for (int p = 0; p < 100; ++p) {  // 2 s of a smooth multi-joint profile
    JointArray cmd{};
    for (std::size_t i = 0; i < 7; ++i) cmd[i] = 0.4 * std::sin(M_PI * p * 0.02 + 0.7 * static_cast<double>(i));
    arm.period(cmd);
    peak = std::max(peak, arm.driver.status().max_abs_tracking_error);
  }
  EXPECT_LT(peak, 5e-3);  // rad
  EXPECT_EQ(arm.driver.status().resyncs, 0u);
}

TEST(DriverOnModel, NeverExceedsPositionVelocityOrTorqueLimits) {
  Arm arm;
  arm.start(home_pose(arm.core));
  const rd::JointLimits& lim = arm.driver.config().limits;
  for (int p = 0; p < 150; ++p) {
    // Saturating commands that drive every joint into a limit and back.
    JointArray cmd{};
    const double sign = (p / 40) % 2 == 0 ? 1.0 : -1.0;
    for (std::size_t i = 0; i < 7; ++i) cmd[i] = sign * (i % 2 == 0 ? 5.0 : -5.0);
    arm.driver.set_command(cmd, arm.core.time_ns());
    for (int k = 0; k < 20; ++k) {
      arm.tick();
      const ph::RobotState s = arm.core.robot_state();
      for (std::size_t i = 0; i < 7; ++i) {
        ASSERT_LE(std::abs(s.q[i]), lim.position_upper[i]) << "joint " << i + 1;
        ASSERT_LE(std::abs(s.qd[i]), lim.velocity[i]) << "joint " << i + 1 << " period " << p;
        ASSERT_LE(std::abs(s.tau[i]), lim.torque[i] + 1e-9) << "joint " << i + 1;
      }
    }
  }
  EXPECT_GT(arm.driver.status().position_clamps, 0u);
}

TEST(DriverOnModel, ACommandStreamThatStopsBringsTheArmToRest) {
  rd::DriverConfig cfg;  // default timeout: 2 control periods
  Arm arm({}, cfg);
  arm.start(home_pose(arm.core));
  const JointArray cmd{0.8, 0.5, -0.8, 0.6, 1.0, -1.0, 1.2};
  for (int p = 0; p < 15; ++p) arm.period(cmd);
  const std::int64_t last = arm.core.time_ns() - 20000000;
  // Configured bound: timeout + one period to notice + the stop at the reference deceleration
  // + one period, then 0.1 s for the PD loop to settle.
  double stop = 0.0;
  for (std::size_t i = 0; i < 7; ++i)
    stop = std::max(stop, std::abs(cmd[i]) / (cfg.reference_limit_scale * cfg.limits.acceleration[i]));
  const double bound = cfg.command_timeout_s + 2 * cfg.control_period_s + stop + 0.1;
  while ((arm.core.time_ns() - last) * 1e-9 < bound) arm.tick();
  EXPECT_EQ(arm.driver.status().mode, rd::DriverMode::kStopped);
  for (double v : arm.core.robot_state().qd) EXPECT_LT(std::abs(v), 0.02);
}

TEST(DriverOnModel, AScriptedHitMovesThePuckTowardsTheFarGoal) {
  Arm arm;
  const JointArray home = home_pose(arm.core);
  arm.start(home);
  arm.core.set_puck_state({-0.6, 0.0, 0.0, 0.0, 0.0, 0.0});
  // Cartesian push along +x at 1.2 m/s: qd = J^+ v from MuJoCo's Jacobian of the mallet.
  const mjModel* m = arm.core.model();
  const int uj = mj_name2id(m, mjOBJ_BODY, "striker_joint_link");
  std::vector<double> jac(static_cast<std::size_t>(3 * m->nv));
  bool hit = false;
  for (int p = 0; p < 40 && !hit; ++p) {
    mj_jacBody(m, arm.core.data(), jac.data(), nullptr, uj);
    // Columns of the 7 arm dofs (dofs 3..9 after the puck's 3).
    Eigen::Matrix<double, 3, 7> J;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 7; ++c) J(r, c) = jac[static_cast<std::size_t>(r * m->nv + 3 + c)];
    const ph::MalletPose mp = arm.core.mallet_pose();
    const Eigen::Vector3d v(1.2, -2.0 * mp.position[1], -2.0 * (mp.position[2] - 0.0645));
    const Eigen::Matrix<double, 7, 1> qd =
        J.transpose() * (J * J.transpose() + 1e-6 * Eigen::Matrix3d::Identity()).inverse() * v;
    JointArray cmd{};
    for (std::size_t i = 0; i < 7; ++i) cmd[i] = qd[static_cast<Eigen::Index>(i)];
    arm.period(cmd);
    hit = arm.core.events().mallet_hits > 0;
  }
  ASSERT_TRUE(hit);
  // Then stop commanding and watch the puck travel.
  for (int k = 0; k < 1000; ++k) arm.tick();
  const ph::PuckState s = arm.core.puck_state();
  EXPECT_GT(s.vx, 0.3);
  EXPECT_GT(s.x, 0.0);
  EXPECT_LT(std::abs(s.y), 0.3);
}
