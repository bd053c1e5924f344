#pragma once
// What `airhockey hz TOPIC` measures of one topic's samples, knowing nothing of DDS: the rate by
// the receive clock and by the samples' own stamps, the samples lost by the writers' sequence
// numbers (per writer, header.source), and the jitter of the receive intervals.
#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace airhockey::health {

struct TopicRateFigures {
  std::uint64_t samples = 0;
  double window_s = 0.0;         ///< receive time from the first sample to the last
  double rate_hz = 0.0;          ///< (samples - 1) / window_s
  double stamp_rate_hz = 0.0;    ///< by header.stamp_ns (the data's clock), 0 if stamps do not advance
  std::uint64_t lost = 0;        ///< by header.seq: samples the writers wrote that did not arrive
  std::uint64_t writers = 0;     ///< distinct header.source
  double mean_interval_ms = 0.0;  ///< receive intervals
  double jitter_ms = 0.0;         ///< their standard deviation
  double min_interval_ms = 0.0;
  double max_interval_ms = 0.0;   ///< the longest gap
  std::uint64_t out_of_order = 0;  ///< seq not above the writer's previous one
};

class TopicRate {
 public:
  /// One received sample: the receive time (any monotonic clock), its header.
  void on_sample(std::int64_t receive_ns, std::int64_t stamp_ns, const std::string& source, std::uint64_t seq);
  TopicRateFigures figures() const;
  void reset() { *this = TopicRate(); }

 private:
  struct Writer {
    std::uint64_t first_seq = 0;
    std::uint64_t last_seq = 0;
    std::uint64_t received = 0;
  };
  std::uint64_t samples_ = 0;
  std::int64_t first_ns_ = 0, last_ns_ = 0;
  std::int64_t first_stamp_ = 0, last_stamp_ = 0;
  double sum_ = 0.0, sum_sq_ = 0.0;  // intervals, ns
  double min_ = 0.0, max_ = 0.0;
  std::uint64_t out_of_order_ = 0;
  std::map<std::string, Writer> writers_;
};

/// One line of figures, e.g. "rate 1000.1 Hz (stamps 1000.0 Hz) samples 5001 lost 0 ...".
std::string format_rate(const TopicRateFigures& f);

}  // namespace airhockey::health
