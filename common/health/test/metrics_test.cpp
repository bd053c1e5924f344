// The Prometheus metrics of the health monitor from a synthetic view: every family, label and
// value, in the text exposition format a scraper reads.
#include <gtest/gtest.h>

#include "health/metrics.hpp"

namespace airhockey::health {
namespace {

TEST(Metrics, EveryFamilyWithItsLabelsAndValues) {
  MetricsInput in;
  ServiceView safety;
  safety.service = "safety";
  safety.host = "robot-pc";
  safety.pid = 42;
  safety.state = ServiceState::kDegraded;
  safety.uptime_s = 12.5;
  ServiceView lost = safety;
  lost.service = "vision";
  lost.pid = 7;
  lost.liveness = Liveness::kLost;
  lost.state = ServiceState::kRunning;
  in.services = {safety, lost};
  TopicView t;
  t.topic = "airhockey/robot/joint_state";
  t.writers = 1;
  t.readers = 2;
  t.publish_rate_hz = 999.5;
  t.rejected = 3;
  in.topics = {t};
  const std::string without = to_text(build_metrics(in));
  EXPECT_EQ(without.find("airhockey_safety_"), std::string::npos) << "no safety figures before a safety status";
  EXPECT_EQ(without.find("airhockey_campaign_"), std::string::npos);

  SafetyFigures s;
  s.max_constraint_value = -0.0125;
  s.largest_constraint_value = 0.00042;
  s.mode = 2;
  s.violations_total = 17;
  s.guards = {{"late_action", 4}, {"constraint_violation", 17}};
  s.command_latency_s = 0.022;
  s.tracking_lag_s = 0.002;
  s.timing_identified = true;
  in.safety = s;
  CampaignFigures c;
  c.campaign_id = "real_world_long";
  c.phase = 3;
  c.episodes_done = 250;
  c.episodes_total = 1600;
  c.recent_success_rate = 0.25;
  c.last_eval_success_rate = 0.54;
  in.campaign = c;
  const std::string text = to_text(build_metrics(in));
  std::printf("%s", text.c_str());
  for (const char* line : {
           "# TYPE airhockey_service_up gauge\n",
           "airhockey_service_up{service=\"safety\",host=\"robot-pc\",pid=\"42\"} 1\n",
           "airhockey_service_up{service=\"vision\",host=\"robot-pc\",pid=\"7\"} 0\n",
           "airhockey_service_state{service=\"safety\",host=\"robot-pc\",pid=\"42\"} 2\n",
           "airhockey_service_state{service=\"vision\",host=\"robot-pc\",pid=\"7\"} 1\n",
           "airhockey_service_uptime_seconds{service=\"safety\",host=\"robot-pc\",pid=\"42\"} 12.5\n",
           "airhockey_topic_rate_hz{topic=\"airhockey/robot/joint_state\"} 999.5\n",
           "airhockey_topic_writers{topic=\"airhockey/robot/joint_state\"} 1\n",
           "airhockey_topic_readers{topic=\"airhockey/robot/joint_state\"} 2\n",
           "airhockey_topic_rejected{topic=\"airhockey/robot/joint_state\"} 3\n",
           "airhockey_safety_max_constraint_value -0.0125\n",
           "airhockey_safety_largest_constraint_value 0.00042\n",
           "airhockey_safety_mode 2\n",
           "airhockey_safety_violations_total 17\n",
           "airhockey_safety_guard{guard=\"constraint_violation\"} 17\n",
           "airhockey_safety_guard{guard=\"late_action\"} 4\n",
           "airhockey_safety_command_latency_seconds 0.022\n",
           "airhockey_safety_tracking_lag_seconds 0.002\n",
           "airhockey_safety_timing_identified 1\n",
           "airhockey_campaign_episodes_done{campaign=\"real_world_long\"} 250\n",
           "airhockey_campaign_episodes_total{campaign=\"real_world_long\"} 1600\n",
           "airhockey_campaign_phase{campaign=\"real_world_long\"} 3\n",
           "airhockey_campaign_recent_success_rate{campaign=\"real_world_long\"} 0.25\n",
           "airhockey_campaign_last_eval_success_rate{campaign=\"real_world_long\"} 0.54\n",
       })
    EXPECT_NE(text.find(line), std::string::npos) << "missing: " << line << "in\n" << text;
}

}  // namespace
}  // namespace airhockey::health
