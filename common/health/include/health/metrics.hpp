#pragma once
// The health monitor's Prometheus metrics (airhockey-health, `metrics.listen_address`), built at
// every scrape from what the monitor knows: no DDS here. Every metric is a gauge (the values are
// the services' own counts and figures, mirrored; a restarted service starts its counts again).
//
//   airhockey_service_up{service,host,pid}              1 alive, 0 lost
//   airhockey_service_state{service,host,pid}           0 starting, 1 running, 2 degraded, 3 fault, 4 stopping
//   airhockey_service_uptime_seconds{service,host,pid}
//   airhockey_topic_rate_hz{topic}                      publish rate, summed over the writers
//   airhockey_topic_writers{topic}, airhockey_topic_readers{topic}
//   airhockey_topic_rejected{topic}                     samples the readers rejected (validation)
//   airhockey_topic_stalls{topic}                       times a reader's stream stopped while a writer wrote
//   airhockey_safety_max_constraint_value               the latest safety status's largest k_i [m or rad]
//   airhockey_safety_largest_constraint_value           the largest since this monitor started
//   airhockey_safety_mode                               the safety mode's IDL value
//   airhockey_safety_violations_total                   the safety service's violation count
//   airhockey_safety_guard{guard}                       the safety service's guard counts
//   airhockey_safety_command_latency_seconds            the command latency the action path predicts with
//   airhockey_safety_tracking_lag_seconds               the tracking lag it predicts with
//   airhockey_safety_timing_identified                  1 identified on line, 0 the configured assumption
//   airhockey_campaign_episodes_done{campaign}, airhockey_campaign_episodes_total{campaign}
//   airhockey_campaign_phase{campaign}                  the campaign phase's IDL value
//   airhockey_campaign_recent_success_rate{campaign}, airhockey_campaign_last_eval_success_rate{campaign}
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <prometheus/metric_family.h>

#include "health/monitor.hpp"

namespace airhockey::health {

/// The safety service's figures from its status topic.
struct SafetyFigures {
  double max_constraint_value = 0.0;      ///< the latest status
  double largest_constraint_value = 0.0;  ///< the largest seen
  int mode = 0;
  std::uint64_t violations_total = 0;
  std::map<std::string, std::uint64_t> guards;  ///< by guard name
  double command_latency_s = 0.0;  ///< the command timing the action path predicts with [s]
  double tracking_lag_s = 0.0;
  bool timing_identified = false;
};

/// The campaign coordinator's progress from the campaign status topic.
struct CampaignFigures {
  std::string campaign_id;
  int phase = 0;
  std::uint64_t episodes_done = 0, episodes_total = 0;
  double recent_success_rate = 0.0, last_eval_success_rate = 0.0;
};

struct MetricsInput {
  std::vector<ServiceView> services;
  std::vector<TopicView> topics;
  std::optional<SafetyFigures> safety;      ///< none until a safety status arrived
  std::optional<CampaignFigures> campaign;  ///< none until a campaign status arrived
};

std::vector<prometheus::MetricFamily> build_metrics(const MetricsInput& in);

/// The Prometheus text exposition format of `families` (what the HTTP endpoint serves).
std::string to_text(const std::vector<prometheus::MetricFamily>& families);

}  // namespace airhockey::health
