// The driver's interpolation, limits and safe stop against a model-free plant: seven decoupled
// rigid joints with known inertia (so the inverse dynamics is exact) integrated at 1 kHz.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <random>
#include <string>

#include "config/config.hpp"
#include "config/data_root.hpp"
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
  // One tick: update, then the plant moves on by 1 ms; returns the torque.
  JointArray tick() {
    const JointArray tau = driver.update(now, plant.q, plant.qd, plant);
    plant.step(tau, 1e-3);
    now += kTickNs;
    return tau;
  }
  // One control period: a command stamped now (unless `send` is false), then 20 ticks.
  void period(const JointArray& cmd, bool send = true) {
    if (send) driver.set_command(cmd, now);
    for (int k = 0; k < driver.ticks_per_period(); ++k) tick();
  }
};

rd::DriverConfig on_arrival_config() {
  rd::DriverConfig c;
  c.command_start = rd::CommandStart::kOnArrival;
  return c;
}

bool same_bits(const JointArray& a, const JointArray& b) { return std::memcmp(a.data(), b.data(), sizeof(a)) == 0; }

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

// Lock-step commands (each one arrives at a segment boundary): on_arrival never re-plans and
// gives the same reference and torque as next_segment, bit for bit. Some periods go without a
// command, so timeouts, stops and restarts are compared too.
TEST(RobotDriver, OnArrivalAtBoundariesIsBitIdenticalToNextSegment) {
  Rig next, arrival(on_arrival_config());
  const rd::JointLimits& lim = next.driver.config().limits;
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int p = 0; p < 400; ++p) {
    JointArray cmd{};
    for (std::size_t i = 0; i < 7; ++i) cmd[i] = u(rng) * lim.velocity[i];
    if (p % 40 < 36) {  // then 4 periods without a command
      ASSERT_EQ(next.driver.set_command(cmd, next.now), rd::CommandResult::kAccepted);
      ASSERT_EQ(arrival.driver.set_command(cmd, arrival.now), rd::CommandResult::kAccepted);
    }
    for (int k = 0; k < 20; ++k) {
      const JointArray tau_next = next.tick();
      const JointArray tau_arrival = arrival.tick();
      const auto& a = next.driver.status();
      const auto& b = arrival.driver.status();
      ASSERT_TRUE(same_bits(a.q_ref, b.q_ref)) << "period " << p << " tick " << k;
      ASSERT_TRUE(same_bits(a.qd_ref, b.qd_ref)) << "period " << p << " tick " << k;
      ASSERT_TRUE(same_bits(a.qdd_ref, b.qdd_ref)) << "period " << p << " tick " << k;
      ASSERT_TRUE(same_bits(tau_next, tau_arrival)) << "period " << p << " tick " << k;
      ASSERT_EQ(a.mode, b.mode);
    }
  }
  EXPECT_EQ(arrival.driver.status().replans, 0u);
  EXPECT_GT(arrival.driver.status().command_timeouts, 0u);
  EXPECT_EQ(arrival.driver.status().command_timeouts, next.driver.status().command_timeouts);
}

