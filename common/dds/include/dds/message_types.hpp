#pragma once
// The generated message types and, for each, its Fast DDS type support (MessageTraits).
#include "airhockey_msgs/commonPubSubTypes.h"
#include "airhockey_msgs/learningPubSubTypes.h"
#include "airhockey_msgs/opsPubSubTypes.h"
#include "airhockey_msgs/resetPubSubTypes.h"
#include "airhockey_msgs/robotPubSubTypes.h"
#include "airhockey_msgs/safetyPubSubTypes.h"
#include "airhockey_msgs/visionPubSubTypes.h"

namespace airhockey::dds {

namespace fastdds = eprosima::fastdds;
namespace fastrtps = eprosima::fastrtps;

template <typename Msg>
struct MessageTraits;  // specialised below for every topic type

#define AIRHOCKEY_DDS_MESSAGE(Type)                  \
  template <>                                        \
  struct MessageTraits<msgs::Type> {                 \
    using PubSubType = msgs::Type##PubSubType;       \
    static constexpr const char* type_name = #Type;  \
  };
AIRHOCKEY_DDS_MESSAGE(JointState)
AIRHOCKEY_DDS_MESSAGE(JointVelocityCommand)
AIRHOCKEY_DDS_MESSAGE(GroundTruth)
AIRHOCKEY_DDS_MESSAGE(CameraFrame)
AIRHOCKEY_DDS_MESSAGE(PuckDetection)
AIRHOCKEY_DDS_MESSAGE(PuckState)
AIRHOCKEY_DDS_MESSAGE(WorldState)
AIRHOCKEY_DDS_MESSAGE(AgentAction)
AIRHOCKEY_DDS_MESSAGE(SafetyStatus)
AIRHOCKEY_DDS_MESSAGE(EpisodeControl)
AIRHOCKEY_DDS_MESSAGE(EpisodeSummary)
AIRHOCKEY_DDS_MESSAGE(ResetRequest)
AIRHOCKEY_DDS_MESSAGE(ResetStatus)
AIRHOCKEY_DDS_MESSAGE(Pa10Command)
AIRHOCKEY_DDS_MESSAGE(Pa10State)
AIRHOCKEY_DDS_MESSAGE(Heartbeat)
AIRHOCKEY_DDS_MESSAGE(CampaignStatus)
AIRHOCKEY_DDS_MESSAGE(LearnerCommand)
AIRHOCKEY_DDS_MESSAGE(LearnerStatus)
#undef AIRHOCKEY_DDS_MESSAGE

}  // namespace airhockey::dds
