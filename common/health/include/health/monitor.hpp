#pragma once
// The health monitor's logic, free of DDS: it is fed heartbeats (as plain structs) with the
// local monotonic time they arrived, and tells which services are alive, lost or stopped,
// and the publish rate of every topic.
//
// Rates: a heartbeat carries cumulative message counts and the sender's monotonic clock, so
// the rate of a topic endpoint is (count difference) / (sender clock difference) between two
// heartbeats of the same process; it needs two heartbeats.
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "config/config.hpp"

namespace airhockey::health {

enum class ServiceState { kStarting, kRunning, kDegraded, kFault, kStopping };
const char* to_string(ServiceState state);

struct TopicCount {
  std::string topic;
  bool is_writer = false;
  std::uint64_t messages = 0;
  std::uint64_t rejected = 0;
  std::uint64_t stalls = 0;  ///< readers: stalls their watchdog found
};

struct HeartbeatInfo {
  std::string service;
  std::uint32_t pid = 0;
  std::string host;
  ServiceState state = ServiceState::kStarting;
  std::int64_t uptime_ns = 0;
  std::int64_t sender_monotonic_ns = 0;
  std::string detail;
  std::vector<TopicCount> topics;
};

struct MonitorConfig {
  double lost_after_s = 3.5;     ///< no heartbeat for this long: LOST
  double forget_after_s = 30.0;  ///< stopped or lost services are dropped after this long
};
void read_config(config::Node& node, MonitorConfig& c);

enum class Liveness { kAlive, kLost, kStopped };
const char* to_string(Liveness liveness);

struct TopicRate {
  std::string topic;
  bool is_writer = false;
  std::uint64_t messages = 0;
  std::uint64_t rejected = 0;
  std::uint64_t stalls = 0;
  std::optional<double> rate_hz;  ///< unknown until two heartbeats have arrived
};

struct ServiceView {
  std::string service;
  std::uint32_t pid = 0;
  std::string host;
  ServiceState state = ServiceState::kStarting;
  Liveness liveness = Liveness::kAlive;
  double uptime_s = 0.0;
  double since_last_s = 0.0;
  std::string detail;
  std::vector<TopicRate> topics;
};

/// Per topic, over all live services.
struct TopicView {
  std::string topic;
  int writers = 0;
  int readers = 0;
  double publish_rate_hz = 0.0;  ///< sum over writers with a known rate
  std::uint64_t rejected = 0;    ///< sum over readers
  std::uint64_t stalls = 0;      ///< sum over readers: the stream stopped while a writer wrote
};

/// A change worth logging: a service appeared, was lost, stopped, or changed state.
struct Transition {
  std::string service;
  std::uint32_t pid = 0;
  std::string what;
};

class HealthMonitor {
 public:
  explicit HealthMonitor(MonitorConfig config = {});

  /// Records a heartbeat received at local monotonic time now_ns.
  void on_heartbeat(const HeartbeatInfo& hb, std::int64_t now_ns);
  /// Updates liveness at now_ns and returns what changed since the last call.
  std::vector<Transition> update(std::int64_t now_ns);

  std::vector<ServiceView> services(std::int64_t now_ns) const;
  std::vector<TopicView> topics(std::int64_t now_ns) const;
  /// The operator's table: services, then topics.
  std::string format(std::int64_t now_ns) const;

 private:
  struct Record {
    HeartbeatInfo last;
    std::optional<HeartbeatInfo> previous;
    std::int64_t received_ns = 0;
    bool seen = false;
    Liveness reported = Liveness::kAlive;
    ServiceState reported_state = ServiceState::kStarting;
    bool announced = false;
  };
  using Key = std::pair<std::string, std::uint32_t>;
  Liveness liveness(const Record& r, std::int64_t now_ns) const;
  ServiceView view(const Record& r, std::int64_t now_ns) const;

  MonitorConfig config_;
  std::map<Key, Record> records_;
};

}  // namespace airhockey::health
