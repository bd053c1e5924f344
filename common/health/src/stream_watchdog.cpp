#include "health/stream_watchdog.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace airhockey::health {

void read_config(config::Node& node, StreamWatchdogConfig& c) {
  node.optional("stall_after_s", c.stall_after_s, config::Range{0.05, 600.0});
  node.optional("retry_after_s", c.retry_after_s, config::Range{0.05, 600.0});
  node.optional("min_samples_ahead", c.min_samples_ahead, config::Range{1, 1000000});
}

StreamWatchdog::StreamWatchdog(const StreamWatchdogConfig& config) : config_(config) {
  if (!(std::isfinite(config.stall_after_s) && config.stall_after_s > 0.0) ||
      !(std::isfinite(config.retry_after_s) && config.retry_after_s > 0.0) || config.min_samples_ahead < 1)
    throw std::invalid_argument("StreamWatchdog: stall_after_s and retry_after_s must be > 0, min_samples_ahead >= 1");
  stall_after_ns_ = static_cast<std::int64_t>(config.stall_after_s * 1e9);
  retry_after_ns_ = static_cast<std::int64_t>(config.retry_after_s * 1e9);
}

StreamWatchdog::Verdict StreamWatchdog::check(std::int64_t now_ns, std::int64_t last_sample_ns,
                                              std::size_t matched_writers, std::int64_t samples_ahead) {
  if (last_sample_ns >= 0 && last_sample_ns != seen_sample_ns_) {
    // A sample since the last check: a stall ends (the first sample after it ends it).
    if (stalled_) {
      ++recovered_;
      longest_ns_ = std::max(longest_ns_, last_sample_ns - quiet_since_ns_);
      stalled_ = false;
    }
    seen_sample_ns_ = last_sample_ns;
    quiet_since_ns_ = last_sample_ns;
  } else if (quiet_since_ns_ < 0) {
    quiet_since_ns_ = now_ns;  // no sample yet: quiet from the first check
  }
  if (stalled_) longest_ns_ = std::max(longest_ns_, now_ns - quiet_since_ns_);
  const bool writer_past_us = samples_ahead >= config_.min_samples_ahead;
  if (matched_writers == 0 || !writer_past_us || now_ns - quiet_since_ns_ < stall_after_ns_) {
    // Its writers gone, or silent: no stall (one that was ends, not recovered).
    if (stalled_ && (matched_writers == 0 || !writer_past_us)) stalled_ = false;
    return Verdict::kOk;
  }
  if (!stalled_) {
    stalled_ = true;
    ++stalls_;
    ++recoveries_;
    last_recovery_ns_ = now_ns;
    return Verdict::kRecover;
  }
  if (now_ns - last_recovery_ns_ >= retry_after_ns_) {
    ++recoveries_;
    last_recovery_ns_ = now_ns;
    return Verdict::kRecover;
  }
  return Verdict::kStalled;
}

const char* to_string(StreamWatchdog::Verdict v) {
  switch (v) {
    case StreamWatchdog::Verdict::kOk: return "ok";
    case StreamWatchdog::Verdict::kRecover: return "recover";
    case StreamWatchdog::Verdict::kStalled: return "stalled";
  }
  return "?";
}

}  // namespace airhockey::health
