#pragma once
// Tells a stream that stopped delivering while its writer went on writing: the stall a reliable
// lock-step command stream showed (the simulator's commands stopped for minutes while the safety
// service kept writing them, and another reader of the same writer kept getting them). No DDS
// here: the caller hands in, at each check, when its reader last accepted a sample, how many
// writers it is matched with, and how far the writers are ahead of it: the samples a writer says
// it has written (its heartbeat's topic counter) beyond the newest header.seq this reader got
// from it, the largest over the writers (dds/stream_watch.hpp).
//
// Stalled: at least one matched writer, no sample for stall_after_s, and a writer more than
// min_samples_ahead samples ahead (it wrote after the last sample this reader got: a writer that
// stopped writing, or died, is no stall; a writer that has just resumed, its heartbeat quicker
// than its samples, is not that far ahead). The first check that finds it says kRecover
// (re-create the reader); while it lasts, kRecover again every retry_after_s, kStalled in
// between. Times are monotonic [ns].
#include <cstdint>

#include "config/config.hpp"

namespace airhockey::health {

struct StreamWatchdogConfig {
  double stall_after_s = 1.0;  ///< no sample this long while the writers write: stalled [s]
  double retry_after_s = 2.0;  ///< a stall that outlives a recovery: recover again after this [s]
  int min_samples_ahead = 5;   ///< a writer this many samples ahead, or more, wrote past us
};
void read_config(config::Node& node, StreamWatchdogConfig& c);

class StreamWatchdog {
 public:
  enum class Verdict {
    kOk,       ///< delivering, idle, or its writers silent
    kRecover,  ///< stalled: re-create the reader now
    kStalled,  ///< still stalled, a recovery was tried less than retry_after_s ago
  };

  /// Throws std::invalid_argument for non-positive or non-finite times.
  explicit StreamWatchdog(const StreamWatchdogConfig& config = {});

  /// One check at `now_ns`. last_sample_ns: the newest accepted sample (-1: none yet; quiet
  /// counts from the first check then); matched_writers: the reader's; samples_ahead: the
  /// farthest a writer is ahead of this reader (-1: unknown, never a stall).
  Verdict check(std::int64_t now_ns, std::int64_t last_sample_ns, std::size_t matched_writers,
                std::int64_t samples_ahead);

  bool stalled() const { return stalled_; }
  std::uint64_t stalls() const { return stalls_; }          ///< stalls found (their first kRecover)
  std::uint64_t recoveries() const { return recoveries_; }  ///< kRecover verdicts
  std::uint64_t recovered() const { return recovered_; }    ///< stalls that ended with a sample
  /// The longest stall so far, from the last sample before it to the first after it (or now) [s].
  double longest_stall_s() const { return longest_ns_ * 1e-9; }

 private:
  StreamWatchdogConfig config_;
  std::int64_t stall_after_ns_, retry_after_ns_;
  std::int64_t seen_sample_ns_ = -1;       // last_sample_ns at the previous check
  std::int64_t quiet_since_ns_ = -1;       // no sample since (the last sample, or the first check)
  bool stalled_ = false;
  std::int64_t last_recovery_ns_ = 0;
  std::uint64_t stalls_ = 0, recoveries_ = 0, recovered_ = 0;
  std::int64_t longest_ns_ = 0;
};

const char* to_string(StreamWatchdog::Verdict v);

}  // namespace airhockey::health
