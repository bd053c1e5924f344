// Two real processes on this machine exchange every message type over DDS with the shipped
// QoS profiles: each type arrives intact; 10 000 reliable commands arrive with none lost; a
// late-joining reader gets the latched state; a best-effort 1 kHz stream keeps its rate.
//
// Under load (a 2-core machine shared with a training run) what is exact stays exact and only
// the time allowed grows: a reliable stream must deliver every sample, each accepted by the
// writer, with minutes to do so; a best-effort one must deliver every sample it delivers intact,
// and most of them. The rate test runs with nothing else of the suite beside it (RUN_SERIAL in
// tests/CMakeLists.txt).
#include <gtest/gtest.h>

#include <fstream>
#include <iostream>

#include "dds/participant.hpp"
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

  struct Exchange {
    std::string sub;  // the subscriber's output (its RESULT line)
    std::string pub;  // the publisher's output (its PUBLISHED line)
  };

  /// Runs a subscriber (given --timeout-s `timeout_s`) and then a publisher; waits for both.
  Exchange exchange(const std::string& topic, std::vector<std::string> sub_args, std::vector<std::string> pub_args,
                    double timeout_s, bool require_all = true) {
    sub_args.insert(sub_args.end(), {"--timeout-s", std::to_string(timeout_s)});
    auto sub = peer("sub", topic, sub_args);
    EXPECT_TRUE(sub.wait_for_output("READY", 30s)) << sub.output();
    auto pub = peer("pub", topic, pub_args);
    // Both end on their own: the subscriber at its deadline at the latest, the publisher after
    // its writes and acknowledgments; the margin only covers a process that hangs.
    const auto limit = std::chrono::milliseconds(static_cast<std::int64_t>(timeout_s * 1000)) + 90s;
    const auto pub_exit = pub.process.wait_for(limit);
    const auto sub_exit = sub.process.wait_for(limit);
    Exchange out{sub.output(), pub.output()};
    EXPECT_TRUE(pub_exit && pub_exit->success())
        << topic << " publisher " << (pub_exit ? pub_exit->describe() : "did not finish") << ": " << out.pub;
    EXPECT_TRUE(sub_exit.has_value()) << topic << " subscriber did not finish: " << out.sub;
    if (require_all) {
      EXPECT_TRUE(sub_exit && sub_exit->success()) << topic << " subscriber: " << out.sub;
    }
    // Every write the publisher made was accepted by DDS.
    EXPECT_EQ(testing::line_value(out.pub, "PUBLISHED", "failed"), 0.0) << topic << " publisher: " << out.pub;
    return out;
  }

  std::string dir_;
  std::string domain_;
  int counter_ = 0;
};

TEST_F(DdsExchange, EveryTypeArrivesIntact) {
  dds::for_each_topic([&](const auto& spec) {
    SCOPED_TRACE(spec.name);
    // Reliable classes must deliver all 20, however long the machine takes (60 s allowed).
    // Best effort (sensor_stream) promises no delivery: a 900 KiB camera frame is 15 fragments and
    // a reader descheduled on a loaded 2-core machine misses some (seen: 17 of 20). What this test
    // claims for it is that every sample that arrives is intact and that most arrive: at least
    // half, a bound no load seen here comes near and a broken stream (none, or every other
    // fragment lost) does not meet.
    const bool reliable = spec.qos != dds::QosClass::kSensorStream;
    const auto ex = exchange(spec.name, {"--count", "20"}, {"--count", "20", "--rate-hz", "100"}, reliable ? 60.0 : 5.0,
                             reliable);
    const std::string& out = ex.sub;
    if (reliable) {
      EXPECT_EQ(result_value(out, "valid"), 20.0) << out;
    } else {
      EXPECT_GE(result_value(out, "valid"), 10.0) << out;
    }
    EXPECT_EQ(result_value(out, "received"), result_value(out, "valid")) << out;
    EXPECT_EQ(result_value(out, "invalid"), 0.0) << out;
    EXPECT_EQ(result_value(out, "duplicates"), 0.0) << out;
    std::cout << spec.name << ": " << testing::result_line(out) << std::flush;
  });
}

