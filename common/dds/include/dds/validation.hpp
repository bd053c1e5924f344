#pragma once
// Checks applied to every sample a Reader receives, before anyone uses it: header present
// (stamp >= 0, source set), every floating-point field finite, enums in range, sizes
// consistent (camera data matches width x height, bounded sequences). A service may pass a
// stricter validator for its own ranges.
#include <functional>
#include <string>

#include "dds/message_types.hpp"

namespace airhockey::dds {

/// Returns true if the sample is usable; otherwise false with the reason in `why`.
template <typename Msg>
using Validator = std::function<bool(const Msg&, std::string& why)>;

bool validate(const msgs::JointState& m, std::string& why);
bool validate(const msgs::JointVelocityCommand& m, std::string& why);
bool validate(const msgs::GroundTruth& m, std::string& why);
bool validate(const msgs::CameraFrame& m, std::string& why);
bool validate(const msgs::PuckDetection& m, std::string& why);
bool validate(const msgs::PuckState& m, std::string& why);
bool validate(const msgs::WorldState& m, std::string& why);
bool validate(const msgs::AgentAction& m, std::string& why);
bool validate(const msgs::SafetyStatus& m, std::string& why);
bool validate(const msgs::EpisodeControl& m, std::string& why);
bool validate(const msgs::EpisodeSummary& m, std::string& why);
bool validate(const msgs::ResetRequest& m, std::string& why);
bool validate(const msgs::ResetStatus& m, std::string& why);
bool validate(const msgs::Pa10Command& m, std::string& why);
bool validate(const msgs::Pa10State& m, std::string& why);
bool validate(const msgs::Heartbeat& m, std::string& why);
bool validate(const msgs::CampaignStatus& m, std::string& why);
bool validate(const msgs::LearnerCommand& m, std::string& why);
bool validate(const msgs::LearnerStatus& m, std::string& why);

/// The generic checks above, as a Validator.
template <typename Msg>
Validator<Msg> default_validator() {
  return [](const Msg& m, std::string& why) { return validate(m, why); };
}

}  // namespace airhockey::dds
