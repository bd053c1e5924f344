#include "dds/stream_watch.hpp"

#include "runtime/time.hpp"

namespace airhockey::dds {

WriterCounts::WriterCounts(Participant& participant) {
  reader_ = participant.create_reader(topics::kHeartbeat, [this](const msgs::Heartbeat& hb) {
    const std::int64_t now = runtime::monotonic_ns();
    const std::string service = hb.service().to_string();
    std::lock_guard<std::mutex> lock(mutex_);
    for (const auto& t : hb.topics()) {
      if (!t.is_writer()) continue;
      by_topic_[t.topic().to_string()][service] = Entry{t.messages(), now};
    }
  });
}

std::map<std::string, std::uint64_t> WriterCounts::writers_of(const std::string& topic, double max_age_s) const {
  const std::int64_t oldest = runtime::monotonic_ns() - static_cast<std::int64_t>(max_age_s * 1e9);
  std::map<std::string, std::uint64_t> out;
  std::lock_guard<std::mutex> lock(mutex_);
  const auto it = by_topic_.find(topic);
  if (it == by_topic_.end()) return out;
  for (const auto& [service, e] : it->second)
    if (e.received_ns >= oldest) out[service] = e.messages;
  return out;
}

}  // namespace airhockey::dds