TEST_F(DdsExchange, ReliableCommandsNoneLostOver10000) {
  // As fast as the writer goes, in windows of 16 samples awaiting the reader's acknowledgment:
  // the command writer keeps the last 32 (configs/dds/profiles.xml: a reader that falls further
  // behind loses the oldest rather than hold the writer back), so within its history every lost
  // datagram is repaired. Every write must be accepted, and every sample must arrive intact,
  // once: 300 s allowed.
  const auto ex = exchange(dds::topics::kAgentAction.name, {"--count", "10000"}, {"--count", "10000", "--ack-every", "16"},
                           300.0);
  const std::string& out = ex.sub;
  std::cout << "reliable command stream: " << testing::result_line(out) << "publisher: " << ex.pub << std::flush;
  EXPECT_EQ(result_value(out, "valid"), 10000.0) << out;
  EXPECT_EQ(result_value(out, "received"), 10000.0) << out;
  EXPECT_EQ(result_value(out, "lost"), 0.0) << out;
  EXPECT_EQ(result_value(out, "duplicates"), 0.0) << out;
  EXPECT_EQ(result_value(out, "invalid"), 0.0) << out;
  EXPECT_EQ(result_value(out, "last_seq"), 10000.0) << out;
  EXPECT_EQ(testing::line_value(ex.pub, "PUBLISHED", "written"), 10000.0) << ex.pub;
  EXPECT_EQ(testing::line_value(ex.pub, "PUBLISHED", "ack_timeouts"), 0.0) << ex.pub;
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
  const auto ex = exchange(dds::topics::kJointState.name, {"--count", "5000"}, {"--count", "5000", "--rate-hz", "1000"},
                           10.0, /*require_all=*/false);
  const std::string& out = ex.sub;
  std::cout << "1 kHz joint state stream: " << testing::result_line(out) << "publisher: " << ex.pub << std::flush;
  // Best effort may drop a few on a loaded 2-core machine, never many; the rate is the sender's
  // (it catches up after being descheduled), measured at the receiver over the whole stream.
  EXPECT_GE(result_value(out, "valid"), 4900.0) << out;
  EXPECT_EQ(result_value(out, "invalid"), 0.0) << out;
  EXPECT_GE(result_value(out, "rate_hz"), 950.0) << out;
  EXPECT_LE(result_value(out, "rate_hz"), 1050.0) << out;
}

// The participant says when the kernel caps the UDP socket buffers its profile asks for
// (Linux caps SO_RCVBUF / SO_SNDBUF at net.core.rmem_max / wmem_max without an error): the
// shipped UDP profile asks 4 MiB, a profile of this test asks 1 GiB, more than any limit here.
TEST(SocketBuffers, AParticipantNamesTheKernelLimitThatCapsItsProfile) {
  const char* source = std::getenv("AIRHOCKEY_SOURCE_DIR");
  ASSERT_NE(source, nullptr);
  auto kernel = [](const char* path) {
    std::ifstream in(path);
    std::uint64_t v = 0;
    in >> v;
    return v;
  };
  const std::uint64_t rmem_max = kernel("/proc/sys/net/core/rmem_max"), wmem_max = kernel("/proc/sys/net/core/wmem_max");
  ASSERT_GT(rmem_max, 0u);
  const std::string dir = testing::make_temp_dir();
  const std::string xml = dir + "/huge.xml";
  std::ofstream(xml) << R"(<?xml version="1.0" encoding="UTF-8" ?>
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles"><profiles>
  <transport_descriptors><transport_descriptor>
    <transport_id>socket_buffers_test_udp</transport_id><type>UDPv4</type>
    <sendBufferSize>1073741824</sendBufferSize><receiveBufferSize>1073741824</receiveBufferSize>
  </transport_descriptor></transport_descriptors>
  <participant profile_name="socket_buffers_test.huge"><rtps>
    <userTransports><transport_id>socket_buffers_test_udp</transport_id></userTransports>
    <useBuiltinTransports>false</useBuiltinTransports>
  </rtps></participant>
</profiles></dds>)";
  const int domain = testing::unique_domain();
  ASSERT_GE(domain, 0);
  {
    dds::ParticipantOptions o;
    o.domain_id = domain;
    o.profiles_file = xml;
    o.participant_profile = "socket_buffers_test.huge";
    o.service_name = "socket_buffers_test";
    dds::Participant huge(o);
    const std::string why = huge.socket_buffer_shortfall();
    std::cout << "1 GiB asked, rmem_max " << rmem_max << ", wmem_max " << wmem_max << ": " << why << "\n";
    EXPECT_NE(why.find("net.core.rmem_max = " + std::to_string(rmem_max)), std::string::npos) << why;
    EXPECT_NE(why.find("net.core.wmem_max = " + std::to_string(wmem_max)), std::string::npos) << why;
    EXPECT_NE(why.find("1073741824"), std::string::npos) << why;
  }
  {
    dds::ParticipantOptions o;
    o.domain_id = domain;
    o.profiles_file = std::string(source) + "/configs/dds/profiles.xml";
    o.participant_profile = "airhockey.participant.udp";
    o.service_name = "socket_buffers_test";
    dds::Participant shipped(o);
    const std::string why = shipped.socket_buffer_shortfall();
    std::cout << "shipped UDP profile: " << (why.empty() ? "its buffers fit the kernel's limits" : why) << "\n";
    // Empty exactly when the kernel allows the 4 MiB the profile asks (deploy/sysctl/).
    EXPECT_EQ(why.empty(), rmem_max >= 4194304u && wmem_max >= 4194304u) << why;
    EXPECT_EQ(why.find("rmem_max") != std::string::npos, rmem_max < 4194304u) << why;
  }
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace airhockey
