#pragma once
// The heartbeat every service publishes: name, host, pid, state, uptime and the counters of
// every topic endpoint of its participant, once per period (1 s by default), latched.
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "dds/participant.hpp"

namespace airhockey::dds {

class HeartbeatPublisher {
 public:
  HeartbeatPublisher(Participant& participant, std::string host,
                     std::chrono::milliseconds period = std::chrono::milliseconds(1000));
  ~HeartbeatPublisher();  ///< publishes a last SERVICE_STOPPING heartbeat
  HeartbeatPublisher(const HeartbeatPublisher&) = delete;
  HeartbeatPublisher& operator=(const HeartbeatPublisher&) = delete;

  /// The state and a short detail text shown by `airhockey status`. A change of state is
  /// published at once; the detail goes out with the next periodic heartbeat.
  void set_state(msgs::ServiceState state, const std::string& detail = "");
  /// Publishes one now (also done every period by the internal thread).
  void publish_now();

 private:
  void run();
  Participant& participant_;
  std::unique_ptr<Writer<msgs::Heartbeat>> writer_;
  std::string host_;
  std::chrono::milliseconds period_;
  std::int64_t start_ns_;
  std::mutex mutex_;        // state, detail, stop
  std::mutex write_mutex_;  // the writer is used from two threads
  std::condition_variable cv_;
  bool stop_ = false;
  msgs::ServiceState state_ = msgs::SERVICE_STARTING;
  std::string detail_;
  std::thread thread_;
};

}  // namespace airhockey::dds
