// StreamWatchdog: a stream that stops while its writer goes on writing is found within
// stall_after_s and recovered (kRecover, again every retry_after_s while it lasts); a writer that
// stops, dies, or has just resumed is no stall; over many random streams the verdicts are
// exactly those of the rule, and every stall is found within one check period.
#include <gtest/gtest.h>

#include <cstdio>
#include <random>

#include "health/stream_watchdog.hpp"

namespace airhockey::health {
namespace {

constexpr std::int64_t kMs = 1'000'000;
using V = StreamWatchdog::Verdict;

TEST(StreamWatchdog, AStallIsFoundAfterStallAfterAndRecoveredEveryRetry) {
  StreamWatchdog w;  // 1 s, retry 2 s, 5 samples ahead
  // 50 Hz delivered for 2 s, then nothing while the writer writes on.
  std::int64_t last = -1;
  for (std::int64_t t = 0; t <= 2000 * kMs; t += 20 * kMs) {
    last = t;
    EXPECT_EQ(w.check(t, last, 1, 0), V::kOk);
  }
  int recover = 0;
  std::int64_t first_recover = -1;
  for (std::int64_t t = 2100 * kMs; t <= 7000 * kMs; t += 100 * kMs) {
    const std::int64_t ahead = (t - last) / (20 * kMs);
    const V v = w.check(t, last, 1, ahead);
    if (v == V::kRecover) {
      ++recover;
      if (first_recover < 0) first_recover = t;
    }
    EXPECT_EQ(w.stalled(), t - last >= 1000 * kMs) << t;
  }
  EXPECT_EQ(first_recover, last + 1000 * kMs);
  EXPECT_EQ(recover, 3) << "at 1 s, 3 s and 5 s of the stall";
  EXPECT_EQ(w.stalls(), 1u);
  EXPECT_EQ(w.recoveries(), 3u);
  // A sample: the stall is over, recovered.
  EXPECT_EQ(w.check(7100 * kMs, 7050 * kMs, 1, 0), V::kOk);
  EXPECT_FALSE(w.stalled());
  EXPECT_EQ(w.recovered(), 1u);
  EXPECT_NEAR(w.longest_stall_s(), 5.05, 1e-9);
}

TEST(StreamWatchdog, AWriterThatStopsDiesOrHasJustResumedIsNoStall) {
  StreamWatchdog w;
  EXPECT_EQ(w.check(0, 0, 1, 0), V::kOk);
  // The writer stopped writing after its last sample: never ahead.
  for (std::int64_t t = 100 * kMs; t <= 10000 * kMs; t += 100 * kMs) EXPECT_EQ(w.check(t, 0, 1, 0), V::kOk);
  // It resumes; its heartbeat says 3 more before they arrive: not a stall (fewer than 5 ahead).
  EXPECT_EQ(w.check(10100 * kMs, 0, 1, 3), V::kOk);
  // No matched writer (died, its lease over): no stall, however far its last heartbeat was ahead.
  EXPECT_EQ(w.check(10200 * kMs, 0, 0, 100), V::kOk);
  // No heartbeat from any writer: unknown, no stall.
  EXPECT_EQ(w.check(10300 * kMs, 0, 1, -1), V::kOk);
  EXPECT_EQ(w.stalls(), 0u);
  // The same writer far ahead with a matched reader: a stall at once (quiet for 10 s).
  EXPECT_EQ(w.check(10400 * kMs, 0, 1, 100), V::kRecover);
  // Its writer gone during the stall: over, not recovered.
  EXPECT_EQ(w.check(10500 * kMs, 0, 0, 100), V::kOk);
  EXPECT_FALSE(w.stalled());
  EXPECT_EQ(w.recovered(), 0u);
}

TEST(StreamWatchdog, BeforeTheFirstSampleQuietCountsFromTheFirstCheck) {
  StreamWatchdog w;
  EXPECT_EQ(w.check(5000 * kMs, -1, 1, 50), V::kOk);
  EXPECT_EQ(w.check(5900 * kMs, -1, 1, 95), V::kOk);
  EXPECT_EQ(w.check(6000 * kMs, -1, 1, 100), V::kRecover) << "a writer whose samples never came";
}

TEST(StreamWatchdog, BadConfigIsRefused) {
  EXPECT_THROW(StreamWatchdog(StreamWatchdogConfig{0.0, 2.0, 5}), std::invalid_argument);
  EXPECT_THROW(StreamWatchdog(StreamWatchdogConfig{1.0, -1.0, 5}), std::invalid_argument);
  EXPECT_THROW(StreamWatchdog(StreamWatchdogConfig{1.0, 2.0, 0}), std::invalid_argument);
}

// Random streams: deliveries with random gaps, the writer writing or not, writers matched or
// not. The verdict of each check is the rule's, computed here independently, and every stall
// (writer ahead, matched, quiet >= 1 s) is reported at the first check at or after 1 s of quiet.
TEST(StreamWatchdog, RandomStreamsGiveTheRulesVerdicts) {
  std::mt19937_64 rng(42);
  std::uint64_t checks = 0, stalls = 0, recovers = 0;
  for (int run = 0; run < 2000; ++run) {
    StreamWatchdogConfig cfg;
    cfg.stall_after_s = std::uniform_real_distribution<double>(0.2, 2.0)(rng);
    cfg.retry_after_s = std::uniform_real_distribution<double>(0.2, 3.0)(rng);
    cfg.min_samples_ahead = std::uniform_int_distribution<int>(1, 10)(rng);
    StreamWatchdog w(cfg);
    const auto stall_ns = static_cast<std::int64_t>(cfg.stall_after_s * 1e9);
    const auto retry_ns = static_cast<std::int64_t>(cfg.retry_after_s * 1e9);
    std::int64_t last = -1, seen = -1, quiet_since = -1, last_recover = 0;
    bool stalled = false;
    std::int64_t ahead = 0;
    std::size_t matched = 1;
    std::uniform_int_distribution<int> coin(0, 99);
    for (std::int64_t t = 0; t < 20000 * kMs; t += 100 * kMs) {
      // The world: a sample this period (often, or rarely in a "stall" phase), the writer's lead.
      const bool phase_stall = (t / (3000 * kMs)) % 2 == 1 && run % 3 != 0;
      if (!phase_stall && coin(rng) < 90) {
        last = t - std::uniform_int_distribution<std::int64_t>(0, 99)(rng) * kMs;
        ahead = coin(rng) < 50 ? 0 : 1;
      } else {
        ahead += coin(rng) < 70 ? 5 : 0;
      }
      if (coin(rng) < 3) matched = matched ? 0 : 1;
      const std::int64_t reported = coin(rng) < 2 ? -1 : ahead;
      // The rule.
      if (last >= 0 && last != seen) {
        stalled = false;
        seen = last;
        quiet_since = last;
      } else if (quiet_since < 0) {
        quiet_since = t;
      }
      V expect = V::kOk;
      const bool past = reported >= cfg.min_samples_ahead;
      if (matched == 0 || !past || t - quiet_since < stall_ns) {
        if (matched == 0 || !past) stalled = false;
      } else if (!stalled) {
        stalled = true;
        last_recover = t;
        expect = V::kRecover;
        ++stalls;
      } else if (t - last_recover >= retry_ns) {
        last_recover = t;
        expect = V::kRecover;
      } else {
        expect = V::kStalled;
      }
      const V got = w.check(t, last, matched, reported);
      ASSERT_EQ(got, expect) << "run " << run << " t " << t;
      ASSERT_EQ(w.stalled(), stalled) << "run " << run << " t " << t;
      ++checks;
      recovers += got == V::kRecover ? 1 : 0;
    }
  }
  EXPECT_GT(stalls, 500u);
  std::printf("2000 random streams, %llu checks: %llu stalls found at the rule's check, %llu recoveries\n",
              static_cast<unsigned long long>(checks), static_cast<unsigned long long>(stalls),
              static_cast<unsigned long long>(recovers));
}

}  // namespace
}  // namespace airhockey::health
