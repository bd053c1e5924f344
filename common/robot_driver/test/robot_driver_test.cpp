// The driver's interpolation, limits and safe stop against a model-free plant: seven decoupled
// rigid joints with known inertia (so the inverse dynamics is exact) integrated at 1 kHz.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>

#include "config/config.hpp"
#include "robot_driver/robot_driver.hpp"

namespace rd = airhockey::robot_driver;
using rd::JointArray;

namespace {

constexpr std::int64_t kTickNs = 1000000;

// Decoupled joints: I qdd = tau - b qd (viscous friction the driver does not know about).
struct ToyPlant final : rd::DynamicsModel {
  JointArray inertia{2.0, 1.5, 0.8, 0.6, 0.2, 0.1, 0.02};
  JointArray damping{0.3, 0.2, 0.1, 0.2, 0.2, 0.1, 0.1};
  JointArray q{}, qd{};
  JointArray inverse_dynamics(const JointArray& qdd) override {
    JointArray tau{};
    for (std::size_t i = 0; i < 7; ++i) tau[i] = inertia[i] * qdd[i];
    return tau;
  }
  void step(const JointArray& tau, double dt) {
    for (std::size_t i = 0; i < 7; ++i) {
      qd[i] += dt * (tau[i] - damping[i] * qd[i]) / inertia[i];
      q[i] += dt * qd[i];
    }
  }
};

struct Rig {
  rd::RobotDriver driver;
  ToyPlant plant;
  std::int64_t now = 0;
  explicit Rig(const rd::DriverConfig& c = {}) : driver(c) { driver.reset(plant.q, 0); }
  // One control period: a command stamped now (unless `send` is false), then 20 ticks.
  void period(const JointArray& cmd, bool send = true) {
    if (send) driver.set_command(cmd, now);
    for (int k = 0; k < driver.ticks_per_period(); ++k) {
      const JointArray tau = driver.update(now, plant.q, plant.qd, plant);
      plant.step(tau, 1e-3);
      now += kTickNs;
    }
  }
};

}  // namespace

TEST(Cubic, HermiteMatchesItsEndConditions) {
  const auto s = rd::CubicSegment::hermite(0.3, -1.0, 0.5, 2.0, 0.02);
  double q, v, a;
  s.evaluate(0.0, q, v, a);
  EXPECT_NEAR(q, 0.3, 1e-12);
  EXPECT_NEAR(v, -1.0, 1e-12);
  s.evaluate(0.02, q, v, a);
  EXPECT_NEAR(q, 0.5, 1e-12);
  EXPECT_NEAR(v, 2.0, 1e-10);
  EXPECT_THROW(rd::CubicSegment::hermite(0, 0, 0, 0, 0.0), std::invalid_argument);
}

TEST(RobotDriver, TracksASinusoidalVelocityProfileWithBoundedError) {
  Rig rig;
  double peak = 0.0;
  for (int p = 0; p < 150; ++p) {  // 3 s
    JointArray cmd{};
    for (std::size_t i = 0; i < 7; ++i) cmd[i] = 0.5 * std::sin(2.0 * M_PI * 0.5 * p * 0.02 + static_cast<double>(i));
    rig.period(cmd);
    if (p > 5) peak = std::max(peak, rig.driver.status().max_abs_tracking_error);
  }
  EXPECT_EQ(rig.driver.status().mode, rd::DriverMode::kTracking);
  EXPECT_LT(peak, 2e-3);  // rad, with unmodelled viscous friction
  EXPECT_GT(rig.driver.status().peak_tracking_error, 0.0);
}

// Under saturating commands the plant (not only the driver's reference) stays within the velocity
// and position limits and the driver's torque within the torque limits; the reference
// acceleration stays within the acceleration limit. The plant's own acceleration does not: the
// feedback on top of the reference's feedforward reaches about 1.45 x the limit here (printed, not
// bounded), hence the name does not claim it.
TEST(RobotDriver, NeverExceedsVelocityPositionOrTorqueLimits) {
  Rig rig;
  const rd::JointLimits& lim = rig.driver.config().limits;
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-6.0, 6.0);  // far beyond every velocity limit
  double plant_v_ratio = 0.0, plant_a_ratio = 0.0;  // the plant's own velocity and acceleration
  for (int p = 0; p < 500; ++p) {
    JointArray cmd{};
    for (auto& c : cmd) c = u(rng);
    if (p % 50 < 25) cmd.fill(4.0);  // also drive every joint into its upper limit
    rig.driver.set_command(cmd, rig.now);
    for (int k = 0; k < 20; ++k) {
      const JointArray tau = rig.driver.update(rig.now, rig.plant.q, rig.plant.qd, rig.plant);
      const auto& st = rig.driver.status();
      for (std::size_t i = 0; i < 7; ++i) {
        ASSERT_LE(std::abs(tau[i]), lim.torque[i] + 1e-9);
        ASSERT_LE(std::abs(st.qd_ref[i]), lim.velocity[i] + 1e-9) << "joint " << i;
        ASSERT_LE(std::abs(st.qdd_ref[i]), lim.acceleration[i] + 1e-6) << "joint " << i;
        ASSERT_LE(std::abs(st.q_ref[i]), lim.position_upper[i] - lim.soft_margin + 1e-9);
        ASSERT_LE(std::abs(rig.plant.q[i]), lim.position_upper[i]) << "joint " << i;
      }
      const JointArray qd_before = rig.plant.qd;
      rig.plant.step(tau, 1e-3);
      rig.now += kTickNs;
      for (std::size_t i = 0; i < 7; ++i) {
        plant_v_ratio = std::max(plant_v_ratio, std::abs(rig.plant.qd[i]) / lim.velocity[i]);
        plant_a_ratio = std::max(plant_a_ratio, std::abs(rig.plant.qd[i] - qd_before[i]) / 1e-3 / lim.acceleration[i]);
      }
    }
  }
  std::printf("plant: largest |qd| / velocity limit %.4f, largest |qdd| / acceleration limit %.4f\n", plant_v_ratio,
              plant_a_ratio);
  EXPECT_LE(plant_v_ratio, 1.0) << "the plant exceeded a velocity limit";
  EXPECT_GT(rig.driver.status().velocity_clamps, 0u);
  EXPECT_GT(rig.driver.status().position_clamps, 0u);
}

