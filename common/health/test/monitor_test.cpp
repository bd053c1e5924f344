#include <gtest/gtest.h>

#include "health/monitor.hpp"

namespace airhockey::health {
namespace {

constexpr std::int64_t kS = 1'000'000'000;

HeartbeatInfo beat(const std::string& name, std::uint32_t pid, std::int64_t sender_ns, std::uint64_t written,
                   ServiceState state = ServiceState::kRunning) {
  HeartbeatInfo hb;
  hb.service = name;
  hb.pid = pid;
  hb.host = "lab-1";
  hb.state = state;
  hb.uptime_ns = sender_ns;
  hb.sender_monotonic_ns = sender_ns;
  hb.topics = {TopicCount{"airhockey/robot/joint_state", true, written, 0},
               TopicCount{"airhockey/learning/agent_action", false, written / 20, 3}};
  return hb;
}

TEST(HealthMonitor, RatesComeFromCountsBetweenHeartbeats) {
  HealthMonitor m;
  m.on_heartbeat(beat("sim", 10, 1 * kS, 1000), 100 * kS);
  auto services = m.services(100 * kS);
  ASSERT_EQ(services.size(), 1u);
  EXPECT_FALSE(services[0].topics[0].rate_hz.has_value()) << "one heartbeat gives no rate";
  m.on_heartbeat(beat("sim", 10, 3 * kS, 3000), 102 * kS);
  services = m.services(102 * kS);
  ASSERT_TRUE(services[0].topics[0].rate_hz.has_value());
  EXPECT_NEAR(*services[0].topics[0].rate_hz, 1000.0, 1e-9);
  const auto topics = m.topics(102 * kS);
  ASSERT_EQ(topics.size(), 2u);
  const auto& js = topics[1].topic == "airhockey/robot/joint_state" ? topics[1] : topics[0];
  EXPECT_EQ(js.writers, 1);
  EXPECT_NEAR(js.publish_rate_hz, 1000.0, 1e-9);
}

TEST(HealthMonitor, SilentServiceIsLostThenForgotten) {
  HealthMonitor m(MonitorConfig{2.0, 10.0});
  m.on_heartbeat(beat("safety", 11, 1 * kS, 10), 0);
  auto t = m.update(1 * kS);
  ASSERT_EQ(t.size(), 1u);
  EXPECT_NE(t[0].what.find("appeared"), std::string::npos);
  EXPECT_EQ(m.services(1 * kS)[0].liveness, Liveness::kAlive);
  t = m.update(3 * kS);
  ASSERT_EQ(t.size(), 1u);
  EXPECT_EQ(t[0].what, "LOST");
  EXPECT_EQ(m.services(3 * kS)[0].liveness, Liveness::kLost);
  EXPECT_TRUE(m.topics(3 * kS).empty()) << "a lost service's topics are not counted";
  m.update(11 * kS);
  EXPECT_TRUE(m.services(11 * kS).empty());
}

TEST(HealthMonitor, StoppingHeartbeatMarksStoppedAndStateChangesAreReported) {
  HealthMonitor m;
  m.on_heartbeat(beat("learner", 12, 1 * kS, 0), 0);
  m.update(0);
  m.on_heartbeat(beat("learner", 12, 2 * kS, 0, ServiceState::kFault), 1 * kS);
  auto t = m.update(1 * kS);
  ASSERT_EQ(t.size(), 1u);
  EXPECT_EQ(t[0].what, "state running -> FAULT");
  m.on_heartbeat(beat("learner", 12, 3 * kS, 0, ServiceState::kStopping), 2 * kS);
  t = m.update(2 * kS);
  ASSERT_EQ(t.size(), 1u);
  EXPECT_EQ(t[0].what, "stopped");
}

TEST(HealthMonitor, ReorderedHeartbeatIsIgnoredAndRestartIsANewInstance) {
  HealthMonitor m;
  m.on_heartbeat(beat("sim", 10, 5 * kS, 5000), 0);
  m.on_heartbeat(beat("sim", 10, 4 * kS, 4000), 1);
  EXPECT_EQ(m.services(1)[0].topics[0].messages, 5000u);
  m.on_heartbeat(beat("sim", 99, 1 * kS, 10), 2);
  EXPECT_EQ(m.services(2).size(), 2u);
  const std::string table = m.format(2);
  EXPECT_NE(table.find("sim"), std::string::npos);
  EXPECT_NE(table.find("airhockey/robot/joint_state"), std::string::npos);
}

}  // namespace
}  // namespace airhockey::health
