// Two real processes on this machine exchange every message type over DDS with the shipped
// QoS profiles: each type arrives intact; 10 000 reliable commands arrive with none lost; a
// late-joining reader gets the latched state; a best-effort 1 kHz stream keeps its rate.
#include <gtest/gtest.h>

#include "dds/topics.hpp"
#include "test_env.hpp"

namespace airhockey {
namespace {

using namespace std::chrono_literals;
using testing::bin;
using testing::result_value;

class DdsExchange : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = testing::make_temp_dir();
    domain_ = std::to_string(testing::unique_domain());
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  testing::ProcessLog peer(const std::string& role, const std::string& topic, std::vector<std::string> extra) {
    std::vector<std::string> argv{bin("airhockey-dds-peer"), "--role", role, "--topic", topic, "--domain", domain_};
    argv.insert(argv.end(), extra.begin(), extra.end());
    return testing::start_logged(argv, dir_, role + "_" + std::to_string(counter_++));
  }

  /// Runs a subscriber and then a publisher; returns the subscriber's output.
  std::string exchange(const std::string& topic, std::vector<std::string> sub_args, std::vector<std::string> pub_args,
                       bool require_all = true) {
    auto sub = peer("sub", topic, sub_args);
    EXPECT_TRUE(sub.wait_for_output("READY", 20s)) << sub.output();
    auto pub = peer("pub", topic, pub_args);
    const auto pub_exit = pub.process.wait_for(120s);
    const auto sub_exit = sub.process.wait_for(60s);
    EXPECT_TRUE(pub_exit && pub_exit->success())
        << topic << " publisher " << (pub_exit ? pub_exit->describe() : "did not finish") << ": " << pub.output();
    EXPECT_TRUE(sub_exit.has_value()) << topic << " subscriber did not finish";
    if (require_all) {
      EXPECT_TRUE(sub_exit && sub_exit->success()) << topic << " subscriber: " << sub.output();
    }
    return sub.output();
  }

  std::string dir_;
  std::string domain_;
  int counter_ = 0;
};

TEST_F(DdsExchange, EveryTypeArrivesIntact) {
  dds::for_each_topic([&](const auto& spec) {
    SCOPED_TRACE(spec.name);
    // Reliable classes must deliver all 20. Best effort (sensor_stream) may drop a sample on this
    // loaded 2-core machine (a 900 KiB camera frame is 15 fragments), so it must deliver 18.
    const bool reliable = spec.qos != dds::QosClass::kSensorStream;
    const std::string out = exchange(spec.name, {"--count", "20", "--timeout-s", reliable ? "20" : "5"},
                                     {"--count", "20", "--rate-hz", "100"}, reliable);
    if (reliable) {
      EXPECT_EQ(result_value(out, "valid"), 20.0) << out;
    } else {
      EXPECT_GE(result_value(out, "valid"), 18.0) << out;
    }
    EXPECT_EQ(result_value(out, "invalid"), 0.0) << out;
    EXPECT_EQ(result_value(out, "duplicates"), 0.0) << out;
  });
}

TEST_F(DdsExchange, ReliableCommandsNoneLostOver10000) {
  const std::string out = exchange(dds::topics::kAgentAction.name, {"--count", "10000", "--timeout-s", "90"},
                                   {"--count", "10000"});
  std::cout << "reliable command stream: " << out.substr(out.find("RESULT")) << std::flush;
  EXPECT_EQ(result_value(out, "valid"), 10000.0) << out;
  EXPECT_EQ(result_value(out, "lost"), 0.0) << out;
  EXPECT_EQ(result_value(out, "duplicates"), 0.0) << out;
}

TEST_F(DdsExchange, LateJoiningReaderGetsTheLatchedState) {
  // The publisher writes 5 campaign statuses before any reader exists, then stays.
  auto pub = peer("pub", dds::topics::kCampaignStatus.name, {"--count", "5", "--wait-readers", "0", "--linger-s", "30"});
  ASSERT_TRUE(pub.wait_for_output("PUBLISHED", 20s)) << pub.output();
  auto sub = peer("sub", dds::topics::kCampaignStatus.name, {"--count", "5", "--latest-only", "--timeout-s", "20"});
  const auto sub_exit = sub.process.wait_for(30s);
  ASSERT_TRUE(sub_exit.has_value());
  EXPECT_TRUE(sub_exit->success()) << sub.output();
  EXPECT_EQ(result_value(sub.output(), "received"), 1.0) << "keep-last 1: only the newest is latched";
  EXPECT_EQ(result_value(sub.output(), "last_seq"), 5.0) << sub.output();
  pub.process.stop(5s);
}

TEST_F(DdsExchange, BestEffort1kHzStreamKeepsItsRate) {
  const std::string out = exchange(dds::topics::kJointState.name, {"--count", "5000", "--timeout-s", "10"},
                                   {"--count", "5000", "--rate-hz", "1000"}, /*require_all=*/false);
  std::cout << "1 kHz joint state stream: " << out.substr(out.find("RESULT")) << std::flush;
  // Best effort may drop a few on a loaded 2-core machine, never many; the rate is the sender's.
  EXPECT_GE(result_value(out, "valid"), 4900.0) << out;
  EXPECT_GE(result_value(out, "rate_hz"), 950.0) << out;
  EXPECT_LE(result_value(out, "rate_hz"), 1050.0) << out;
}

}  // namespace
}  // namespace airhockey
