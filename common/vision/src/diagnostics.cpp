#include "vision/diagnostics.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace airhockey::vision {

std::string DiagnosticsSnapshot::summary() const {
  char buf[320];
  std::snprintf(buf, sizeof buf,
                "%.1f fps, detection %.1f %%, frames %llu, dropped %llu, full-frame %llu, "
                "processing p50 %.3f / p90 %.3f / p99 %.3f / max %.3f ms",
                frame_rate_hz, 100.0 * detection_rate, static_cast<unsigned long long>(frames),
                static_cast<unsigned long long>(dropped), static_cast<unsigned long long>(full_frame_searches),
                processing_p50_ms, processing_p90_ms, processing_p99_ms, processing_max_ms);
  return buf;
}

Diagnostics::Diagnostics(std::size_t window, double nominal_rate_hz)
    : window_(std::max<std::size_t>(window, 2)),
      nominal_period_ns_(static_cast<std::int64_t>(1e9 / std::max(nominal_rate_hz, 1e-3))) {}

void Diagnostics::reset() {
  entries_.clear();
  totals_ = {};
  have_last_ = false;
}

bool Diagnostics::on_frame(std::int64_t stamp_ns, std::uint64_t sequence, bool detected, bool full_frame,
                           std::int64_t processing_ns) {
  if (have_last_ && stamp_ns <= last_stamp_) {
    ++totals_.out_of_order;
    return false;
  }
  if (have_last_) {
    if (sequence != 0 && last_seq_ != 0) {
      if (sequence > last_seq_ + 1) totals_.dropped += sequence - last_seq_ - 1;
    } else {
      const std::int64_t gap = stamp_ns - last_stamp_;
      if (gap > nominal_period_ns_ * 3 / 2)
        totals_.dropped += static_cast<std::uint64_t>(std::llround(static_cast<double>(gap) / nominal_period_ns_)) - 1;
    }
  }
  have_last_ = true;
  last_stamp_ = stamp_ns;
  last_seq_ = sequence;
  ++totals_.frames;
  if (detected) ++totals_.detections;
  if (full_frame) ++totals_.full_frame_searches;
  entries_.push_back({stamp_ns, detected, processing_ns});
  while (entries_.size() > window_) entries_.pop_front();
  return true;
}

DiagnosticsSnapshot Diagnostics::snapshot() const {
  DiagnosticsSnapshot s = totals_;
  if (entries_.empty()) return s;
  if (entries_.size() >= 2) {
    const double span = static_cast<double>(entries_.back().stamp_ns - entries_.front().stamp_ns) * 1e-9;
    if (span > 0) s.frame_rate_hz = static_cast<double>(entries_.size() - 1) / span;
  }
  std::vector<std::int64_t> times;
  times.reserve(entries_.size());
  std::size_t detected = 0;
  for (const auto& e : entries_) {
    times.push_back(e.processing_ns);
    if (e.detected) ++detected;
  }
  s.detection_rate = static_cast<double>(detected) / static_cast<double>(entries_.size());
  std::sort(times.begin(), times.end());
  auto pct = [&](double p) {
    const auto i = static_cast<std::size_t>(std::min<double>(std::floor(p * static_cast<double>(times.size())),
                                                             static_cast<double>(times.size() - 1)));
    return static_cast<double>(times[i]) * 1e-6;
  };
  s.processing_p50_ms = pct(0.5);
  s.processing_p90_ms = pct(0.9);
  s.processing_p99_ms = pct(0.99);
  s.processing_max_ms = static_cast<double>(times.back()) * 1e-6;
  return s;
}

}  // namespace airhockey::vision