TEST(RobotDriver, StopsWithinTheConfiguredTimeWhenCommandsStop) {
  rd::DriverConfig cfg;
  cfg.command_timeout_s = 0.04;
  Rig rig(cfg);
  JointArray cmd{1.0, -1.0, 1.2, -1.0, 1.5, 1.5, -1.5};
  for (int p = 0; p < 25; ++p) rig.period(cmd);
  ASSERT_EQ(rig.driver.status().mode, rd::DriverMode::kTracking);
  EXPECT_EQ(rig.driver.status().command_timeouts, 0u);
  const std::int64_t last_stamp = rig.now - 20 * kTickNs;
  // Bound: detection (timeout, rounded up to a period) + deceleration at the reference
  // acceleration limit + one period of planning granularity.
  double stop_time = 0.0;
  const auto& lim = cfg.limits;
  for (std::size_t i = 0; i < 7; ++i)
    stop_time = std::max(stop_time, std::abs(cmd[i]) / (cfg.reference_limit_scale * lim.acceleration[i]));
  const double bound_s = cfg.command_timeout_s + cfg.control_period_s + stop_time + cfg.control_period_s;
  std::int64_t rest_at = -1;
  for (int p = 0; p < 50 && rest_at < 0; ++p) {
    rig.period(cmd, /*send=*/false);
    if (rig.driver.status().mode == rd::DriverMode::kStopped) rest_at = rig.now;
  }
  ASSERT_GE(rest_at, 0) << "never stopped";
  EXPECT_LE((rest_at - last_stamp) * 1e-9, bound_s + 0.02);
  for (double v : rig.driver.status().qd_ref) EXPECT_EQ(v, 0.0);
  for (int p = 0; p < 10; ++p) rig.period(cmd, false);
  for (double v : rig.plant.qd) EXPECT_LT(std::abs(v), 1e-3);
  // Every segment planned as a stop after the timeout is counted; fresh commands resume tracking
  // (no latch) and the count stops.
  const auto timeouts = rig.driver.status().command_timeouts;
  EXPECT_GT(timeouts, 0u);
  for (int p = 0; p < 5; ++p) rig.period(cmd);
  EXPECT_EQ(rig.driver.status().mode, rd::DriverMode::kTracking);
  EXPECT_EQ(rig.driver.status().command_timeouts, timeouts);
  EXPECT_GT(std::abs(rig.plant.qd[0]), 0.1);
}

TEST(RobotDriver, RejectsNonFiniteAndOutOfOrderCommands) {
  rd::RobotDriver d;
  JointArray bad{};
  bad[3] = std::nan("");
  EXPECT_EQ(d.set_command(bad, 10), rd::CommandResult::kRejectedNonFinite);
  EXPECT_EQ(d.set_command(JointArray{}, 10), rd::CommandResult::kAccepted);
  EXPECT_EQ(d.set_command(JointArray{}, 5), rd::CommandResult::kRejectedStale);
  EXPECT_EQ(d.status().commands_rejected, 2u);
}

TEST(RobotDriver, HoldsThePoseWithoutCommands) {
  Rig rig;
  rig.plant.q = {0.1, 0.5, -0.2, -1.0, 0.3, 0.8, 0.0};
  rig.driver.reset(rig.plant.q, 0);
  const JointArray start = rig.plant.q;
  for (int p = 0; p < 20; ++p) rig.period(JointArray{}, false);
  EXPECT_EQ(rig.driver.status().mode, rd::DriverMode::kHolding);
  for (std::size_t i = 0; i < 7; ++i) EXPECT_NEAR(rig.plant.q[i], start[i], 1e-6);
}

TEST(RobotDriver, InvalidConfigIsRejected) {
  rd::DriverConfig c;
  c.control_period_s = 0.0205;
  EXPECT_THROW(rd::RobotDriver{c}, std::invalid_argument);
  c = rd::DriverConfig{};
  c.limits.velocity[2] = 0.0;
  EXPECT_THROW(rd::RobotDriver{c}, std::invalid_argument);
}

TEST(RobotDriver, ConfigFileLoadsAndRejectsUnknownKeys) {
  const auto c = airhockey::config::load_config_string<rd::DriverConfig>(
      "kp: [1, 2, 3, 4, 5, 6, 7]\ncommand_timeout_s: 0.1\n", "driver.yaml");
  EXPECT_EQ(c.kp[6], 7.0);
  EXPECT_EQ(c.command_timeout_s, 0.1);
  EXPECT_THROW(airhockey::config::load_config_string<rd::DriverConfig>("kq: 1\n", "driver.yaml"),
               airhockey::config::ConfigError);
}
