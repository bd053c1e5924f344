#pragma once
// Latency of the camera pipeline as one observer process sees it: simulator (or camera driver) ->
// vision -> estimator -> world state, stage by stage, in the observer's monotonic clock.
//
// Clocks. Message stamps are on the clock owner's clock (the simulator's or the hardware's, see
// idl/common.idl); arrivals are on the observer's monotonic clock [ns]. The owner's clock is
// mapped to the observer's by offset = min over the joint states (1 kHz) of (arrival - stamp),
// taken over a rolling window of two seconds of arrivals: the offset includes the smallest
// joint-state transport time, so every "from exposure" figure below is short by that much (tens of
// microseconds on one host). No clock synchronisation between hosts is needed: only the
// observer's clock is used.
//
// Stages (each a set of samples in milliseconds). Every stage is timed from a stamp of the clock
// owner to an arrival here, never from one arrival here to another: this process receives each
// topic on its own, so the order in which it sees a detection and the puck state built from it
// says nothing about the services (the puck state often comes first).
//   kExposureToFrame          mid-exposure -> camera frame (half the exposure, camera latency,
//                             rendering, a 0.9 MB frame through DDS)
//   kExposureEndToFrame       exposure end (the image exists) -> camera frame
//   kExposureEndToDetection   exposure end -> detection (+ vision and one more DDS hop)
//   kVisionProcessing         the detection's own processing_ns
//   kExposureEndToPuckState   exposure end -> the PuckState built from the detection (+ the
//                             estimator and one more hop): what the software adds once the image
//                             exists
//   kExposureToPuckState      mid-exposure -> PuckState
//   kTickToWorldState         a world state's stamp (the control tick) -> its arrival
//   kExposureToWorldState     mid-exposure -> arrival of the first world state whose puck contains
//                             the detection (puck_measurement_ns at or after its stamp); the 50 Hz
//                             world state samples the 120 Hz detections, so this includes the wait
//                             for the next tick (0-20 ms)
// Frames, detections and puck states are matched by the frame's mid-exposure stamp; the
// exposure-end stages need the frame (its exposure duration) and are timed whichever arrives
// first. Entries older than `match_window_ns` of arrival time are dropped.

#include <array>
#include <cstddef>
#include <cstdint>
#include <deque>
#include <map>
#include <string>
#include <vector>

namespace airhockey::health {

struct LatencySummary {
  std::size_t count = 0;
  double median_ms = 0, p90_ms = 0, p99_ms = 0, max_ms = 0;
};

/// Percentiles of `samples` (nearest rank); count 0 when empty.
LatencySummary summarize(std::vector<double> samples);

class PipelineLatency {
 public:
  enum Stage : std::size_t {
    kExposureToFrame,
    kExposureEndToFrame,
    kExposureEndToDetection,
    kVisionProcessing,
    kExposureEndToPuckState,
    kExposureToPuckState,
    kTickToWorldState,
    kExposureToWorldState,
    kStageCount
  };
  static const char* name(Stage s);

  explicit PipelineLatency(std::int64_t match_window_ns = 1'000'000'000);

  void on_joint_state(std::int64_t stamp_ns, std::int64_t arrival_ns);
  void on_frame(std::int64_t exposure_mid_ns, std::int64_t exposure_end_ns, std::int64_t arrival_ns);
  void on_detection(std::int64_t exposure_mid_ns, std::int64_t processing_ns, std::int64_t arrival_ns);
  void on_puck_state(std::int64_t measurement_ns, std::int64_t arrival_ns);
  void on_world_state(std::int64_t stamp_ns, std::int64_t puck_measurement_ns, std::int64_t arrival_ns);

  /// True once a joint state has mapped the owner's clock.
  bool clock_mapped() const { return have_offset_; }
  /// The current clock offset [ns] (observer arrival - owner stamp).
  std::int64_t offset_ns() const;

  const std::vector<double>& samples(Stage s) const { return samples_[s]; }
  LatencySummary summary(Stage s) const { return summarize(samples_[s]); }
  /// Drops the samples (not the clock mapping nor the pending matches).
  void clear_samples();
  /// A table of every stage: count, median, p90, p99, max.
  std::string format() const;

 private:
  struct Pending {
    std::int64_t exposure_end_ns = -1;      ///< known once the frame arrived
    std::int64_t detection_arrival_ns = -1;
    std::int64_t puck_state_arrival_ns = -1;
    std::int64_t offset_ns = 0;             ///< the clock offset when the entry was made
    bool frame_seen = false;
    std::int64_t first_arrival_ns = 0;
  };
  void add(Stage s, std::int64_t delta_ns);
  Pending& entry(std::int64_t exposure_mid_ns, std::int64_t arrival_ns);
  void expire(std::int64_t arrival_ns);
  std::int64_t to_observer(std::int64_t stamp_ns) const { return stamp_ns + offset_ns(); }

  std::int64_t match_window_ns_;
  // Rolling minimum: the current one-second bucket and the previous one.
  bool have_offset_ = false;
  std::int64_t bucket_start_ns_ = 0;
  std::int64_t bucket_min_ = 0, previous_min_ = 0;
  bool have_previous_ = false;
  std::map<std::int64_t, Pending> pending_;    ///< by mid-exposure stamp
  std::deque<std::int64_t> unassigned_;        ///< detection stamps not yet seen in a world state
  std::int64_t newest_world_measurement_ns_ = -1;
  std::array<std::vector<double>, kStageCount> samples_;
};

}  // namespace airhockey::health
