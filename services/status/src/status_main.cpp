// airhockey-status (also `airhockey status`): lists the services alive on the domain, their
// hosts and states, and the topics with their publish rates, as heard from the heartbeats.
//
//   airhockey status [--domain N] [--listen-s 2.5] [--watch] [--expect NAME ...]
//
// It listens long enough for two heartbeats (rates need two), prints the table and exits; with
// --watch it refreshes every second until Ctrl-C. Exit code 0; 3 if a service named with
// --expect is not alive. When a campaign runs (the coordinator's latched campaign status), a
// CAMPAIGN line shows its phase, episodes, current episode, recent and last evaluation success.
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <iostream>
#include <mutex>
#include <optional>

#include "dds/service.hpp"
#include "heartbeat_adapter.hpp"
#include "runtime/time.hpp"

namespace airhockey::status {

struct StatusConfig {
  std::optional<int> domain_id;
  health::MonitorConfig monitor;
};

void read_config(config::Node& n, StatusConfig& c) {
  n.optional("domain_id", c.domain_id, config::Range{0, 232});
  n.optional("monitor", c.monitor);
}

double listen_s = 2.5;
bool watch = false;
std::vector<std::string> expected;

int run(dds::ServiceContext& ctx, const StatusConfig& cfg) {
  health::HealthMonitor monitor(cfg.monitor);
  std::mutex mutex;
  auto reader = ctx.participant.create_reader(dds::topics::kHeartbeat,
      [&](const msgs::Heartbeat& hb) {
        if (hb.pid() == static_cast<std::uint32_t>(getpid())) return;  // not ourselves
        std::lock_guard<std::mutex> lock(mutex);
        monitor.on_heartbeat(to_info(hb), runtime::monotonic_ns());
      });
  std::optional<msgs::CampaignStatus> campaign;
  auto campaign_reader = ctx.participant.create_reader(dds::topics::kCampaignStatus, [&](const msgs::CampaignStatus& m) {
    std::lock_guard<std::mutex> lock(mutex);
    campaign = m;
  });
  ctx.heartbeat.set_state(msgs::SERVICE_RUNNING, "status client");
  const auto print = [&] {
    std::lock_guard<std::mutex> lock(mutex);
    const std::int64_t now = runtime::monotonic_ns();
    monitor.update(now);
    std::cout << "domain " << ctx.domain_id << "\n" << monitor.format(now);
    if (campaign) {
      static const char* phases[] = {"starting", "collect", "value_pretrain", "finetune", "evaluate", "paused", "done", "fault"};
      const auto& c = *campaign;
      char line[512];
      std::snprintf(line, sizeof(line),
                    "\nCAMPAIGN %s: %s, episodes %llu/%llu, episode %llu, recent success %.2f, last evaluation %s%s%s\n",
                    c.campaign_id().c_str(), phases[std::min<int>(7, static_cast<int>(c.phase()))],
                    static_cast<unsigned long long>(c.episodes_done()), static_cast<unsigned long long>(c.episodes_total()),
                    static_cast<unsigned long long>(c.current_episode_id()), c.recent_success_rate(),
                    c.last_eval_success_rate() < 0 ? "-" : std::to_string(c.last_eval_success_rate()).substr(0, 4).c_str(),
                    c.detail().size() ? " | " : "", c.detail().c_str());
      std::cout << line;
    }
    std::cout << std::flush;
    int missing = 0;
    for (const auto& name : expected) {
      bool alive = false;
      for (const auto& s : monitor.services(now))
        alive = alive || (s.service == name && s.liveness == health::Liveness::kAlive);
      if (!alive) {
        std::cout << "expected service '" << name << "' is not alive\n";
        ++missing;
      }
    }
    return missing;
  };
  if (ctx.shutdown.wait_for(std::chrono::milliseconds(static_cast<int>(listen_s * 1000)))) return 130;
  int missing = print();
  while (watch && !ctx.shutdown.wait_for(std::chrono::seconds(1))) {
    std::cout << "\033[2J\033[H";
    missing = print();
  }
  return missing ? 3 : 0;
}

}  // namespace airhockey::status

int main(int argc, char** argv) {
  using namespace airhockey::status;
  return airhockey::dds::run_service<StatusConfig>(
      "status", argc, argv, run,
      [](CLI::App& app) {
        app.add_option("--listen-s", listen_s, "how long to listen before printing")->check(CLI::Range(0.1, 60.0));
        app.add_flag("--watch", watch, "refresh every second until Ctrl-C");
        app.add_option("--expect", expected, "exit with code 3 unless these services are alive");
      },
      /*config_required=*/false);
}
