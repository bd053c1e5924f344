// Every IDL type survives its CDR serializer unchanged (including a 640x480x3 camera frame),
// and the key of keyed types is computed.
#include <gtest/gtest.h>

#include <atomic>
#include <set>
#include <string>
#include <thread>
#include <type_traits>
#include <vector>

#include <fastdds/rtps/common/SerializedPayload.h>
#include <fastrtps/utils/md5.h>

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

// The instance key of a sample, computed by one type object shared by every caller (as Fast DDS
// shares the registered type between all readers and writers of a process).
template <typename Msg>
fastrtps::rtps::InstanceHandle_t key_of(const Msg& m) {
  static typename MessageTraits<Msg>::PubSubType type;
  fastrtps::rtps::InstanceHandle_t k;
  EXPECT_TRUE(type.getKey(const_cast<Msg*>(&m), &k)) << type.getName();
  return k;
}

// The RTPS key hash of a key that is one bounded string (the key of every keyed type here): the
// MD5 of its big-endian CDR (length with the terminating NUL, the characters, the NUL), the key's
// largest CDR being over 16 bytes.
fastrtps::rtps::InstanceHandle_t rtps_key_hash_of_string(const std::string& key) {
  std::vector<unsigned char> cdr;
  const std::uint32_t length = static_cast<std::uint32_t>(key.size() + 1);
  for (int shift = 24; shift >= 0; shift -= 8) cdr.push_back(static_cast<unsigned char>(length >> shift));
  cdr.insert(cdr.end(), key.begin(), key.end());
  cdr.push_back(0);
  MD5 md5;
  md5.init();
  md5.update(cdr.data(), static_cast<unsigned int>(cdr.size()));
  md5.finalize();
  fastrtps::rtps::InstanceHandle_t h;
  for (int i = 0; i < 16; ++i) h.value[i] = md5.digest[i];
  return h;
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
  // Exactly the types with @key fields in idl/ (ops.idl: Heartbeat's service; vision.idl:
  // CameraFrame's and PuckDetection's camera_id) define a key.
  std::set<std::string> keyed;
  for_each_topic([&](const auto& spec) {
    typename MessageTraits<typename std::decay_t<decltype(spec)>::Message>::PubSubType type;
    if (type.m_isGetKeyDefined) keyed.insert(type.getName());
  });
  EXPECT_EQ(keyed, (std::set<std::string>{"airhockey::msgs::CameraFrame", "airhockey::msgs::Heartbeat",
                                          "airhockey::msgs::PuckDetection"}));
  expect_key_fields<msgs::Heartbeat>("service / pid", [](msgs::Heartbeat& m) { m.service(std::string(m.service().c_str()) + "_other"); },
                                     [](msgs::Heartbeat& m) { m.pid(m.pid() + 1); });
  expect_key_fields<msgs::Heartbeat>("service / seq", [](msgs::Heartbeat& m) { m.service(std::string(m.service().c_str()) + "_2"); },
                                     [](msgs::Heartbeat& m) { m.header().seq(m.header().seq() + 1); });
  expect_key_fields<msgs::CameraFrame>("camera_id / seq", [](msgs::CameraFrame& m) { m.camera_id(std::string(m.camera_id().c_str()) + "_b"); },
                                       [](msgs::CameraFrame& m) { m.header().seq(m.header().seq() + 1); });
  expect_key_fields<msgs::PuckDetection>("camera_id / x", [](msgs::PuckDetection& m) { m.camera_id(std::string(m.camera_id().c_str()) + "_b"); },
                                         [](msgs::PuckDetection& m) { m.x_m(m.x_m() + 0.1); });
}

TEST(Serialization, KeyHashIsTheRtpsKeyHashWhateverWasKeyedBefore) {
  // fastddsgen 2.3 hashed in a buffer of the type object that kept the previous key's bytes in
  // the CDR padding (idl/fix_key_hash.cmake): the same key gave another handle after another key.
  const std::vector<std::string> names{"safety", "simulator", "reset", "vision_left", "estimator", "test_agent", "a",
                                       std::string(64, 'x')};
  for (const auto& first : names)
    for (const auto& name : names) {
      msgs::Heartbeat before = testing::make_sample<msgs::Heartbeat>(1), hb = before;
      before.service(first);
      hb.service(name);
      key_of(before);
      EXPECT_EQ(key_of(hb), rtps_key_hash_of_string(name)) << "'" << name << "' after '" << first << "'";
    }
  for (const std::string id : {"left", "right_camera", "c"}) {
    msgs::PuckDetection d = testing::make_sample<msgs::PuckDetection>(1);
    d.camera_id(id);
    EXPECT_EQ(key_of(d), rtps_key_hash_of_string(id)) << id;
    msgs::CameraFrame f;
    f.camera_id(id);
    EXPECT_EQ(key_of(f), rtps_key_hash_of_string(id)) << id;
  }
}

TEST(Serialization, KeyHashFromManyThreadsAtOnceIsTheSame) {
  // One type object hashes for a process's every reader and writer of the type, from their own
  // threads (receive threads, the heartbeat thread): fastddsgen's shared key buffer and MD5 raced.
  msgs::HeartbeatPubSubType shared;
  const std::vector<std::string> names{"safety", "simulator", "reset", "vision", "estimator", "health"};
  std::atomic<int> wrong{0};
  std::vector<std::thread> threads;
  for (std::size_t t = 0; t < 4; ++t)
    threads.emplace_back([&, t] {
      for (int i = 0; i < 20000; ++i) {
        msgs::Heartbeat hb;
        hb.service(names[(t + static_cast<std::size_t>(i)) % names.size()]);
        fastrtps::rtps::InstanceHandle_t k;
        shared.getKey(&hb, &k);
        if (!(k == rtps_key_hash_of_string(hb.service().to_string()))) wrong.fetch_add(1);
      }
    });
  for (auto& th : threads) th.join();
  EXPECT_EQ(wrong.load(), 0) << "of 80000 keys hashed by 4 threads at once";
}

}  // namespace
}  // namespace airhockey::dds
