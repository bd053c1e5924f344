#pragma once
// Every topic of the system, written down once: name, type, QoS class and nominal rate.
// docs/topics.md is the same table for people (a unit test keeps the two in step).
#include "dds/message_types.hpp"

namespace airhockey::dds {

/// The four QoS classes; each is a pair of XML profiles "<class>.writer" / "<class>.reader".
enum class QosClass { kSensorStream, kCommand, kLatchedState, kEvent };

const char* qos_class_name(QosClass qos);  ///< "sensor_stream", "command", ...

template <typename Msg>
struct TopicSpec {
  using Message = Msg;
  const char* name;
  QosClass qos;
  double rate_hz;  ///< nominal publish rate; 0 for topics published on events
};

namespace topics {
inline constexpr TopicSpec<msgs::JointState> kJointState{"airhockey/robot/joint_state", QosClass::kSensorStream, 1000.0};
inline constexpr TopicSpec<msgs::JointVelocityCommand> kJointVelocityCommand{"airhockey/robot/joint_velocity_command", QosClass::kCommand, 50.0};
inline constexpr TopicSpec<msgs::GroundTruth> kGroundTruth{"airhockey/sim/ground_truth", QosClass::kSensorStream, 50.0};
inline constexpr TopicSpec<msgs::CameraFrame> kCameraFrame{"airhockey/vision/camera_frame", QosClass::kSensorStream, 120.0};
inline constexpr TopicSpec<msgs::PuckDetection> kPuckDetection{"airhockey/vision/puck_detection", QosClass::kSensorStream, 120.0};
inline constexpr TopicSpec<msgs::PuckState> kPuckState{"airhockey/estimation/puck_state", QosClass::kSensorStream, 120.0};
inline constexpr TopicSpec<msgs::WorldState> kWorldState{"airhockey/estimation/world_state", QosClass::kSensorStream, 50.0};
inline constexpr TopicSpec<msgs::AgentAction> kAgentAction{"airhockey/learning/agent_action", QosClass::kCommand, 50.0};
inline constexpr TopicSpec<msgs::LearnerCommand> kLearnerCommand{"airhockey/learning/command", QosClass::kEvent, 0.0};
inline constexpr TopicSpec<msgs::LearnerStatus> kLearnerStatus{"airhockey/learning/status", QosClass::kLatchedState, 1.0};
inline constexpr TopicSpec<msgs::SafetyStatus> kSafetyStatus{"airhockey/safety/status", QosClass::kSensorStream, 50.0};
inline constexpr TopicSpec<msgs::EpisodeControl> kEpisodeControl{"airhockey/episode/control", QosClass::kEvent, 0.0};
inline constexpr TopicSpec<msgs::EpisodeSummary> kEpisodeSummary{"airhockey/episode/summary", QosClass::kEvent, 0.0};
inline constexpr TopicSpec<msgs::ResetRequest> kResetRequest{"airhockey/reset/request", QosClass::kEvent, 0.0};
inline constexpr TopicSpec<msgs::ResetStatus> kResetStatus{"airhockey/reset/status", QosClass::kLatchedState, 0.0};
inline constexpr TopicSpec<msgs::Pa10Command> kPa10Command{"airhockey/pa10/command", QosClass::kCommand, 0.0};
inline constexpr TopicSpec<msgs::Pa10State> kPa10State{"airhockey/pa10/state", QosClass::kLatchedState, 20.0};
inline constexpr TopicSpec<msgs::Heartbeat> kHeartbeat{"airhockey/ops/heartbeat", QosClass::kLatchedState, 1.0};
inline constexpr TopicSpec<msgs::CampaignStatus> kCampaignStatus{"airhockey/campaign/status", QosClass::kLatchedState, 1.0};
}  // namespace topics

/// Calls f(spec) for every topic above, in table order.
template <typename F>
void for_each_topic(F&& f) {
  f(topics::kJointState);
  f(topics::kJointVelocityCommand);
  f(topics::kGroundTruth);
  f(topics::kCameraFrame);
  f(topics::kPuckDetection);
  f(topics::kPuckState);
  f(topics::kWorldState);
  f(topics::kAgentAction);
  f(topics::kLearnerCommand);
  f(topics::kLearnerStatus);
  f(topics::kSafetyStatus);
  f(topics::kEpisodeControl);
  f(topics::kEpisodeSummary);
  f(topics::kResetRequest);
  f(topics::kResetStatus);
  f(topics::kPa10Command);
  f(topics::kPa10State);
  f(topics::kHeartbeat);
  f(topics::kCampaignStatus);
}

}  // namespace airhockey::dds