// A command arriving k ticks after a boundary: with on_arrival the reference velocity ramps
// toward it from the arrival tick, qd_ref(t) = v0 + (v1 - v0) (t - t_a) / T (then holds v1);
// with next_segment it keeps the old velocity until the next boundary, n - k ticks later.
TEST(RobotDriver, OnArrivalStartsANewCommandAtTheArrivalTick) {
  const int n = 20;
  const double T = 0.02, dt = 0.001;
  JointArray c0{}, c1{};
  for (std::size_t i = 0; i < 7; ++i) {
    c0[i] = i % 2 ? -0.3 : 0.3;
    c1[i] = c0[i] + (i % 3 == 0 ? 0.2 : -0.15);  // within a T of c0: no acceleration clamp
  }
  for (int k = 1; k < n; ++k) {
    SCOPED_TRACE("arrival " + std::to_string(k) + " ticks after the boundary");
    Rig next, arrival(on_arrival_config());
    for (int p = 0; p < 10; ++p) {  // steady at c0
      next.period(c0);
      arrival.period(c0);
    }
    for (int j = 0; j < k; ++j) {
      next.tick();
      arrival.tick();
    }
    ASSERT_EQ(next.driver.set_command(c1, next.now), rd::CommandResult::kAccepted);
    ASSERT_EQ(arrival.driver.set_command(c1, arrival.now), rd::CommandResult::kAccepted);
    JointArray q_a{}, v0{};  // the running segment's reference at the arrival tick
    for (int j = 0; j <= 2 * n; ++j) {  // j ticks after the arrival
      next.tick();
      arrival.tick();
      const auto& a = next.driver.status();
      const auto& b = arrival.driver.status();
      if (j == 0) {
        q_a = a.q_ref;
        v0 = a.qd_ref;
      }
      const double ramp_on_arrival = std::min(j, n) * dt;
      const int after_boundary = j - (n - k);
      const double ramp_next = std::clamp(after_boundary, 0, n) * dt;
      for (std::size_t i = 0; i < 7; ++i) {
        const double acc = (c1[i] - v0[i]) / T;
        ASSERT_NEAR(b.qd_ref[i], v0[i] + acc * ramp_on_arrival, 1e-12) << "joint " << i << " tick " << j;
        if (j <= n) {
          const double q_ramp = q_a[i] + v0[i] * ramp_on_arrival + 0.5 * acc * ramp_on_arrival * ramp_on_arrival;
          ASSERT_NEAR(b.q_ref[i], q_ramp, 1e-12) << "joint " << i << " tick " << j;
        }
        ASSERT_NEAR(a.qd_ref[i], v0[i] + acc * ramp_next, 1e-12) << "joint " << i << " tick " << j;
        if (j == 0) {
          // Continuous velocity; the acceleration changes at the arrival tick with on_arrival only.
          EXPECT_EQ(b.qd_ref[i], a.qd_ref[i]);
          EXPECT_NEAR(b.qdd_ref[i], acc, 1e-9);
          EXPECT_NEAR(a.qdd_ref[i], 0.0, 1e-9);
        } else if (j < 2 * n - k) {
          ASSERT_GT(std::abs(b.qd_ref[i] - a.qd_ref[i]), 1e-3) << "joint " << i << " tick " << j;
        }
      }
    }
    EXPECT_EQ(arrival.driver.status().replans, 1u);
    EXPECT_EQ(next.driver.status().replans, 0u);
    EXPECT_EQ(arrival.driver.status().mode, rd::DriverMode::kTracking);
  }
}

