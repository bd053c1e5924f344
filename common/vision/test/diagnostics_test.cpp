// Vision diagnostics: rates over the window, dropped frames from sequence gaps and from stamp
// gaps, out-of-order frames, processing percentiles.
#include <gtest/gtest.h>

#include "vision/diagnostics.hpp"

namespace airhockey::vision {
namespace {

TEST(Diagnostics, RatesDropsAndPercentiles) {
  Diagnostics d(1000, 120.0);
  const std::int64_t period = 8'333'333;
  std::uint64_t seq = 1;
  for (int k = 0; k < 240; ++k, ++seq) {
    if (k == 100) seq += 3;  // three frames lost
    // Every 10th frame without a detection; processing 1..100 us.
    ASSERT_TRUE(d.on_frame(static_cast<std::int64_t>(seq) * period, seq, k % 10 != 0, k % 50 == 0,
                           1000 * (1 + k % 100)));
  }
  EXPECT_FALSE(d.on_frame(5 * period, 5, true, false, 1000)) << "an old frame is refused";
  const auto s = d.snapshot();
  std::printf("%s\n", s.summary().c_str());
  EXPECT_EQ(s.frames, 240u);
  EXPECT_EQ(s.dropped, 3u);
  EXPECT_EQ(s.out_of_order, 1u);
  EXPECT_EQ(s.detections, 216u);
  EXPECT_EQ(s.full_frame_searches, 5u);
  EXPECT_NEAR(s.detection_rate, 0.9, 1e-9);
  EXPECT_NEAR(s.frame_rate_hz, 120.0 * 239.0 / 242.0, 0.01);
  EXPECT_NEAR(s.processing_p50_ms, 0.041, 0.002);  // 1..40 us three times, 41..100 twice
  EXPECT_NEAR(s.processing_p99_ms, 0.099, 0.002);
  EXPECT_NEAR(s.processing_max_ms, 0.100, 1e-9);
}

TEST(Diagnostics, StampGapsCountWhenThereAreNoSequenceNumbers) {
  Diagnostics d(100, 100.0);
  d.on_frame(10'000'000, 0, true, false, 1);
  d.on_frame(20'000'000, 0, true, false, 1);
  d.on_frame(50'000'000, 0, true, false, 1);  // 2 missing
  d.on_frame(64'000'000, 0, true, false, 1);  // 1.4 periods: jitter, not a drop
  EXPECT_EQ(d.snapshot().dropped, 2u);
  d.reset();
  EXPECT_EQ(d.snapshot().frames, 0u);
}

}  // namespace
}  // namespace airhockey::vision
