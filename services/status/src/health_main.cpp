// airhockey-health: the health monitor service. Follows every service's heartbeat, logs when one
// appears, is lost, stops or changes state, and logs the status table periodically.
#include <mutex>

#include "dds/service.hpp"
#include "heartbeat_adapter.hpp"
#include "runtime/time.hpp"

namespace airhockey::status {

struct HealthServiceConfig {
  std::optional<int> domain_id;
  health::MonitorConfig monitor;
  double report_period_s = 10.0;  ///< how often the whole table is logged
};

void read_config(config::Node& n, HealthServiceConfig& c) {
  n.optional("domain_id", c.domain_id, config::Range{0, 232});
  n.optional("monitor", c.monitor);
  n.optional("report_period_s", c.report_period_s, config::Range{0.5, 3600.0});
}

int run(dds::ServiceContext& ctx, const HealthServiceConfig& cfg) {
  health::HealthMonitor monitor(cfg.monitor);
  std::mutex mutex;
  auto reader = ctx.participant.create_reader(dds::topics::kHeartbeat,
      [&](const msgs::Heartbeat& hb) {
        std::lock_guard<std::mutex> lock(mutex);
        monitor.on_heartbeat(to_info(hb), runtime::monotonic_ns());
      });
  ctx.heartbeat.set_state(msgs::SERVICE_RUNNING);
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
    ctx.heartbeat.set_state(rejected ? msgs::SERVICE_DEGRADED : msgs::SERVICE_RUNNING,
                            rejected ? std::to_string(rejected) + " malformed heartbeats" : "");
  }
  return 0;
}

}  // namespace airhockey::status

int main(int argc, char** argv) {
  return airhockey::dds::run_service<airhockey::status::HealthServiceConfig>("health", argc, argv,
                                                                          airhockey::status::run);
}
