// Every IDL type survives its CDR serializer unchanged (including a 640x480x3 camera frame),
// and the key of keyed types is computed.
#include <gtest/gtest.h>

#include <fastdds/rtps/common/SerializedPayload.h>

#include "dds/topics.hpp"
#include "sample_messages.hpp"

namespace airhockey::dds {
namespace {

template <typename Msg>
void round_trip(const TopicSpec<Msg>& spec) {
  SCOPED_TRACE(spec.name);
  typename MessageTraits<Msg>::PubSubType type;
  Msg original = testing::make_sample<Msg>(3);
  const std::uint32_t size = type.getSerializedSizeProvider(&original)();
  fastrtps::rtps::SerializedPayload_t payload(size);
  ASSERT_TRUE(type.serialize(&original, &payload));
  ASSERT_GT(payload.length, 0u);
  Msg decoded;
  ASSERT_NE(original, decoded) << "the sample must differ from a default message";
  ASSERT_TRUE(type.deserialize(&payload, &decoded));
  EXPECT_EQ(original, decoded);
  EXPECT_EQ(std::string(type.getName()).find("airhockey::msgs::"), 0u) << type.getName();
}

TEST(Serialization, EveryTopicTypeRoundTrips) {
  int count = 0;
  for_each_topic([&](const auto& spec) {
    round_trip(spec);
    ++count;
  });
  EXPECT_EQ(count, 17);
}

TEST(Serialization, CameraFrameOf640x480x3Bytes) {
  msgs::CameraFramePubSubType type;
  msgs::CameraFrame frame = testing::make_sample<msgs::CameraFrame>(9);
  ASSERT_EQ(frame.data().size(), 921600u);
  fastrtps::rtps::SerializedPayload_t payload(type.getSerializedSizeProvider(&frame)());
  ASSERT_TRUE(type.serialize(&frame, &payload));
  EXPECT_GE(payload.length, 921600u);
  msgs::CameraFrame decoded;
  ASSERT_TRUE(type.deserialize(&payload, &decoded));
  EXPECT_EQ(decoded.data(), frame.data());
  EXPECT_EQ(decoded.width(), 640u);
  EXPECT_EQ(decoded.height(), 480u);
}

TEST(Serialization, KeyedTypesHaveDistinctInstanceKeys) {
  msgs::HeartbeatPubSubType type;
  ASSERT_TRUE(type.m_isGetKeyDefined);
  msgs::Heartbeat a = testing::make_sample<msgs::Heartbeat>(1);
  msgs::Heartbeat b = a;
  b.pid(a.pid() + 1);
  fastrtps::rtps::InstanceHandle_t ka, kb, ka2;
  ASSERT_TRUE(type.getKey(&a, &ka));
  ASSERT_TRUE(type.getKey(&b, &kb));
  a.uptime_ns(a.uptime_ns() + 1);  // not a key field
  ASSERT_TRUE(type.getKey(&a, &ka2));
  EXPECT_NE(ka, kb);
  EXPECT_EQ(ka, ka2);
}

}  // namespace
}  // namespace airhockey::dds
