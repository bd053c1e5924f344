#include "dds/heartbeat.hpp"

#include <unistd.h>

#include "runtime/time.hpp"

namespace airhockey::dds {

HeartbeatPublisher::HeartbeatPublisher(Participant& participant, std::string host, std::chrono::milliseconds period)
    : participant_(participant),
      writer_(participant.create_writer(topics::kHeartbeat)),
      host_(std::move(host)),
      period_(period),
      start_ns_(runtime::monotonic_ns()) {
  thread_ = std::thread([this] { run(); });
}

HeartbeatPublisher::~HeartbeatPublisher() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
    state_ = msgs::SERVICE_STOPPING;
    cv_.notify_all();
  }
  thread_.join();
  publish_now();
  writer_->wait_for_acknowledgments(std::chrono::milliseconds(200));
}

void HeartbeatPublisher::set_state(msgs::ServiceState state, const std::string& detail) {
  bool state_changed = false;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    state_changed = state_ != state;
    state_ = state;
    detail_ = detail.substr(0, 255);
  }
  // A new state goes out at once; a new detail (counters that change all the time) waits for the
  // next periodic heartbeat, so that services may call this as often as they like.
  if (state_changed) publish_now();
}

void HeartbeatPublisher::publish_now() {
  msgs::Heartbeat hb;
  const std::int64_t now = runtime::monotonic_ns();
  hb.header().stamp_ns(runtime::wall_ns());
  hb.service(participant_.options().service_name.substr(0, 64));
  hb.pid(static_cast<std::uint32_t>(getpid()));
  hb.host(host_.substr(0, 64));
  {
    std::lock_guard<std::mutex> lock(mutex_);
    hb.state(state_);
    hb.detail(detail_);
  }
  hb.uptime_ns(now - start_ns_);
  hb.monotonic_ns(now);
  for (const auto& c : participant_.counters()) {
    if (hb.topics().size() >= 32) break;
    msgs::TopicCounter counter;
    counter.topic(c->topic.substr(0, 96));
    counter.is_writer(c->is_writer);
    counter.messages(c->messages.load(std::memory_order_relaxed));
    counter.rejected(c->rejected.load(std::memory_order_relaxed));
    counter.stalls(c->stalls.load(std::memory_order_relaxed));
    hb.topics().push_back(counter);
  }
  std::lock_guard<std::mutex> lock(write_mutex_);
  writer_->write(hb);
}

void HeartbeatPublisher::run() {
  std::unique_lock<std::mutex> lock(mutex_);
  while (!stop_) {
    lock.unlock();
    publish_now();
    lock.lock();
    cv_.wait_for(lock, period_, [this] { return stop_; });
  }
}

}  // namespace airhockey::dds
