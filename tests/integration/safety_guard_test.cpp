// The safety service's guards over DDS: a real airhockey-safety process, and a client process
// (airhockey-safety-client) that plays robot, learner and coordinator and feeds it the bad or
// missing input of one guard. Each test asserts the documented fallback was published, the guard
// counted the event, and every command the client received was finite and within the iiwa's
// velocity limits. The service prints its action-to-command latency when stopped.
#include <gtest/gtest.h>

#include <csignal>
#include <cstdio>

#include "test_env.hpp"

namespace airhockey {
namespace {

using namespace std::chrono_literals;
using testing::bin;
using testing::result_value;

class SafetyGuards : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = testing::make_temp_dir();
    domain_ = std::to_string(testing::unique_domain());
    const char* src = std::getenv("AIRHOCKEY_SOURCE_DIR");
    source_ = src ? src : ".";
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  /// Starts the service with `config`, runs the client's scenario, stops the service; returns
  /// the client's output.
  std::string run(const std::string& scenario, std::string config = "") {
    if (config.empty()) config = source_ + "/configs/safety/safety.yaml";
    auto service = testing::start_logged({bin("airhockey-safety"), "--config", config, "--domain", domain_}, dir_, "safety");
    EXPECT_TRUE(service.wait_for_output("READY", 20s)) << service.output();
    auto client = testing::start_logged({bin("airhockey-safety-client"), "--scenario", scenario, "--domain", domain_}, dir_,
                                        "client_" + scenario);
    const auto client_exit = client.process.wait_for(120s);
    EXPECT_TRUE(client_exit && client_exit->success())
        << (client_exit ? client_exit->describe() : "did not finish") << "\n" << client.output() << "\nservice:\n" << service.output();
    const auto service_exit = service.process.stop(10s);
    EXPECT_TRUE(service_exit.success()) << service_exit.describe() << "\n" << service.output();
    const std::string out = service.output();
    EXPECT_NE(out.find("LATENCY"), std::string::npos) << out;
    const std::string result = client.output();
    std::printf("%s: %s", scenario.c_str(), testing::result_line(result).c_str());
    // Whatever the scenario: commands came, every one finite and within the limits.
    EXPECT_GT(result_value(result, "commands"), 10.0) << result;
    EXPECT_EQ(result_value(result, "nonfinite"), 0.0) << result;
    EXPECT_EQ(result_value(result, "over_limit"), 0.0) << result;
    EXPECT_LE(result_value(result, "max_ratio"), 1.0) << result;
    return result;
  }

  std::string dir_, domain_, source_;
};

TEST_F(SafetyGuards, NormalEpisodeMapsEveryAction) {
  const auto r = run("normal");
  EXPECT_GE(result_value(r, "fb_none"), 55.0) << r;
  EXPECT_EQ(result_value(r, "fb_zero"), 0.0) << r;
  for (const char* g : {"late", "malformed", "unknown", "order", "stale", "bad_js", "violation", "rank"})
    EXPECT_EQ(result_value(r, g), 0.0) << g << " " << r;
}

TEST_F(SafetyGuards, LateActionGetsZeroTangent) {
  const auto r = run("late");
  EXPECT_GE(result_value(r, "late"), 12.0) << r;  // 300 ms without actions: one per period after 30 ms
  EXPECT_GE(result_value(r, "fb_zero"), 12.0) << r;
}

TEST_F(SafetyGuards, MalformedActionGetsZeroTangent) {
  const auto r = run("malformed");  // wrong size, NaN, out of range, empty
  EXPECT_EQ(result_value(r, "malformed"), 4.0) << r;
  EXPECT_GE(result_value(r, "fb_zero"), 4.0) << r;
}

TEST_F(SafetyGuards, UnknownEpisodeIsIgnored) {
  const auto r = run("unknown_episode");
  EXPECT_EQ(result_value(r, "unknown"), 5.0) << r;
  // The real episode's actions kept flowing: none late, or one where the VM stalled the loop past
  // the 30 ms action timeout (seen in the 2026-12-19 fresh-clone run: round trip p99 16 ms, one
  // late); the unknown episode's five did not count as the real one's.
  EXPECT_LE(result_value(r, "late"), 1.0) << r;
  EXPECT_GE(result_value(r, "fb_none"), 55.0) << r;
}

TEST_F(SafetyGuards, OutOfOrderIsIgnored) {
  const auto r = run("out_of_order");
  EXPECT_EQ(result_value(r, "order"), 10.0) << r;
  EXPECT_GE(result_value(r, "fb_none"), 55.0) << r;
}

TEST_F(SafetyGuards, StaleJointStateHolds) {
  const auto r = run("stale_joint_state");
  EXPECT_GE(result_value(r, "stale"), 10.0) << r;
  EXPECT_GE(result_value(r, "fb_hold"), 10.0) << r;
  // The actions kept coming; when the joint states resume 400 ms later the first one or two
  // periods may count as late, depending on how the resumed states and the pending action
  // interleave (seen: 2 with the suite running in parallel on 2 cores).
  EXPECT_LE(result_value(r, "late"), 2.0) << r;
}

TEST_F(SafetyGuards, MalformedJointStatesAreCounted) {
  const auto r = run("malformed_joint_state");
  EXPECT_GE(result_value(r, "bad_js"), 30.0) << r;  // 40 sent on a best-effort stream
  EXPECT_LE(result_value(r, "bad_js"), 40.0) << r;
}

TEST_F(SafetyGuards, ConstraintViolationContractsThenFaultStopsUntilCleared) {
  // The client's robot takes each command at once (it integrates the velocity from the next joint
  // state on): the service is told so. With its default assumption until identified, one period
  // late, it contracts from where the arm would be a period on, 0.8 of the rate, and the 5 mm
  // violation is not back within 0.1 mm by the time the test raises it to 4 cm.
  const std::string config = dir_ + "/instant.yaml";
  {
    std::ofstream f(config);
    f << "nominal_model:\n  constraints_file: " << source_ << "/configs/atacom/airhockey_constraints.yaml\n"
      << "command_timing:\n  identify: false\n  latency_s: 0.0\n";
  }
  const auto r = run("constraint_violation", config);
  EXPECT_GE(result_value(r, "violation"), 2.0) << r;
  EXPECT_GE(result_value(r, "fb_zero"), 5.0) << r;   // 5 mm above the band: contraction only
  EXPECT_EQ(result_value(r, "fault_seen"), 1.0) << r;  // 4 cm above it: fault latched
  EXPECT_GE(result_value(r, "fb_stop"), 5.0) << r;
  EXPECT_EQ(result_value(r, "final_mode"), 0.0) << r;  // cleared, a new episode ran and stopped: idle
}

TEST_F(SafetyGuards, RankDeficientJacobianGetsZeroTangent) {
  // A rank threshold that declares the home pose's J_u rank-deficient (see docs/safety.md).
  const std::string config = dir_ + "/rank.yaml";
  {
    std::ofstream f(config);
    f << "nominal_model:\n  constraints_file: " << source_ << "/configs/atacom/airhockey_constraints.yaml\n"
      << "  rank_threshold: 0.9\n";
  }
  const auto r = run("normal", config);
  EXPECT_GE(result_value(r, "rank"), 50.0) << r;
  EXPECT_GE(result_value(r, "fb_zero"), 50.0) << r;
}

}  // namespace
}  // namespace airhockey
