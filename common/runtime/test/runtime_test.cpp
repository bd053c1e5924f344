#include <gtest/gtest.h>

#include <csignal>
#include <cstdio>
#include <cstdlib>

#include <unistd.h>

#include <filesystem>
#include <string>
#include <thread>

#include "runtime/durable_file.hpp"
#include "runtime/realtime.hpp"
#include "runtime/service_options.hpp"
#include "runtime/shutdown.hpp"
#include "runtime/time.hpp"

namespace airhockey::runtime {
namespace {

// A durable write replaces the whole file or nothing: the new text is there after it, no ".tmp"
// is left, a missing file reads as nothing, and a write into a folder that does not exist throws,
// naming the path, with the old file untouched.
TEST(DurableFile, WritesWholeOrNotAtAll) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / ("ah_durable_" + std::to_string(getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string path = (dir / "state.txt").string();
  EXPECT_FALSE(airhockey::runtime::read_file_if_exists(path).has_value());
  airhockey::runtime::write_file_durably(path, "first\n");
  airhockey::runtime::write_file_durably(path, std::string(100000, 'x'));
  const auto text = airhockey::runtime::read_file_if_exists(path);
  ASSERT_TRUE(text.has_value());
  EXPECT_EQ(*text, std::string(100000, 'x'));
  EXPECT_FALSE(fs::exists(path + ".tmp"));
  const std::string nowhere = (dir / "no_such_folder" / "state.txt").string();
  try {
    airhockey::runtime::write_file_durably(nowhere, "y");
    ADD_FAILURE() << "no throw";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(nowhere), std::string::npos) << e.what();
  }
  EXPECT_EQ(*airhockey::runtime::read_file_if_exists(path), std::string(100000, 'x'));
  fs::remove_all(dir);
}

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

// In a thread of its own, so that the test process keeps its scheduling: priority 0 changes
// nothing, 1..99 gives the thread SCHED_FIFO and the threads it creates inherit it (as Fast DDS's
// do in a service); out of range throws. Without CAP_SYS_NICE the refusal says why.
TEST(Realtime, FifoIsSetAndInheritedByNewThreads) {
  EXPECT_THROW(set_realtime_priority(100), std::invalid_argument);
  EXPECT_THROW(set_realtime_priority(-1), std::invalid_argument);
  std::string before, after_zero, refused, mine, child;
  std::thread t([&] {
    before = current_scheduling();
    after_zero = (set_realtime_priority(0), current_scheduling());
    refused = set_realtime_priority(7);
    mine = current_scheduling();
    std::thread inner([&] { child = current_scheduling(); });
    inner.join();
  });
  t.join();
  std::printf("before %s, after priority 0 %s, after priority 7 %s (%s), a thread it created %s\n", before.c_str(),
              after_zero.c_str(), mine.c_str(), refused.empty() ? "granted" : refused.c_str(), child.c_str());
  EXPECT_EQ(after_zero, before);
  if (geteuid() == 0) {
    EXPECT_EQ(refused, "");  // root: granted (the CI machines)
  }
  if (refused.empty()) {
    EXPECT_EQ(mine, "SCHED_FIFO 7");
    EXPECT_EQ(child, "SCHED_FIFO 7");
  } else {
    EXPECT_NE(refused.find("refused"), std::string::npos) << refused;
    EXPECT_EQ(mine, before);
  }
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
