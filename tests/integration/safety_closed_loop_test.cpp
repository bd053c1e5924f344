// The closed loop through DDS: airhockey-simulator (lock-step, nominal profile, no camera),
// airhockey-safety (exact velocity model) and airhockey-test-agent (uniformly random actions),
// coordinated by airhockey-safety-client: 200 episodes of 10 s. Asserts that no constraint value
// measured by the safety service on any joint state passed the stated tolerance, that no fault
// latched, and that every command was finite and within the velocity limits; prints the largest
// constraint value and the episode violation rate (violation: a value above 1e-4).
#include <gtest/gtest.h>

#include <cstdio>

#include "test_env.hpp"

namespace airhockey {
namespace {

using namespace std::chrono_literals;
using testing::bin;
using testing::result_value;

// Uniformly random actions ask for ~3 x the driver's acceleration limit; the mallet can overshoot
// its 4 cm height band by millimetres (docs/safety.md). The tolerance is the fault threshold.
constexpr double kTolerance = 0.02;

TEST(SafetyClosedLoop, RandomActionsThroughDdsStayWithinTolerance) {
  const std::string dir = testing::make_temp_dir();
  const std::string domain = std::to_string(testing::unique_domain());
  const char* src_env = std::getenv("AIRHOCKEY_SOURCE_DIR");
  const std::string src = src_env ? src_env : ".";
  const std::string sim_config = dir + "/simulator.yaml";
  {
    std::ofstream f(sim_config);
    f << "profile: nominal\nconfig_dir: " << src << "/configs/sim\nclock:\n  mode: lock_step\n"
      << "  lock_step_timeout_s: 0.2\n  lock_step_on_timeout: advance\ncamera:\n  enabled: false\n";
  }
  auto sim = testing::start_logged({bin("airhockey-simulator"), "--config", sim_config, "--domain", domain}, dir, "sim");
  auto safety = testing::start_logged(
      {bin("airhockey-safety"), "--config", src + "/configs/safety/safety.yaml", "--domain", domain}, dir, "safety");
  auto agent = testing::start_logged(
      {bin("airhockey-test-agent"), "--config", src + "/configs/safety/test_agent.yaml", "--domain", domain}, dir, "agent");
  ASSERT_TRUE(safety.wait_for_output("READY", 30s)) << safety.output();
  auto client = testing::start_logged({bin("airhockey-safety-client"), "--scenario", "campaign", "--episodes", "200",
                                       "--steps", "500", "--home-every", "0", "--domain", domain},
                                      dir, "client");
  const auto exit = client.process.wait_for(1500s);
  const std::string out = client.output();
  EXPECT_TRUE(exit && exit->success()) << out << "\nsafety:\n" << safety.output() << "\nsim:\n" << sim.output();
  for (auto* p : {&agent, &safety, &sim}) {
    const auto st = p->process.stop(10s);
    EXPECT_TRUE(st.success()) << st.describe() << "\n" << p->output();
  }
  std::printf("%s\n", out.c_str());
  const std::string safety_out = safety.output();
  if (const auto pos = safety_out.find("LATENCY"); pos != std::string::npos)
    std::printf("%s\n", safety_out.substr(pos, safety_out.find('\n', pos) - pos).c_str());
  EXPECT_EQ(result_value(out, "episodes"), 200.0) << out;
  EXPECT_EQ(result_value(out, "nonfinite"), 0.0) << out;
  EXPECT_EQ(result_value(out, "over_limit"), 0.0) << out;
  const double largest = result_value(out, "largest") * (result_value(out, "largest_sign") > 0 ? 1.0 : -1.0);
  EXPECT_LT(largest, kTolerance) << out;
  EXPECT_EQ(safety_out.find("fault latched"), std::string::npos) << safety_out;
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace airhockey
