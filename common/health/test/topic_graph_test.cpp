#include "health/topic_graph.hpp"

#include <gtest/gtest.h>

namespace airhockey::health {
namespace {

DiscoveredEndpoint ep(const std::string& guid, const std::string& participant, const std::string& topic, bool writer,
                      bool reliable, bool latched) {
  return {guid, participant, topic, "airhockey::msgs::X", writer, reliable, latched};
}

TEST(TopicGraph, GroupsEndpointsByTopicWithServiceAndHost) {
  TopicGraph g;
  g.add_participant({"p1", "simulator", "10.0.0.1"});
  g.add_participant({"p2", "safety", "10.0.0.2"});
  g.add_participant({"p3", "cyclone_probe", "10.0.0.3"});
  g.add_endpoint(ep("w1", "p1", "airhockey/robot/joint_state", true, false, false));
  g.add_endpoint(ep("r1", "p2", "airhockey/robot/joint_state", false, false, false));
  g.add_endpoint(ep("r2", "p3", "airhockey/robot/joint_state", false, false, false));
  g.add_endpoint(ep("w2", "p2", "airhockey/safety/status", true, false, false));
  const auto hosts = [](const std::string& name) { return name == "cyclone_probe" ? std::string() : "labhost"; };
  const auto rows = g.rows(hosts);
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[0].topic, "airhockey/robot/joint_state");
  ASSERT_EQ(rows[0].writers.size(), 1u);
  EXPECT_EQ(rows[0].writers[0], "simulator@labhost");
  ASSERT_EQ(rows[0].readers.size(), 2u);
  EXPECT_EQ(rows[0].readers[0], "cyclone_probe@10.0.0.3");  // no heartbeat: its address
  EXPECT_EQ(rows[0].readers[1], "safety@labhost");
  EXPECT_EQ(rows[0].qos_class, "sensor_stream");
  EXPECT_FALSE(rows[0].qos_mixed);
}

TEST(TopicGraph, QosClassesFromReliabilityAndDurability) {
  EXPECT_EQ(qos_class_of(false, false), "sensor_stream");
  EXPECT_EQ(qos_class_of(true, true), "latched_state");
  EXPECT_EQ(qos_class_of(true, false), "reliable");
  TopicGraph g;
  g.add_participant({"p1", "safety", ""});
  g.add_endpoint(ep("w1", "p1", "airhockey/robot/joint_velocity_command", true, true, false));
  g.add_endpoint(ep("w2", "p1", "airhockey/ops/heartbeat", true, false, false));  // wrong on purpose
  const auto expected = [](const std::string& topic) {
    if (topic == "airhockey/robot/joint_velocity_command") return std::string("command");
    if (topic == "airhockey/ops/heartbeat") return std::string("latched_state");
    return std::string();
  };
  const std::string table = g.format({}, expected);
  EXPECT_NE(table.find("airhockey/robot/joint_velocity_command"), std::string::npos) << table;
  EXPECT_NE(table.find("command"), std::string::npos) << table;
  EXPECT_NE(table.find("(the table says latched_state)"), std::string::npos) << table;
  EXPECT_NE(table.find("writer safety"), std::string::npos) << table;
}

TEST(TopicGraph, RemovingAParticipantRemovesItsEndpoints) {
  TopicGraph g;
  g.add_participant({"p1", "a", ""});
  g.add_participant({"p2", "b", ""});
  g.add_endpoint(ep("w1", "p1", "t", true, false, false));
  g.add_endpoint(ep("r1", "p2", "t", false, false, false));
  g.add_endpoint(ep("r1", "p2", "t", false, false, false));  // the same endpoint again
  EXPECT_EQ(g.endpoints(), 2u);
  g.remove_participant("p1");
  EXPECT_EQ(g.participants(), 1u);
  EXPECT_EQ(g.endpoints(), 1u);
  g.remove_endpoint("r1");
  EXPECT_EQ(g.endpoints(), 0u);
  EXPECT_TRUE(g.rows({}).empty());
}

TEST(TopicGraph, UnknownTopicsAndMixedQosAreFlagged) {
  TopicGraph g;
  g.add_participant({"p1", "x", ""});
  g.add_endpoint(ep("w1", "p1", "other/topic", true, true, false));
  g.add_endpoint(ep("r1", "p1", "other/topic", false, false, false));
  const auto rows = g.rows({});
  ASSERT_EQ(rows.size(), 1u);
  EXPECT_TRUE(rows[0].qos_mixed);
  const std::string table = g.format({}, [](const std::string&) { return std::string(); });
  EXPECT_NE(table.find("not in the system's topic table"), std::string::npos) << table;
  EXPECT_NE(table.find("endpoints differ in QoS"), std::string::npos) << table;
}

}  // namespace
}  // namespace airhockey::health
