#pragma once
// DDS adapter of the health monitor: heartbeat messages into the monitor's plain structs.
#include "dds/message_types.hpp"
#include "health/monitor.hpp"

namespace airhockey::status {

inline health::HeartbeatInfo to_info(const msgs::Heartbeat& hb) {
  health::HeartbeatInfo info;
  info.service = hb.service().to_string();
  info.pid = hb.pid();
  info.host = hb.host().to_string();
  info.state = static_cast<health::ServiceState>(hb.state());  // validated: in range
  info.uptime_ns = hb.uptime_ns();
  info.sender_monotonic_ns = hb.monotonic_ns();
  info.detail = hb.detail().to_string();
  for (const auto& t : hb.topics())
    info.topics.push_back(health::TopicCount{t.topic().to_string(), t.is_writer(), t.messages(), t.rejected(), t.stalls()});
  return info;
}

}  // namespace airhockey::status