// Thousands of commands at random ticks (early, late, some after a timeout), a quarter of them
// driving every joint into a position limit: under on_arrival the reference velocity stays
// continuous with steps within the acceleration limit, and the reference stays within the
// velocity and soft position limits.
TEST(RobotDriver, OnArrivalKeepsTheReferenceContinuousAndWithinLimits) {
  const rd::DriverConfig cfg = on_arrival_config();
  Rig rig(cfg);
  const rd::JointLimits& lim = cfg.limits;
  const double s = cfg.reference_limit_scale, dt = cfg.tick_s;
  std::mt19937 rng(2024);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  // Ticks to the next command: mostly within 1.5 periods, now and then long enough for a timeout.
  std::uniform_int_distribution<int> gap(1, 30), long_gap(50, 150);
  std::bernoulli_distribution late(0.05);
  const int kCommands = 6000;
  double dv_ratio = 0.0, v_ratio = 0.0, q_ratio = 0.0, a_ratio = 0.0;
  JointArray prev_qd = rig.driver.status().qd_ref;
  std::int64_t ticks = 0;
  for (int c = 0; c < kCommands; ++c) {
    JointArray cmd{};
    const int phase = (c / 200) % 4;  // random, toward the upper limits, random, toward the lower
    for (std::size_t i = 0; i < 7; ++i) {
      cmd[i] = u(rng) * lim.velocity[i];
      if (phase == 1) cmd[i] = std::abs(cmd[i]);
      if (phase == 3) cmd[i] = -std::abs(cmd[i]);
    }
    ASSERT_EQ(rig.driver.set_command(cmd, rig.now), rd::CommandResult::kAccepted);
    for (int k = late(rng) ? long_gap(rng) : gap(rng); k > 0; --k, ++ticks) {
      rig.tick();
      const auto& st = rig.driver.status();
      for (std::size_t i = 0; i < 7; ++i) {
        const double a_max = s * lim.acceleration[i];
        const double up = lim.position_upper[i] - lim.soft_margin;
        const double dv = std::abs(st.qd_ref[i] - prev_qd[i]);
        ASSERT_LE(dv, a_max * dt * (1 + 1e-9)) << "joint " << i << " tick " << ticks;
        // Up to rounding: the cubic's velocity at v_max may come out a few ulp above it.
        ASSERT_LE(std::abs(st.qd_ref[i]), s * lim.velocity[i] * (1 + 1e-12)) << "joint " << i << " tick " << ticks;
        ASSERT_LE(std::abs(st.q_ref[i]), up * (1 + 1e-12)) << "joint " << i << " tick " << ticks;
        dv_ratio = std::max(dv_ratio, dv / (a_max * dt));
        v_ratio = std::max(v_ratio, std::abs(st.qd_ref[i]) / (s * lim.velocity[i]));
        q_ratio = std::max(q_ratio, std::abs(st.q_ref[i]) / up);
        a_ratio = std::max(a_ratio, std::abs(st.qdd_ref[i]) / a_max);
      }
      prev_qd = st.qd_ref;
    }
  }
  const auto& st = rig.driver.status();
  std::printf(
      "on_arrival, %d commands over %lld ticks: %llu re-plans, %llu timeouts, %llu position clamps; largest "
      "|dqd_ref| / (a_max tick) %.15f, |qd_ref| / v_max %.15f, |q_ref| / soft limit %.6f, |qdd_ref| / a_max "
      "%.15f\n",
      kCommands, static_cast<long long>(ticks), static_cast<unsigned long long>(st.replans),
      static_cast<unsigned long long>(st.command_timeouts), static_cast<unsigned long long>(st.position_clamps),
      dv_ratio, v_ratio, q_ratio, a_ratio);
  RecordProperty("max_velocity_step_over_limit", std::to_string(dv_ratio));
  RecordProperty("max_velocity_over_limit", std::to_string(v_ratio));
  RecordProperty("max_position_over_soft_limit", std::to_string(q_ratio));
  EXPECT_GT(st.replans, static_cast<std::uint64_t>(kCommands / 2));
  EXPECT_GT(st.command_timeouts, 0u);
  EXPECT_GT(st.position_clamps, 0u);
  EXPECT_EQ(st.resyncs, 0u);
}

TEST(RobotDriver, ConfigSelectsWhenACommandStarts) {
  EXPECT_EQ(rd::DriverConfig{}.command_start, rd::CommandStart::kNextSegment);
  EXPECT_STREQ(rd::to_string(rd::CommandStart::kNextSegment), "next_segment");
  EXPECT_STREQ(rd::to_string(rd::CommandStart::kOnArrival), "on_arrival");
  using airhockey::config::load_config_string;
  EXPECT_EQ(load_config_string<rd::DriverConfig>("command_start: on_arrival\n", "driver.yaml").command_start,
            rd::CommandStart::kOnArrival);
  EXPECT_EQ(load_config_string<rd::DriverConfig>("command_start: next_segment\n", "driver.yaml").command_start,
            rd::CommandStart::kNextSegment);
  // The shipped file takes commands on arrival (docs/safety.md, "Command timing").
  EXPECT_EQ(rd::load_driver_config(airhockey::config::data_path("configs/sim/driver.yaml")).command_start,
            rd::CommandStart::kOnArrival);
  // A bad value names the file and the key.
  const std::string path = testing::TempDir() + "robot_driver_test_bad_command_start.yaml";
  {
    std::ofstream out(path);
    out << "tick_s: 0.001\ncommand_start: soon\n";
  }
  try {
    rd::load_driver_config(path);
    FAIL() << "expected a ConfigError";
  } catch (const airhockey::config::ConfigError& e) {
    EXPECT_EQ(e.file(), path);
    EXPECT_EQ(e.key(), "command_start");
    const std::string what = e.what();
    EXPECT_NE(what.find(path), std::string::npos) << what;
    EXPECT_NE(what.find("command_start"), std::string::npos) << what;
    EXPECT_NE(what.find("on_arrival"), std::string::npos) << what;
    EXPECT_NE(what.find("'soon'"), std::string::npos) << what;
  }
  std::remove(path.c_str());
}
