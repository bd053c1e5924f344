#include "health/metrics.hpp"

#include <sstream>

#include <prometheus/text_serializer.h>

namespace airhockey::health {

namespace {

using prometheus::ClientMetric;
using prometheus::MetricFamily;

MetricFamily gauge_family(const std::string& name, const std::string& help) {
  MetricFamily f;
  f.name = name;
  f.help = help;
  f.type = prometheus::MetricType::Gauge;
  return f;
}

void add(MetricFamily& f, std::vector<ClientMetric::Label> labels, double value) {
  ClientMetric m;
  m.label = std::move(labels);
  m.gauge.value = value;
  f.metric.push_back(std::move(m));
}

int state_value(ServiceState s) {
  switch (s) {
    case ServiceState::kStarting: return 0;
    case ServiceState::kRunning: return 1;
    case ServiceState::kDegraded: return 2;
    case ServiceState::kFault: return 3;
    case ServiceState::kStopping: return 4;
  }
  return -1;
}

}  // namespace

std::vector<MetricFamily> build_metrics(const MetricsInput& in) {
  std::vector<MetricFamily> out;
  auto up = gauge_family("airhockey_service_up", "1 while the service's heartbeats arrive, 0 once it is lost");
  auto state = gauge_family("airhockey_service_state",
                            "the state the service reports: 0 starting, 1 running, 2 degraded, 3 fault, 4 stopping");
  auto uptime = gauge_family("airhockey_service_uptime_seconds", "the service's uptime from its heartbeat");
  for (const auto& s : in.services) {
    const std::vector<ClientMetric::Label> labels{{"service", s.service}, {"host", s.host}, {"pid", std::to_string(s.pid)}};
    add(up, labels, s.liveness == Liveness::kAlive ? 1.0 : 0.0);
    add(state, labels, state_value(s.state));
    add(uptime, labels, s.uptime_s);
  }
  out.push_back(std::move(up));
  out.push_back(std::move(state));
  out.push_back(std::move(uptime));

  auto rate = gauge_family("airhockey_topic_rate_hz", "publish rate of the topic, summed over its live writers [Hz]");
  auto writers = gauge_family("airhockey_topic_writers", "live writers of the topic");
  auto readers = gauge_family("airhockey_topic_readers", "live readers of the topic");
  auto rejected = gauge_family("airhockey_topic_rejected", "samples of the topic its readers rejected (validation)");
  auto stalls = gauge_family("airhockey_topic_stalls",
                             "times a reader's stream of the topic stopped while a writer went on writing (re-created)");
  for (const auto& t : in.topics) {
    const std::vector<ClientMetric::Label> labels{{"topic", t.topic}};
    add(rate, labels, t.publish_rate_hz);
    add(writers, labels, t.writers);
    add(readers, labels, t.readers);
    add(rejected, labels, static_cast<double>(t.rejected));
    add(stalls, labels, static_cast<double>(t.stalls));
  }
  out.push_back(std::move(rate));
  out.push_back(std::move(writers));
  out.push_back(std::move(readers));
  out.push_back(std::move(rejected));
  out.push_back(std::move(stalls));

  if (in.safety) {
    const SafetyFigures& s = *in.safety;
    auto latest = gauge_family("airhockey_safety_max_constraint_value",
                               "the largest constraint value k_i of the latest safety status (<= 0 is safe) [m or rad]");
    add(latest, {}, s.max_constraint_value);
    auto largest = gauge_family("airhockey_safety_largest_constraint_value",
                                "the largest constraint value since the health monitor started [m or rad]");
    add(largest, {}, s.largest_constraint_value);
    auto mode = gauge_family("airhockey_safety_mode", "the safety service's mode (SafetyMode in idl/safety.idl)");
    add(mode, {}, s.mode);
    auto violations = gauge_family("airhockey_safety_violations_total", "constraint violations the safety service counted");
    add(violations, {}, static_cast<double>(s.violations_total));
    auto guards = gauge_family("airhockey_safety_guard", "the safety service's guard counts, by guard");
    for (const auto& [name, count] : s.guards) add(guards, {{"guard", name}}, static_cast<double>(count));
    auto latency = gauge_family("airhockey_safety_command_latency_seconds",
                                "the command latency the safety action path predicts with: joint-state stamp to the "
                                "driver starting the command [s]");
    add(latency, {}, s.command_latency_s);
    auto lag = gauge_family("airhockey_safety_tracking_lag_seconds",
                            "the plant's lag behind the driver's reference the action path predicts with [s]");
    add(lag, {}, s.tracking_lag_s);
    auto identified = gauge_family("airhockey_safety_timing_identified",
                                   "1: the command timing was identified on line; 0: the configured assumption");
    add(identified, {}, s.timing_identified ? 1.0 : 0.0);
    for (auto* f : {&latest, &largest, &mode, &violations, &guards, &latency, &lag, &identified})
      out.push_back(std::move(*f));
  }
  if (in.campaign) {
    const CampaignFigures& c = *in.campaign;
    const std::vector<ClientMetric::Label> labels{{"campaign", c.campaign_id}};
    auto done = gauge_family("airhockey_campaign_episodes_done", "episodes the campaign has completed");
    add(done, labels, static_cast<double>(c.episodes_done));
    auto total = gauge_family("airhockey_campaign_episodes_total", "episodes in the campaign");
    add(total, labels, static_cast<double>(c.episodes_total));
    auto phase = gauge_family("airhockey_campaign_phase", "the campaign's phase (CampaignPhase in idl/ops.idl)");
    add(phase, labels, c.phase);
    auto recent = gauge_family("airhockey_campaign_recent_success_rate", "success rate of the recent training episodes");
    add(recent, labels, c.recent_success_rate);
    auto eval = gauge_family("airhockey_campaign_last_eval_success_rate", "success rate of the last evaluation block");
    add(eval, labels, c.last_eval_success_rate);
    for (auto* f : {&done, &total, &phase, &recent, &eval}) out.push_back(std::move(*f));
  }
  return out;
}

std::string to_text(const std::vector<prometheus::MetricFamily>& families) {
  std::ostringstream out;
  prometheus::TextSerializer().Serialize(out, families);
  return out.str();
}

}  // namespace airhockey::health
