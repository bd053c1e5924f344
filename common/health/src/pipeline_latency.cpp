#include "health/pipeline_latency.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace airhockey::health {

namespace {
constexpr std::int64_t kBucketNs = 1'000'000'000;
}

LatencySummary summarize(std::vector<double> v) {
  LatencySummary s;
  s.count = v.size();
  if (v.empty()) return s;
  std::sort(v.begin(), v.end());
  const auto rank = [&](double q) {
    const auto i = static_cast<std::size_t>(std::ceil(q * static_cast<double>(v.size()))) ;
    return v[std::min(v.size() - 1, i == 0 ? 0 : i - 1)];
  };
  s.median_ms = rank(0.5);
  s.p90_ms = rank(0.9);
  s.p99_ms = rank(0.99);
  s.max_ms = v.back();
  return s;
}

const char* PipelineLatency::name(Stage s) {
  switch (s) {
    case kExposureToFrame: return "exposure (mid) -> frame";
    case kExposureEndToFrame: return "exposure end -> frame";
    case kExposureEndToDetection: return "exposure end -> detection";
    case kVisionProcessing: return "vision processing";
    case kExposureEndToPuckState: return "exposure end -> puck state";
    case kExposureToPuckState: return "exposure (mid) -> puck state";
    case kTickToWorldState: return "control tick -> world state";
    case kExposureToWorldState: return "exposure (mid) -> world state";
    case kStageCount: break;
  }
  return "?";
}

PipelineLatency::PipelineLatency(std::int64_t match_window_ns) : match_window_ns_(match_window_ns) {}

std::int64_t PipelineLatency::offset_ns() const {
  return have_previous_ ? std::min(bucket_min_, previous_min_) : bucket_min_;
}

void PipelineLatency::on_joint_state(std::int64_t stamp_ns, std::int64_t arrival_ns) {
  const std::int64_t d = arrival_ns - stamp_ns;
  if (!have_offset_) {
    have_offset_ = true;
    bucket_start_ns_ = arrival_ns;
    bucket_min_ = d;
    return;
  }
  if (arrival_ns - bucket_start_ns_ >= kBucketNs) {
    previous_min_ = bucket_min_;
    have_previous_ = true;
    bucket_start_ns_ = arrival_ns;
    bucket_min_ = d;
  } else {
    bucket_min_ = std::min(bucket_min_, d);
  }
}

void PipelineLatency::add(Stage s, std::int64_t delta_ns) {
  samples_[s].push_back(static_cast<double>(delta_ns) * 1e-6);
}

PipelineLatency::Pending& PipelineLatency::entry(std::int64_t exposure_mid_ns, std::int64_t arrival_ns) {
  auto [it, inserted] = pending_.try_emplace(exposure_mid_ns);
  if (inserted) {
    it->second.first_arrival_ns = arrival_ns;
    it->second.offset_ns = offset_ns();
  }
  return it->second;
}

void PipelineLatency::expire(std::int64_t arrival_ns) {
  for (auto it = pending_.begin(); it != pending_.end();) {
    if (arrival_ns - it->second.first_arrival_ns > match_window_ns_) it = pending_.erase(it);
    else ++it;
  }
  while (unassigned_.size() > 4096) unassigned_.pop_front();
}

void PipelineLatency::on_frame(std::int64_t exposure_mid_ns, std::int64_t exposure_end_ns, std::int64_t arrival_ns) {
  expire(arrival_ns);
  if (!have_offset_) return;
  Pending& p = entry(exposure_mid_ns, arrival_ns);
  if (p.frame_seen) return;  // a repeated frame: the first arrival counts
  p.frame_seen = true;
  p.exposure_end_ns = exposure_end_ns;
  const std::int64_t end = exposure_end_ns + p.offset_ns;
  add(kExposureToFrame, arrival_ns - (exposure_mid_ns + p.offset_ns));
  add(kExposureEndToFrame, arrival_ns - end);
  // The later stages of this frame that arrived before it.
  if (p.detection_arrival_ns >= 0) add(kExposureEndToDetection, p.detection_arrival_ns - end);
  if (p.puck_state_arrival_ns >= 0) add(kExposureEndToPuckState, p.puck_state_arrival_ns - end);
}

void PipelineLatency::on_detection(std::int64_t exposure_mid_ns, std::int64_t processing_ns, std::int64_t arrival_ns) {
  if (!have_offset_) return;
  Pending& p = entry(exposure_mid_ns, arrival_ns);
  if (p.detection_arrival_ns >= 0) return;
  p.detection_arrival_ns = arrival_ns;
  add(kVisionProcessing, processing_ns);
  if (p.frame_seen) add(kExposureEndToDetection, arrival_ns - (p.exposure_end_ns + p.offset_ns));
  // A stamp far behind the newest world state's: the clock owner restarted (a simulator reset).
  if (newest_world_measurement_ns_ - exposure_mid_ns > match_window_ns_) {
    newest_world_measurement_ns_ = -1;
    unassigned_.clear();
  }
  // (A detection seen here after a world state that already holds it cannot be timed.)
  if (exposure_mid_ns > newest_world_measurement_ns_ && (unassigned_.empty() || unassigned_.back() < exposure_mid_ns))
    unassigned_.push_back(exposure_mid_ns);
}

void PipelineLatency::on_puck_state(std::int64_t measurement_ns, std::int64_t arrival_ns) {
  if (!have_offset_) return;
  Pending& p = entry(measurement_ns, arrival_ns);
  if (p.puck_state_arrival_ns >= 0) return;  // the first puck state built from it counts
  p.puck_state_arrival_ns = arrival_ns;
  add(kExposureToPuckState, arrival_ns - (measurement_ns + p.offset_ns));
  if (p.frame_seen) add(kExposureEndToPuckState, arrival_ns - (p.exposure_end_ns + p.offset_ns));
}

void PipelineLatency::on_world_state(std::int64_t stamp_ns, std::int64_t puck_measurement_ns, std::int64_t arrival_ns) {
  if (!have_offset_) return;
  add(kTickToWorldState, arrival_ns - to_observer(stamp_ns));
  if (puck_measurement_ns < 0) return;
  if (newest_world_measurement_ns_ - puck_measurement_ns > match_window_ns_) unassigned_.clear();  // restarted
  newest_world_measurement_ns_ = puck_measurement_ns;
  // Every detection up to the world state's newest measurement is in it now.
  while (!unassigned_.empty() && unassigned_.front() <= puck_measurement_ns) {
    add(kExposureToWorldState, arrival_ns - to_observer(unassigned_.front()));
    unassigned_.pop_front();
  }
}

void PipelineLatency::clear_samples() {
  for (auto& v : samples_) v.clear();
}

std::string PipelineLatency::format() const {
  std::string out;
  char line[200];
  std::snprintf(line, sizeof line, "%-32s %8s %9s %9s %9s %9s\n", "stage [ms]", "count", "median", "p90", "p99", "max");
  out += line;
  for (std::size_t s = 0; s < kStageCount; ++s) {
    const LatencySummary m = summary(static_cast<Stage>(s));
    std::snprintf(line, sizeof line, "%-32s %8zu %9.3f %9.3f %9.3f %9.3f\n", name(static_cast<Stage>(s)), m.count,
                  m.median_ms, m.p90_ms, m.p99_ms, m.max_ms);
    out += line;
  }
  return out;
}

}  // namespace airhockey::health
