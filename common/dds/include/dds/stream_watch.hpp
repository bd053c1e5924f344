#pragma once
// A watchdog for one reader: finds its stream stopped while a writer goes on writing, within
// stall_after_s (health::StreamWatchdog), and recovers it by re-creating the reader
// (Reader::recreate: a fresh match with every writer). What a writer has written comes from its
// heartbeats (the topic counters every service publishes once a second); what this reader got
// from it, from the newest header.seq it accepted from that writer. Counted in the reader's
// EndpointCounters::stalls (the heartbeat's topic counter, the health monitor's
// airhockey_topic_stalls).
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <string>

#include "dds/participant.hpp"
#include "health/stream_watchdog.hpp"

namespace airhockey::dds {

/// Every service's heartbeat topic counters, newest first: how many samples each writer says it
/// has written (its service name, the header.source of what it writes).
class WriterCounts {
 public:
  explicit WriterCounts(Participant& participant);
  /// The writers of `topic` seen in a heartbeat within max_age_s (monotonic, this host's clock of
  /// arrival): service name -> samples written.
  std::map<std::string, std::uint64_t> writers_of(const std::string& topic, double max_age_s = 3.0) const;

 private:
  struct Entry {
    std::uint64_t messages = 0;
    std::int64_t received_ns = 0;
  };
  mutable std::mutex mutex_;
  std::map<std::string, std::map<std::string, Entry>> by_topic_;  // topic -> service -> entry
  std::unique_ptr<Reader<msgs::Heartbeat>> reader_;
};

template <typename Msg>
class StreamWatch {
 public:
  StreamWatch(Reader<Msg>& reader, const WriterCounts& counts, std::string topic,
              const health::StreamWatchdogConfig& config = {})
      : reader_(reader), counts_(counts), topic_(std::move(topic)), watchdog_(config) {}

  /// One check (every 0.1-0.2 s); on a stall re-creates the reader and counts it. The verdict.
  health::StreamWatchdog::Verdict check(std::int64_t now_ns) {
    ahead_ = samples_ahead();
    const auto v = watchdog_.check(now_ns, reader_.last_sample_ns(), reader_.matched_writers(), ahead_);
    if (v == health::StreamWatchdog::Verdict::kRecover) {
      if (watchdog_.stalls() > counted_) {
        counted_ = watchdog_.stalls();
        reader_.count_stall();
      }
      reader_.recreate();
    }
    return v;
  }
  const health::StreamWatchdog& watchdog() const { return watchdog_; }
  /// At the last check: the farthest a writer was ahead of this reader (-1: no writer heartbeat).
  std::int64_t last_samples_ahead() const { return ahead_; }

 private:
  std::int64_t samples_ahead() const {
    const auto writers = counts_.writers_of(topic_);
    if (writers.empty()) return -1;
    const auto got = reader_.last_seqs();
    std::int64_t ahead = -1;
    for (const auto& [service, written] : writers) {
      const auto it = got.find(service);
      const std::uint64_t last = it == got.end() ? 0 : it->second;
      // A restarted writer counts from 0 again, below what we got from its predecessor: not ahead.
      ahead = std::max(ahead, written >= last ? static_cast<std::int64_t>(written - last) : std::int64_t{0});
    }
    return ahead;
  }

  Reader<Msg>& reader_;
  const WriterCounts& counts_;
  std::string topic_;
  health::StreamWatchdog watchdog_;
  std::int64_t ahead_ = -1;
  std::uint64_t counted_ = 0;  // stalls added to the reader's counters
};

}  // namespace airhockey::dds
