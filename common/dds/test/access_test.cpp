// The DDS Security access table (dds/access.hpp) against the topic table, and the documents made
// from it.
#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "dds/access.hpp"
#include "dds/topics.hpp"
#include "runtime/service_options.hpp"

namespace airhockey::dds {
namespace {

std::set<std::string> topic_names() {
  std::set<std::string> names;
  for_each_topic([&](const auto& spec) { names.insert(spec.name); });
  return names;
}

TEST(AccessTable, NamesOnlyTopicsOfTheTableAndEveryTopicHasAWriterAndAReader) {
  const auto names = topic_names();
  std::map<std::string, int> writers, readers;
  for (const auto& id : access::identities()) {
    for (const auto& t : id.publish) {
      EXPECT_TRUE(names.count(t)) << id.name << " publishes unknown topic " << t;
      if (!id.test_only) ++writers[t];
    }
    for (const auto& t : id.subscribe) {
      EXPECT_TRUE(t == "*" || names.count(t)) << id.name << " subscribes unknown topic " << t;
      if (!id.test_only) ++readers[t];
    }
  }
  for (const auto& t : names) {
    if (t == topics::kHeartbeat.name) continue;  // every identity publishes it (permissions_xml)
    EXPECT_GE(writers[t], 1) << "no lab identity may publish " << t;
  }
  // Every topic is read by someone: a named reader, or the monitor's "*".
  ASSERT_NE(access::find_identity("monitor"), nullptr);
  EXPECT_EQ(access::find_identity("monitor")->subscribe, std::vector<std::string>{"*"});
  EXPECT_TRUE(access::find_identity("monitor")->publish.empty());
}

TEST(AccessTable, OnlySafetyCommandsTheArmAndOnlyTheLearnerActs) {
  for (const auto& id : access::identities()) {
    if (id.test_only) continue;
    for (const auto& t : id.publish) {
      if (t == topics::kJointVelocityCommand.name) {
        EXPECT_EQ(id.name, "safety") << id.name << " may command the iiwa";
      }
      if (t == topics::kAgentAction.name) {
        EXPECT_EQ(id.name, "learner") << id.name << " may send agent actions";
      }
      if (t == topics::kPa10Command.name) {
        EXPECT_EQ(id.name, "reset") << id.name << " may command the PA10";
      }
    }
  }
}

TEST(AccessTable, EveryProgramHasOneIdentityAndNamesAreUnique) {
  std::set<std::string> identities, programs;
  for (const auto& id : access::identities()) {
    EXPECT_TRUE(identities.insert(id.name).second) << "identity " << id.name << " twice";
    for (const auto& p : id.programs) EXPECT_TRUE(programs.insert(p).second) << "program " << p << " in two identities";
  }
  for (const char* p : {"simulator", "vision", "estimator", "safety", "reset", "learner", "coordinator", "operator",
                        "health", "status", "echo", "hz", "topics", "record", "latency"}) {
    const auto* id = access::identity_of_program(p);
    ASSERT_NE(id, nullptr) << p;
    EXPECT_FALSE(id->test_only) << p;
  }
  EXPECT_EQ(access::identity_of_program("hz")->name, "monitor");
  EXPECT_EQ(access::identity_of_program("replay"), nullptr);  // replay runs on plain debugging domains
  EXPECT_EQ(access::find_identity("nobody"), nullptr);
}

TEST(AccessTable, TheTopicTableDocNamesTheSamePublishers) {
  // docs/topics.md's Publisher column starts with the publishing service's name.
  std::ifstream in(runtime::source_dir() + "/docs/topics.md");
  ASSERT_TRUE(in) << "docs/topics.md";
  std::string line;
  int rows = 0;
  while (std::getline(in, line)) {
    if (line.rfind("| `airhockey/", 0) != 0) continue;
    std::vector<std::string> cells;
    std::stringstream ss(line);
    std::string cell;
    while (std::getline(ss, cell, '|')) cells.push_back(cell);
    ASSERT_GE(cells.size(), 4u) << line;
    const std::string topic = cells[1].substr(cells[1].find('`') + 1, cells[1].rfind('`') - cells[1].find('`') - 1);
    std::string publisher = cells[3].substr(cells[3].find_first_not_of(' '));
    publisher = publisher.substr(0, publisher.find_first_of(" ("));
    if (publisher == "every") continue;  // the heartbeat
    const auto* id = access::find_identity(publisher);
    ASSERT_NE(id, nullptr) << topic << ": publisher '" << publisher << "' is no identity";
    EXPECT_NE(std::find(id->publish.begin(), id->publish.end(), topic), id->publish.end())
        << topic << ": docs/topics.md says " << publisher << " publishes it, the access table does not";
    ++rows;
  }
  EXPECT_EQ(rows, 18);
}

TEST(SecurityDocuments, PermissionsNameTheSubjectInRfc2253OrderAndDenyTheRest) {
  const auto* safety = access::find_identity("safety");
  ASSERT_NE(safety, nullptr);
  const std::string xml = access::permissions_xml(*safety, {5, 9}, {"2026-01-01T00:00:00", "2027-01-01T00:00:00"});
  EXPECT_NE(xml.find("<subject_name>CN=safety, O=AirHockeyLab, C=DE</subject_name>"), std::string::npos) << xml;
  EXPECT_EQ(access::openssl_subject("safety"), "/C=DE/O=AirHockeyLab/CN=safety");
  EXPECT_NE(xml.find("<min>5</min><max>9</max>"), std::string::npos);
  EXPECT_NE(xml.find("<topic>airhockey/robot/joint_velocity_command</topic>"), std::string::npos);
  EXPECT_NE(xml.find("<topic>airhockey/ops/heartbeat</topic>"), std::string::npos);  // added to every publisher
  EXPECT_EQ(xml.find("<topic>airhockey/learning/command</topic>"), std::string::npos);
  EXPECT_NE(xml.find("<default>DENY</default>"), std::string::npos);
  EXPECT_NE(xml.find("<not_after>2027-01-01T00:00:00</not_after>"), std::string::npos);
  // An identity that subscribes nothing has no subscribe element.
  const std::string op = access::permissions_xml(*access::find_identity("operator"), {}, {});
  EXPECT_EQ(op.find("<subscribe>"), std::string::npos) << op;
}

TEST(SecurityDocuments, GovernanceRefusesUnauthenticatedSignsTheFramesAndEncryptsEveryOtherTopic) {
  const std::string g = access::governance_xml({0, 232});
  EXPECT_NE(g.find("<allow_unauthenticated_participants>false</allow_unauthenticated_participants>"), std::string::npos);
  EXPECT_NE(g.find("<enable_join_access_control>true</enable_join_access_control>"), std::string::npos);
  for (const char* k : {"discovery_protection_kind", "liveliness_protection_kind"})
    EXPECT_NE(g.find(std::string("<") + k + ">ENCRYPT</" + k + ">"), std::string::npos) << k;
  EXPECT_NE(g.find("<rtps_protection_kind>NONE</rtps_protection_kind>"), std::string::npos);
  // One rule per entry of the table, in its order (the first match applies): the frames' rule
  // before the catch-all, which encrypts.
  const auto& rules = access::topic_protections();
  ASSERT_EQ(rules.size(), 2u);
  EXPECT_EQ(rules.front().topic_expression, "airhockey/vision/camera_frame");
  EXPECT_EQ(rules.front().metadata_protection, "SIGN");
  EXPECT_EQ(rules.front().data_protection, "NONE");
  EXPECT_EQ(rules.back().topic_expression, "*");
  EXPECT_EQ(rules.back().metadata_protection, "ENCRYPT");
  EXPECT_EQ(rules.back().data_protection, "ENCRYPT");
  std::size_t at = 0;
  for (const auto& r : rules) {
    const auto rule = g.find("<topic_expression>" + r.topic_expression + "</topic_expression>", at);
    ASSERT_NE(rule, std::string::npos) << r.topic_expression << " missing or out of order";
    const auto end = g.find("</topic_rule>", rule);
    const std::string body = g.substr(rule, end - rule);
    EXPECT_NE(body.find("<metadata_protection_kind>" + r.metadata_protection + "</metadata_protection_kind>"), std::string::npos)
        << body;
    EXPECT_NE(body.find("<data_protection_kind>" + r.data_protection + "</data_protection_kind>"), std::string::npos) << body;
    EXPECT_NE(body.find("<enable_read_access_control>true</enable_read_access_control>"), std::string::npos) << body;
    EXPECT_NE(body.find("<enable_write_access_control>true</enable_write_access_control>"), std::string::npos) << body;
    at = end;
  }
  EXPECT_EQ(g.find("<topic_expression>", at), std::string::npos) << "a rule after the catch-all";
}

TEST(SecurityDocuments, TheFolderLayout) {
  const auto f = access::security_files("/lab/security", "vision");
  EXPECT_EQ(f.identity_ca, "/lab/security/identity_ca.pem");
  EXPECT_EQ(f.permissions_ca, "/lab/security/permissions_ca.pem");
  EXPECT_EQ(f.governance, "/lab/security/governance.p7s");
  EXPECT_EQ(f.identity_crl, "/lab/security/identity_crl.pem");
  EXPECT_EQ(f.certificate, "/lab/security/identities/vision/cert.pem");
  EXPECT_EQ(f.private_key, "/lab/security/identities/vision/key.pem");
  EXPECT_EQ(f.permissions, "/lab/security/identities/vision/permissions.p7s");
}

}  // namespace
}  // namespace airhockey::dds
