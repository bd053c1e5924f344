#pragma once
// Diagnostics of a vision pipeline: frame rate and detection rate over a sliding window of frame
// stamps, dropped frames (gaps in the frame sequence numbers, or stamps further apart than
// 1.5 nominal periods when no sequence numbers are known), and processing time percentiles.
// Stamps in nanoseconds of the camera's clock; processing times in wall nanoseconds.

#include <cstdint>
#include <deque>
#include <string>
#include <vector>

namespace airhockey::vision {

struct DiagnosticsSnapshot {
  std::uint64_t frames = 0;           ///< frames processed since start
  std::uint64_t detections = 0;       ///< frames with a detection
  std::uint64_t full_frame_searches = 0;
  std::uint64_t dropped = 0;          ///< frames missing from the sequence
  std::uint64_t out_of_order = 0;     ///< frames older than the previous one (skipped)
  double frame_rate_hz = 0.0;         ///< over the window
  double detection_rate = 0.0;        ///< fraction of frames in the window with a detection
  double processing_p50_ms = 0.0, processing_p90_ms = 0.0, processing_p99_ms = 0.0, processing_max_ms = 0.0;
  std::string summary() const;        ///< one line for logs and heartbeats
};

class Diagnostics {
 public:
  /// `window` frames are kept for the rates and percentiles; nominal_rate_hz sets the gap
  /// threshold when frames carry no sequence number (sequence 0).
  explicit Diagnostics(std::size_t window = 600, double nominal_rate_hz = 120.0);

  /// Records one frame. Returns false (and counts it) when the frame is older than the last one.
  bool on_frame(std::int64_t stamp_ns, std::uint64_t sequence, bool detected, bool full_frame,
                std::int64_t processing_ns);
  DiagnosticsSnapshot snapshot() const;
  void reset();

 private:
  struct Entry {
    std::int64_t stamp_ns;
    bool detected;
    std::int64_t processing_ns;
  };
  std::size_t window_;
  std::int64_t nominal_period_ns_;
  std::deque<Entry> entries_;
  DiagnosticsSnapshot totals_;
  bool have_last_ = false;
  std::int64_t last_stamp_ = 0;
  std::uint64_t last_seq_ = 0;
};

}  // namespace airhockey::vision
