// The generic checks reject malformed samples of every type and accept good ones.
#include <gtest/gtest.h>

#include <limits>

#include "dds/topics.hpp"
#include "dds/validation.hpp"
#include "sample_messages.hpp"

namespace airhockey::dds {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

TEST(Validation, EverySampleMessageIsValid) {
  for_each_topic([](const auto& spec) {
    using Msg = typename std::decay_t<decltype(spec)>::Message;
    std::string why;
    EXPECT_TRUE(validate(testing::make_sample<Msg>(1), why)) << spec.name << ": " << why;
  });
}

TEST(Validation, HeaderChecksApplyToEveryType) {
  for_each_topic([](const auto& spec) {
    using Msg = typename std::decay_t<decltype(spec)>::Message;
    std::string why;
    Msg no_source = testing::make_sample<Msg>(1);
    no_source.header().source("");
    EXPECT_FALSE(validate(no_source, why)) << spec.name;
    Msg negative = testing::make_sample<Msg>(1);
    negative.header().stamp_ns(-5);
    EXPECT_FALSE(validate(negative, why)) << spec.name;
    Msg zero_seq = testing::make_sample<Msg>(1);
    zero_seq.header().seq(0);
    EXPECT_FALSE(validate(zero_seq, why)) << spec.name;
  });
}

TEST(Validation, NonFiniteNumbersAreRejected) {
  std::string why;
  auto js = testing::make_sample<msgs::JointState>(1);
  js.velocity_rad_s()[3] = kNaN;
  EXPECT_FALSE(validate(js, why));
  EXPECT_NE(why.find("velocity_rad_s"), std::string::npos) << why;

  auto cmd = testing::make_sample<msgs::JointVelocityCommand>(1);
  cmd.velocity_rad_s()[6] = kInf;
  EXPECT_FALSE(validate(cmd, why));

  auto action = testing::make_sample<msgs::AgentAction>(1);
  action.action()[2] = -kInf;
  EXPECT_FALSE(validate(action, why));

  auto ws = testing::make_sample<msgs::WorldState>(1);
  ws.observation()[32] = kNaN;
  EXPECT_FALSE(validate(ws, why));

  auto gt = testing::make_sample<msgs::GroundTruth>(1);
  gt.mallet_position_m().y(kNaN);
  EXPECT_FALSE(validate(gt, why));

  auto ps = testing::make_sample<msgs::PuckState>(1);
  ps.puck().vx_m_s(kInf);
  EXPECT_FALSE(validate(ps, why));

  auto det = testing::make_sample<msgs::PuckDetection>(1);
  det.x_m(kNaN);
  EXPECT_FALSE(validate(det, why));
  det.detected(false);  // a non-detection carries no position
  EXPECT_TRUE(validate(det, why)) << why;
}

TEST(Validation, SizesAndRangesAreChecked) {
  std::string why;
  auto frame = testing::make_sample<msgs::CameraFrame>(1);
  frame.data().pop_back();
  EXPECT_FALSE(validate(frame, why));
  EXPECT_NE(why.find("data size"), std::string::npos) << why;
  frame = testing::make_sample<msgs::CameraFrame>(1);
  frame.encoding("rgb16");
  EXPECT_FALSE(validate(frame, why));
  frame = testing::make_sample<msgs::CameraFrame>(1);
  frame.step_bytes(100);
  EXPECT_FALSE(validate(frame, why));

  auto action = testing::make_sample<msgs::AgentAction>(1);
  action.action().clear();
  EXPECT_FALSE(validate(action, why));

  auto cmd = testing::make_sample<msgs::JointVelocityCommand>(1);
  cmd.period_s(0.0);
  EXPECT_FALSE(validate(cmd, why));

  auto det = testing::make_sample<msgs::PuckDetection>(1);
  det.confidence(1.5);
  EXPECT_FALSE(validate(det, why));

  auto reset = testing::make_sample<msgs::ResetRequest>(1);
  reset.tolerance_m(-1.0);
  EXPECT_FALSE(validate(reset, why));

  auto campaign = testing::make_sample<msgs::CampaignStatus>(1);
  campaign.episodes_done(campaign.episodes_total() + 1);
  EXPECT_FALSE(validate(campaign, why));

  // The safety status's command timing: finite, and within [0, 1) s.
  auto timing = testing::make_sample<msgs::SafetyStatus>(1);
  EXPECT_TRUE(validate(timing, why)) << why;
  timing.command_latency_s(-0.001);
  EXPECT_FALSE(validate(timing, why));
  EXPECT_NE(why.find("command_latency_s"), std::string::npos) << why;
  timing = testing::make_sample<msgs::SafetyStatus>(1);
  timing.tracking_lag_s(std::numeric_limits<double>::quiet_NaN());
  EXPECT_FALSE(validate(timing, why));
  EXPECT_NE(why.find("tracking_lag_s"), std::string::npos) << why;
  timing = testing::make_sample<msgs::SafetyStatus>(1);
  timing.timing_contrast(std::numeric_limits<double>::infinity());
  EXPECT_FALSE(validate(timing, why));
}

TEST(Validation, UnknownEnumValuesAreRejected) {
  std::string why;
  auto status = testing::make_sample<msgs::SafetyStatus>(1);
  status.mode(static_cast<msgs::SafetyMode>(17));
  EXPECT_FALSE(validate(status, why));
  EXPECT_NE(why.find("mode"), std::string::npos) << why;
  auto control = testing::make_sample<msgs::EpisodeControl>(1);
  control.command(static_cast<msgs::EpisodeCommand>(99));
  EXPECT_FALSE(validate(control, why));
  auto hb = testing::make_sample<msgs::Heartbeat>(1);
  hb.state(static_cast<msgs::ServiceState>(5));
  EXPECT_FALSE(validate(hb, why));
  auto pa10 = testing::make_sample<msgs::Pa10Command>(1);
  pa10.kind(static_cast<msgs::Pa10CommandKind>(3));
  EXPECT_FALSE(validate(pa10, why));
}

}  // namespace
}  // namespace airhockey::dds
