// The pipeline latency observer on a synthetic timeline with known delays: the clock mapping from
// the joint states, every stage's figures, matching by exposure stamp, world states that hold
// several detections, a clock owner that restarts, and the percentiles.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "health/pipeline_latency.hpp"

namespace airhockey::health {
namespace {

TEST(Summarize, NearestRankPercentiles) {
  std::vector<double> v;
  for (int i = 100; i >= 1; --i) v.push_back(i);
  const LatencySummary s = summarize(v);
  EXPECT_EQ(s.count, 100u);
  EXPECT_EQ(s.median_ms, 50.0);
  EXPECT_EQ(s.p90_ms, 90.0);
  EXPECT_EQ(s.p99_ms, 99.0);
  EXPECT_EQ(s.max_ms, 100.0);
  EXPECT_EQ(summarize({}).count, 0u);
  EXPECT_EQ(summarize({3.0}).median_ms, 3.0);
}

// A simulated run: the owner's clock is the observer's minus 7 s. Joint states every 1 ms arrive
// 40-140 us late; frames every 8.333 ms (4 ms exposure) arrive 0.6 ms after exposure end; the
// detection 0.3 ms after the frame, the puck state 0.2 ms after that; world states on 20 ms ticks
// arrive 0.1 ms after the tick and hold the newest puck state that arrived before the tick.
TEST(PipelineLatency, RecoversEveryStageOfAKnownTimeline) {
  constexpr std::int64_t kOffset = 7'000'000'000;
  constexpr std::int64_t kMs = 1'000'000;
  PipelineLatency lat;
  std::mt19937 rng(3);
  std::uniform_int_distribution<std::int64_t> jitter(40'000, 140'000);

  struct Event {
    std::int64_t arrival;
    int kind;  // 0 joint, 1 frame, 2 detection, 3 puck, 4 world
    std::int64_t stamp, extra;
  };
  std::vector<Event> events;
  const std::int64_t period = 8'333'333, exposure = 4 * kMs;
  std::vector<std::pair<std::int64_t, std::int64_t>> puck_arrivals;  // (owner-time arrival, stamp)
  for (std::int64_t t = 0; t < 5'000 * kMs; t += kMs) events.push_back({t + kOffset + jitter(rng), 0, t, 0});
  for (std::int64_t start = 0; start + exposure < 4'900 * kMs; start += period) {
    const std::int64_t mid = start + exposure / 2, end = start + exposure;
    events.push_back({end + 600'000 + kOffset, 1, mid, end});
    events.push_back({end + 900'000 + kOffset, 2, mid, 50'000});
    events.push_back({end + 1'100'000 + kOffset, 3, mid, 0});
    puck_arrivals.push_back({end + 1'100'000, mid});
  }
  // Expected exposure -> world state per detection.
  std::vector<double> expected_world;
  std::size_t next = 0;
  for (std::int64_t tick = 20 * kMs; tick < 4'900 * kMs; tick += 20 * kMs) {
    std::int64_t newest = -1;
    while (next < puck_arrivals.size() && puck_arrivals[next].first < tick) {
      newest = puck_arrivals[next].second;
      expected_world.push_back(static_cast<double>(tick + 100'000 - puck_arrivals[next].second) * 1e-6);
      ++next;
    }
    // The world state's measurement is the newest before the tick (or the previous one).
    std::int64_t m = newest;
    if (m < 0 && next > 0) m = puck_arrivals[next - 1].second;
    events.push_back({tick + 100'000 + kOffset, 4, tick, m});
  }
  std::stable_sort(events.begin(), events.end(), [](const Event& a, const Event& b) { return a.arrival < b.arrival; });
  for (const auto& e : events) {
    switch (e.kind) {
      case 0: lat.on_joint_state(e.stamp, e.arrival); break;
      case 1: lat.on_frame(e.stamp, e.extra, e.arrival); break;
      case 2: lat.on_detection(e.stamp, e.extra, e.arrival); break;
      case 3: lat.on_puck_state(e.stamp, e.arrival); break;
      case 4: lat.on_world_state(e.stamp, e.extra, e.arrival); break;
    }
  }
  ASSERT_TRUE(lat.clock_mapped());
  // The offset is short by the smallest joint-state delay (40-45 us here).
  EXPECT_NEAR(static_cast<double>(lat.offset_ns() - kOffset), 40'000.0, 5'000.0);
  const double d = 0.04;  // ms the "from exposure" figures are short by
  const auto med = [&](PipelineLatency::Stage s) { return lat.summary(s).median_ms; };
  EXPECT_NEAR(med(PipelineLatency::kExposureToFrame), 2.6 - d, 0.01);
  EXPECT_NEAR(med(PipelineLatency::kExposureEndToFrame), 0.6 - d, 0.01);
  EXPECT_NEAR(med(PipelineLatency::kExposureEndToDetection), 0.9 - d, 0.01);
  EXPECT_NEAR(med(PipelineLatency::kVisionProcessing), 0.05, 1e-9);
  EXPECT_NEAR(med(PipelineLatency::kExposureEndToPuckState), 1.1 - d, 0.01);
  EXPECT_NEAR(med(PipelineLatency::kExposureToPuckState), 3.1 - d, 0.01);
  EXPECT_NEAR(med(PipelineLatency::kTickToWorldState), 0.1 - d, 0.01);
  const std::size_t frames = puck_arrivals.size();
  EXPECT_EQ(lat.summary(PipelineLatency::kExposureToFrame).count, frames);
  EXPECT_EQ(lat.summary(PipelineLatency::kExposureToPuckState).count, frames);
  // Exposure -> world state: each detection timed at the first world state holding it.
  const LatencySummary w = lat.summary(PipelineLatency::kExposureToWorldState);
  ASSERT_EQ(w.count, expected_world.size());
  const LatencySummary e = summarize(expected_world);
  EXPECT_NEAR(w.median_ms, e.median_ms - d, 0.01);
  EXPECT_NEAR(w.max_ms, e.max_ms - d, 0.01);
  EXPECT_GT(w.max_ms, 20.0) << "some detections wait almost a whole control period";
  std::printf("%s", lat.format().c_str());
}

TEST(PipelineLatency, UnmatchedEntriesExpireAndARestartedClockStartsOver) {
  PipelineLatency lat(100'000'000);
  lat.on_joint_state(0, 1000);
  // A detection whose frame was never seen: the mid-exposure stages only.
  lat.on_detection(500'000'000, 10, 6'000'000);
  lat.on_puck_state(500'000'000, 6'500'000);
  EXPECT_EQ(lat.summary(PipelineLatency::kExposureEndToDetection).count, 0u);
  EXPECT_EQ(lat.summary(PipelineLatency::kExposureToPuckState).count, 1u);
  EXPECT_EQ(lat.summary(PipelineLatency::kExposureEndToPuckState).count, 0u);
  // A second puck state from the same detection is not timed again.
  lat.on_puck_state(500'000'000, 7'000'000);
  EXPECT_EQ(lat.summary(PipelineLatency::kExposureToPuckState).count, 1u);
  // The world state holding it.
  lat.on_world_state(520'000'000, 500'000'000, 20'100'000);
  EXPECT_EQ(lat.summary(PipelineLatency::kExposureToWorldState).count, 1u);
  // The owner restarts its clock (stamps from near zero again, more than the window back): matching
  // goes on.
  lat.on_detection(1'000'000, 10, 30'000'000);
  lat.on_world_state(2'000'000, 1'000'000, 31'000'000);
  EXPECT_EQ(lat.summary(PipelineLatency::kExposureToWorldState).count, 2u);
  // A frame left without partners expires after the window.
  lat.on_frame(40'000'000, 42'000'000, 43'000'000);
  lat.on_frame(900'000'000, 902'000'000, 903'000'000);
  lat.on_detection(40'000'000, 10, 904'000'000);
  EXPECT_EQ(lat.summary(PipelineLatency::kExposureEndToDetection).count, 0u) << "expired";
  lat.clear_samples();
  EXPECT_EQ(lat.summary(PipelineLatency::kExposureToFrame).count, 0u);
}

// This process receives every topic on its own: the puck state may come before the detection and
// the frame it was built from. Each stage is still timed from the owner's stamps.
TEST(PipelineLatency, StagesAreTimedWhateverOrderTheyArriveIn) {
  PipelineLatency lat;
  lat.on_joint_state(0, 10'000'000);  // offset 10 ms
  const std::int64_t mid = 2'000'000, end = 4'000'000;
  lat.on_puck_state(mid, 15'500'000);
  lat.on_detection(mid, 200'000, 15'200'000);
  lat.on_frame(mid, end, 15'800'000);
  EXPECT_DOUBLE_EQ(lat.summary(PipelineLatency::kExposureToPuckState).median_ms, 3.5);
  EXPECT_DOUBLE_EQ(lat.summary(PipelineLatency::kExposureEndToPuckState).median_ms, 1.5);
  EXPECT_DOUBLE_EQ(lat.summary(PipelineLatency::kExposureEndToDetection).median_ms, 1.2);
  EXPECT_DOUBLE_EQ(lat.summary(PipelineLatency::kExposureEndToFrame).median_ms, 1.8);
  EXPECT_DOUBLE_EQ(lat.summary(PipelineLatency::kVisionProcessing).median_ms, 0.2);
}

}  // namespace
}  // namespace airhockey::health
