#include "health/topic_rate.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace airhockey::health {

void TopicRate::on_sample(std::int64_t receive_ns, std::int64_t stamp_ns, const std::string& source, std::uint64_t seq) {
  if (samples_ == 0) {
    first_ns_ = receive_ns;
    first_stamp_ = last_stamp_ = stamp_ns;
  } else {
    const double dt = static_cast<double>(receive_ns - last_ns_);
    sum_ += dt;
    sum_sq_ += dt * dt;
    min_ = samples_ == 1 ? dt : std::min(min_, dt);
    max_ = samples_ == 1 ? dt : std::max(max_, dt);
    first_stamp_ = std::min(first_stamp_, stamp_ns);
    last_stamp_ = std::max(last_stamp_, stamp_ns);
  }
  last_ns_ = receive_ns;
  ++samples_;
  auto [it, fresh] = writers_.try_emplace(source);
  Writer& w = it->second;
  if (fresh) {
    w.first_seq = w.last_seq = seq;
  } else if (seq <= w.last_seq) {
    ++out_of_order_;
    w.first_seq = std::min(w.first_seq, seq);
  } else {
    w.last_seq = seq;
  }
  ++w.received;
}

TopicRateFigures TopicRate::figures() const {
  TopicRateFigures f;
  f.samples = samples_;
  f.writers = writers_.size();
  f.out_of_order = out_of_order_;
  for (const auto& [source, w] : writers_) {
    const std::uint64_t written = w.last_seq - w.first_seq + 1;
    if (written > w.received) f.lost += written - w.received;
  }
  if (samples_ < 2) return f;
  f.window_s = static_cast<double>(last_ns_ - first_ns_) * 1e-9;
  if (f.window_s > 0) f.rate_hz = static_cast<double>(samples_ - 1) / f.window_s;
  if (last_stamp_ > first_stamp_) {
    // Several writers on one topic (keyed instances) share the stamps' span.
    f.stamp_rate_hz = static_cast<double>(samples_ - writers_.size()) / (static_cast<double>(last_stamp_ - first_stamp_) * 1e-9);
  }
  const double n = static_cast<double>(samples_ - 1);
  const double mean = sum_ / n;
  f.mean_interval_ms = mean * 1e-6;
  f.jitter_ms = std::sqrt(std::max(0.0, sum_sq_ / n - mean * mean)) * 1e-6;
  f.min_interval_ms = min_ * 1e-6;
  f.max_interval_ms = max_ * 1e-6;
  return f;
}

std::string format_rate(const TopicRateFigures& f) {
  char line[512];
  std::snprintf(line, sizeof line,
                "rate %.1f Hz (stamps %.1f Hz) samples %llu writers %llu lost %llu out_of_order %llu "
                "interval mean %.3f ms jitter %.3f ms min %.3f ms max %.3f ms",
                f.rate_hz, f.stamp_rate_hz, static_cast<unsigned long long>(f.samples),
                static_cast<unsigned long long>(f.writers), static_cast<unsigned long long>(f.lost),
                static_cast<unsigned long long>(f.out_of_order), f.mean_interval_ms, f.jitter_ms, f.min_interval_ms,
                f.max_interval_ms);
  return line;
}

}  // namespace airhockey::health
