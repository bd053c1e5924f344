#include "health/monitor.hpp"

#include <algorithm>
#include <cstdio>
#include <sstream>

namespace airhockey::health {

const char* to_string(ServiceState state) {
  switch (state) {
    case ServiceState::kStarting: return "starting";
    case ServiceState::kRunning: return "running";
    case ServiceState::kDegraded: return "degraded";
    case ServiceState::kFault: return "FAULT";
    case ServiceState::kStopping: return "stopping";
  }
  return "?";
}

const char* to_string(Liveness liveness) {
  switch (liveness) {
    case Liveness::kAlive: return "alive";
    case Liveness::kLost: return "LOST";
    case Liveness::kStopped: return "stopped";
  }
  return "?";
}

void read_config(config::Node& node, MonitorConfig& c) {
  node.optional("lost_after_s", c.lost_after_s, config::Range{0.5, 600.0});
  node.optional("forget_after_s", c.forget_after_s, config::Range{1.0, 86400.0});
  if (c.forget_after_s < c.lost_after_s) node.fail("forget_after_s", "must be at least lost_after_s");
}

HealthMonitor::HealthMonitor(MonitorConfig config) : config_(config) {}

void HealthMonitor::on_heartbeat(const HeartbeatInfo& hb, std::int64_t now_ns) {
  auto& r = records_[Key{hb.service, hb.pid}];
  // A heartbeat older than the last one (by the sender's clock) is a duplicate or reordered.
  if (r.seen && hb.sender_monotonic_ns <= r.last.sender_monotonic_ns) return;
  if (r.seen) r.previous = r.last;
  r.last = hb;
  r.received_ns = now_ns;
  r.seen = true;
}

Liveness HealthMonitor::liveness(const Record& r, std::int64_t now_ns) const {
  if (r.last.state == ServiceState::kStopping) return Liveness::kStopped;
  const double since = static_cast<double>(now_ns - r.received_ns) * 1e-9;
  return since > config_.lost_after_s ? Liveness::kLost : Liveness::kAlive;
}

std::vector<Transition> HealthMonitor::update(std::int64_t now_ns) {
  std::vector<Transition> out;
  for (auto it = records_.begin(); it != records_.end();) {
    Record& r = it->second;
    const Liveness now = liveness(r, now_ns);
    const auto push = [&](std::string what) { out.push_back(Transition{r.last.service, r.last.pid, std::move(what)}); };
    if (!r.announced) {
      push("appeared on " + r.last.host + ", " + to_string(r.last.state));
      r.announced = true;
    } else if (now != r.reported) {
      push(std::string(to_string(now)));
    } else if (r.last.state != r.reported_state) {
      push(std::string("state ") + to_string(r.reported_state) + " -> " + to_string(r.last.state));
    }
    r.reported = now;
    r.reported_state = r.last.state;
    const double since = static_cast<double>(now_ns - r.received_ns) * 1e-9;
    if (now != Liveness::kAlive && since > config_.forget_after_s) {
      it = records_.erase(it);
    } else {
      ++it;
    }
  }
  return out;
}

ServiceView HealthMonitor::view(const Record& r, std::int64_t now_ns) const {
  ServiceView v;
  v.service = r.last.service;
  v.pid = r.last.pid;
  v.host = r.last.host;
  v.state = r.last.state;
  v.liveness = liveness(r, now_ns);
  v.uptime_s = static_cast<double>(r.last.uptime_ns) * 1e-9;
  v.since_last_s = static_cast<double>(now_ns - r.received_ns) * 1e-9;
  v.detail = r.last.detail;
  for (const auto& t : r.last.topics) {
    TopicRate rate{t.topic, t.is_writer, t.messages, t.rejected, t.stalls, std::nullopt};
    if (r.previous) {
      const double dt = static_cast<double>(r.last.sender_monotonic_ns - r.previous->sender_monotonic_ns) * 1e-9;
      for (const auto& p : r.previous->topics) {
        if (p.topic == t.topic && p.is_writer == t.is_writer && dt > 0.0 && t.messages >= p.messages) {
          rate.rate_hz = static_cast<double>(t.messages - p.messages) / dt;
          break;
        }
      }
    }
    v.topics.push_back(rate);
  }
  return v;
}

std::vector<ServiceView> HealthMonitor::services(std::int64_t now_ns) const {
  std::vector<ServiceView> out;
  for (const auto& [key, r] : records_) out.push_back(view(r, now_ns));
  return out;
}

std::vector<TopicView> HealthMonitor::topics(std::int64_t now_ns) const {
  std::map<std::string, TopicView> by_topic;
  for (const auto& s : services(now_ns)) {
    if (s.liveness != Liveness::kAlive) continue;
    for (const auto& t : s.topics) {
      auto& v = by_topic[t.topic];
      v.topic = t.topic;
      if (t.is_writer) {
        ++v.writers;
        if (t.rate_hz) v.publish_rate_hz += *t.rate_hz;
      } else {
        ++v.readers;
        v.rejected += t.rejected;
        v.stalls += t.stalls;
      }
    }
  }
  std::vector<TopicView> out;
  for (auto& [name, v] : by_topic) out.push_back(v);
  return out;
}

std::string HealthMonitor::format(std::int64_t now_ns) const {
  std::ostringstream os;
  char line[512];
  const auto svc = services(now_ns);
  std::snprintf(line, sizeof(line), "%-24s %-8s %-20s %-9s %-8s %10s  %s\n", "SERVICE", "PID", "HOST", "STATE",
                "LIVE", "UPTIME_S", "DETAIL");
  os << line;
  for (const auto& s : svc) {
    std::snprintf(line, sizeof(line), "%-24s %-8u %-20s %-9s %-8s %10.1f  %s\n", s.service.c_str(), s.pid,
                  s.host.c_str(), to_string(s.state), to_string(s.liveness), s.uptime_s, s.detail.c_str());
    os << line;
  }
  if (svc.empty()) os << "(no service has sent a heartbeat)\n";
  os << "\n";
  std::snprintf(line, sizeof(line), "%-44s %7s %7s %12s %9s\n", "TOPIC", "WRITERS", "READERS", "RATE_HZ", "REJECTED");
  os << line;
  for (const auto& t : topics(now_ns)) {
    std::snprintf(line, sizeof(line), "%-44s %7d %7d %12.1f %9llu\n", t.topic.c_str(), t.writers, t.readers,
                  t.publish_rate_hz, static_cast<unsigned long long>(t.rejected));
    os << line;
  }
  return os.str();
}

}  // namespace airhockey::health
