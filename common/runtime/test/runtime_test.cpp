#include <gtest/gtest.h>

#include <csignal>
#include <cstdlib>

#include "runtime/service_options.hpp"
#include "runtime/shutdown.hpp"
#include "runtime/time.hpp"

namespace airhockey::runtime {
namespace {

TEST(Time, MonotonicNeverGoesBack) {
  std::int64_t last = monotonic_ns();
  for (int i = 0; i < 10000; ++i) {
    const std::int64_t now = monotonic_ns();
    ASSERT_GE(now, last);
    last = now;
  }
  EXPECT_GT(wall_ns(), s_to_ns(1.6e9));  // after 2020
}

TEST(DomainId, CommandLineBeatsEnvironmentBeatsConfig) {
  ServiceOptions options;
  unsetenv("AIRHOCKEY_DOMAIN_ID");
  EXPECT_EQ(resolve_domain_id(options), 0);
  EXPECT_EQ(resolve_domain_id(options, 17), 17);
  setenv("AIRHOCKEY_DOMAIN_ID", "42", 1);
  EXPECT_EQ(resolve_domain_id(options, 17), 42);
  options.domain_id = 7;
  EXPECT_EQ(resolve_domain_id(options, 17), 7);
  options.domain_id.reset();
  setenv("AIRHOCKEY_DOMAIN_ID", "4x", 1);
  EXPECT_THROW(resolve_domain_id(options), std::invalid_argument);
  setenv("AIRHOCKEY_DOMAIN_ID", "300", 1);
  EXPECT_THROW(resolve_domain_id(options), std::invalid_argument);
  unsetenv("AIRHOCKEY_DOMAIN_ID");
}

TEST(Shutdown, SigtermIsCaughtAndReported) {
  ShutdownSignal shutdown;
  EXPECT_FALSE(shutdown.requested());
  EXPECT_FALSE(shutdown.wait_for(std::chrono::milliseconds(10)));
  kill(getpid(), SIGTERM);
  EXPECT_TRUE(shutdown.wait_for(std::chrono::seconds(5)));
  EXPECT_EQ(shutdown.signal_number(), SIGTERM);
}

}  // namespace
}  // namespace airhockey::runtime
