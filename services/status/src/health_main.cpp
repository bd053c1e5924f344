// airhockey-health: the health monitor service. Follows every service's heartbeat, logs when one
// appears, is lost, stops or changes state, and logs the status table periodically. With
// metrics_listen_address it serves Prometheus metrics over HTTP (health/metrics.hpp): service
// states, topic rates and rejections, the safety service's figures (from its status topic) and
// the campaign's progress (from the campaign status topic), built at every scrape.
#include <algorithm>
#include <memory>
#include <mutex>

#include <prometheus/collectable.h>
#include <prometheus/exposer.h>

#include "dds/service.hpp"
#include "health/metrics.hpp"
#include "heartbeat_adapter.hpp"
#include "runtime/time.hpp"

namespace airhockey::status {

struct HealthServiceConfig {
  std::optional<int> domain_id;
  health::MonitorConfig monitor;
  double report_period_s = 10.0;  ///< how often the whole table is logged
  /// host:port of the Prometheus endpoint (e.g. 0.0.0.0:9464; port 0: any free port, logged);
  /// empty: no metrics.
  std::string metrics_listen_address;
};

void read_config(config::Node& n, HealthServiceConfig& c) {
  n.optional("domain_id", c.domain_id, config::Range{0, 232});
  n.optional("monitor", c.monitor);
  n.optional("report_period_s", c.report_period_s, config::Range{0.5, 3600.0});
  n.optional("metrics_listen_address", c.metrics_listen_address);
  if (!c.metrics_listen_address.empty() && c.metrics_listen_address.find(':') == std::string::npos)
    n.fail("metrics_listen_address", "must be host:port, e.g. 0.0.0.0:9464");
}

/// What a scrape reads: the monitor's view and the latest safety and campaign figures.
class HealthMetrics : public prometheus::Collectable {
 public:
  HealthMetrics(std::mutex& mutex, const health::HealthMonitor& monitor) : mutex_(mutex), monitor_(monitor) {}
  std::vector<prometheus::MetricFamily> Collect() const override {
    std::lock_guard<std::mutex> lock(mutex_);
    health::MetricsInput in;
    const std::int64_t now = runtime::monotonic_ns();
    in.services = monitor_.services(now);
    in.topics = monitor_.topics(now);
    in.safety = safety;
    in.campaign = campaign;
    return health::build_metrics(in);
  }
  // Written under the same mutex by the readers' callbacks.
  std::optional<health::SafetyFigures> safety;
  std::optional<health::CampaignFigures> campaign;

 private:
  std::mutex& mutex_;
  const health::HealthMonitor& monitor_;
};

int run(dds::ServiceContext& ctx, const HealthServiceConfig& cfg) {
  health::HealthMonitor monitor(cfg.monitor);
  std::mutex mutex;
  auto reader = ctx.participant.create_reader(dds::topics::kHeartbeat,
      [&](const msgs::Heartbeat& hb) {
        std::lock_guard<std::mutex> lock(mutex);
        monitor.on_heartbeat(to_info(hb), runtime::monotonic_ns());
      });
  auto metrics = std::make_shared<HealthMetrics>(mutex, monitor);
  std::unique_ptr<prometheus::Exposer> exposer;
  std::string metrics_problem;
  if (!cfg.metrics_listen_address.empty()) {
    try {
      exposer = std::make_unique<prometheus::Exposer>(cfg.metrics_listen_address);
      exposer->RegisterCollectable(metrics);
      const auto ports = exposer->GetListeningPorts();
      spdlog::info("metrics: http://{}/metrics (port {})", cfg.metrics_listen_address, ports.empty() ? -1 : ports.front());
    } catch (const std::exception& e) {
      // The monitor goes on without its endpoint, degraded, saying why.
      metrics_problem = "no metrics endpoint at " + cfg.metrics_listen_address + ": " + e.what();
      spdlog::error("{}", metrics_problem);
    }
  }
  auto safety_reader = ctx.participant.create_reader(dds::topics::kSafetyStatus, [&](const msgs::SafetyStatus& m) {
    std::lock_guard<std::mutex> lock(mutex);
    health::SafetyFigures f = metrics->safety.value_or(health::SafetyFigures{});
    const bool first = !metrics->safety.has_value();
    f.max_constraint_value = m.max_constraint_value();
    f.largest_constraint_value = first ? m.max_constraint_value() : std::max(f.largest_constraint_value, m.max_constraint_value());
    f.mode = static_cast<int>(m.mode());
    f.violations_total = m.violations_total();
    const auto& g = m.guards();
    f.guards = {{"late_action", g.late_action()},
                {"malformed_action", g.malformed_action()},
                {"unknown_episode", g.unknown_episode()},
                {"out_of_order", g.out_of_order()},
                {"stale_joint_state", g.stale_joint_state()},
                {"malformed_joint_state", g.malformed_joint_state()},
                {"constraint_violation", g.constraint_violation()},
                {"rank_deficient", g.rank_deficient()}};
    f.command_latency_s = m.command_latency_s();
    f.tracking_lag_s = m.tracking_lag_s();
    f.timing_identified = m.timing_identified();
    metrics->safety = f;
  });
  auto campaign_reader = ctx.participant.create_reader(dds::topics::kCampaignStatus, [&](const msgs::CampaignStatus& m) {
    std::lock_guard<std::mutex> lock(mutex);
    health::CampaignFigures f;
    f.campaign_id = m.campaign_id().to_string();
    f.phase = static_cast<int>(m.phase());
    f.episodes_done = m.episodes_done();
    f.episodes_total = m.episodes_total();
    f.recent_success_rate = m.recent_success_rate();
    f.last_eval_success_rate = m.last_eval_success_rate();
    metrics->campaign = f;
  });
  ctx.heartbeat.set_state(metrics_problem.empty() ? msgs::SERVICE_RUNNING : msgs::SERVICE_DEGRADED, metrics_problem);
  std::int64_t next_report = runtime::monotonic_ns() + runtime::s_to_ns(cfg.report_period_s);
  while (!ctx.shutdown.wait_for(std::chrono::milliseconds(250))) {
    std::lock_guard<std::mutex> lock(mutex);
    const std::int64_t now = runtime::monotonic_ns();
    for (const auto& t : monitor.update(now)) spdlog::info("{} (pid {}): {}", t.service, t.pid, t.what);
    if (now >= next_report) {
      spdlog::info("status\n{}", monitor.format(now));
      next_report = now + runtime::s_to_ns(cfg.report_period_s);
    }
    const auto rejected = reader->counters().rejected.load();
    std::string problem = metrics_problem;
    if (rejected) problem += (problem.empty() ? "" : "; ") + std::to_string(rejected) + " malformed heartbeats";
    ctx.heartbeat.set_state(problem.empty() ? msgs::SERVICE_RUNNING : msgs::SERVICE_DEGRADED, problem);
  }
  exposer.reset();  // no scrape after this
  return 0;
}

}  // namespace airhockey::status

int main(int argc, char** argv) {
  return airhockey::dds::run_service<airhockey::status::HealthServiceConfig>("health", argc, argv,
                                                                          airhockey::status::run);
}
