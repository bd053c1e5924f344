// Every IDL type survives its CDR serializer unchanged (including a 640x480x3 camera frame),
// and the key of keyed types is computed.
#include <gtest/gtest.h>

#include <set>
#include <string>
#include <type_traits>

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
  EXPECT_EQ(count, 19);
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

// The instance key of a sample changes when `change_key` is applied and stays when `change_other`
// is. Each key is computed by a type object of its own: the generated getKey() serializes the key
// into a buffer it keeps and does not clear, and CDR alignment skips bytes without writing them,
// so the padding after a string whose length is not a multiple of 4 keeps what the previous key
// left there (seen: Heartbeat "safety", pid 4242 hashes differently after "safety_other" was
// keyed by the same object). Not fixed here (generated code); see issue 15's report.
template <typename Msg>
fastrtps::rtps::InstanceHandle_t key_of(const Msg& m) {
  typename MessageTraits<Msg>::PubSubType type;
  fastrtps::rtps::InstanceHandle_t k;
  EXPECT_TRUE(type.getKey(const_cast<Msg*>(&m), &k)) << type.getName();
  return k;
}

template <typename Msg, typename ChangeKey, typename ChangeOther>
void expect_key_fields(const char* what, ChangeKey change_key, ChangeOther change_other) {
  SCOPED_TRACE(what);
  typename MessageTraits<Msg>::PubSubType type;
  ASSERT_TRUE(type.m_isGetKeyDefined) << type.getName();
  const Msg a = testing::make_sample<Msg>(1);
  Msg b = a, c = a;
  change_key(b);
  change_other(c);
  EXPECT_NE(key_of(a), key_of(b)) << type.getName() << ": a key field changed, the key did not";
  EXPECT_EQ(key_of(a), key_of(c)) << type.getName() << ": a field that is not a key changed the key";
}

TEST(Serialization, KeyedTypesHaveDistinctInstanceKeys) {
  // Exactly the types with @key fields in idl/ (ops.idl: Heartbeat's service and pid;
  // vision.idl: CameraFrame's and PuckDetection's camera_id) define a key.
  std::set<std::string> keyed;
  for_each_topic([&](const auto& spec) {
    typename MessageTraits<typename std::decay_t<decltype(spec)>::Message>::PubSubType type;
    if (type.m_isGetKeyDefined) keyed.insert(type.getName());
  });
  EXPECT_EQ(keyed, (std::set<std::string>{"airhockey::msgs::CameraFrame", "airhockey::msgs::Heartbeat",
                                          "airhockey::msgs::PuckDetection"}));
  expect_key_fields<msgs::Heartbeat>("pid / uptime", [](msgs::Heartbeat& m) { m.pid(m.pid() + 1); },
                                     [](msgs::Heartbeat& m) { m.uptime_ns(m.uptime_ns() + 1); });
  expect_key_fields<msgs::Heartbeat>("service / seq", [](msgs::Heartbeat& m) { m.service(std::string(m.service().c_str()) + "_other"); },
                                     [](msgs::Heartbeat& m) { m.header().seq(m.header().seq() + 1); });
  expect_key_fields<msgs::CameraFrame>("camera_id / seq", [](msgs::CameraFrame& m) { m.camera_id(std::string(m.camera_id().c_str()) + "_b"); },
                                       [](msgs::CameraFrame& m) { m.header().seq(m.header().seq() + 1); });
  expect_key_fields<msgs::PuckDetection>("camera_id / x", [](msgs::PuckDetection& m) { m.camera_id(std::string(m.camera_id().c_str()) + "_b"); },
                                         [](msgs::PuckDetection& m) { m.x_m(m.x_m() + 0.1); });
}

}  // namespace
}  // namespace airhockey::dds
