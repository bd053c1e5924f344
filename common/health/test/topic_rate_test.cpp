#include "health/topic_rate.hpp"

#include <gtest/gtest.h>

namespace airhockey::health {
namespace {

TEST(TopicRate, SteadyStreamHasItsRateAndNoJitter) {
  TopicRate r;
  for (int k = 0; k < 1001; ++k) r.on_sample(5'000'000'000 + k * 1'000'000LL, k * 1'000'000LL, "sim", static_cast<std::uint64_t>(k + 1));
  const auto f = r.figures();
  EXPECT_EQ(f.samples, 1001u);
  EXPECT_NEAR(f.window_s, 1.0, 1e-12);
  EXPECT_NEAR(f.rate_hz, 1000.0, 1e-9);
  EXPECT_NEAR(f.stamp_rate_hz, 1000.0, 1e-9);
  EXPECT_EQ(f.lost, 0u);
  EXPECT_EQ(f.writers, 1u);
  EXPECT_NEAR(f.mean_interval_ms, 1.0, 1e-9);
  EXPECT_NEAR(f.jitter_ms, 0.0, 1e-6);
  EXPECT_NEAR(f.max_interval_ms, 1.0, 1e-9);
}

TEST(TopicRate, LostSamplesAndTheLongestGapAreCounted) {
  TopicRate r;
  std::int64_t t = 0;
  for (std::uint64_t seq = 1; seq <= 100; ++seq) {
    if (seq >= 50 && seq < 60) continue;  // 10 lost
    t = static_cast<std::int64_t>(seq) * 10'000'000;
    r.on_sample(t, t, "a", seq);
  }
  const auto f = r.figures();
  EXPECT_EQ(f.samples, 90u);
  EXPECT_EQ(f.lost, 10u);
  EXPECT_NEAR(f.max_interval_ms, 110.0, 1e-9);  // 49 -> 60
  EXPECT_NEAR(f.min_interval_ms, 10.0, 1e-9);
  EXPECT_GT(f.jitter_ms, 1.0);
}

TEST(TopicRate, WritersAreCountedApartAndReorderingIsSeen) {
  TopicRate r;
  for (std::uint64_t k = 1; k <= 10; ++k) {
    r.on_sample(static_cast<std::int64_t>(k) * 1000, static_cast<std::int64_t>(k) * 1000, "a", k);
    r.on_sample(static_cast<std::int64_t>(k) * 1000 + 1, static_cast<std::int64_t>(k) * 1000, "b", k + 100);
  }
  r.on_sample(20000, 20000, "a", 3);  // older than a's newest
  const auto f = r.figures();
  EXPECT_EQ(f.writers, 2u);
  EXPECT_EQ(f.lost, 0u);
  EXPECT_EQ(f.out_of_order, 1u);
  EXPECT_EQ(f.samples, 21u);
}

TEST(TopicRate, TooFewSamplesGiveNoRate) {
  TopicRate r;
  EXPECT_EQ(r.figures().samples, 0u);
  EXPECT_EQ(r.figures().rate_hz, 0.0);
  r.on_sample(1, 1, "a", 1);
  EXPECT_EQ(r.figures().samples, 1u);
  EXPECT_EQ(r.figures().rate_hz, 0.0);
  EXPECT_EQ(r.figures().jitter_ms, 0.0);
}

}  // namespace
}  // namespace airhockey::health
