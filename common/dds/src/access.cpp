#include "dds/access.hpp"

#include <algorithm>
#include <sstream>

#include "dds/topics.hpp"

namespace airhockey::dds::access {

namespace t = topics;

const std::vector<Identity>& identities() {
  // From the topic table and the services' code (every create_writer / create_reader); a service
  // that opens an endpoint not listed here fails to start when secured, which the secured tests
  // would show. The heartbeat is added to every publish list by permissions_xml.
  static const std::vector<Identity> table = {
      {"simulator", {"simulator"},
       {t::kJointState.name, t::kGroundTruth.name, t::kCameraFrame.name, t::kPa10State.name},
       // The detections pace its lock-step clock; the heartbeats tell its command watchdog what
       // the command's writer wrote.
       {t::kJointVelocityCommand.name, t::kEpisodeControl.name, t::kPa10Command.name, t::kResetStatus.name,
        t::kPuckDetection.name, t::kHeartbeat.name},
       false, "the plant: robot driver, camera and PA10 driver (or the built-in simulator)"},
      {"vision", {"vision"}, {t::kPuckDetection.name}, {t::kCameraFrame.name}, false, "puck detection"},
      {"estimator", {"estimator"}, {t::kPuckState.name, t::kWorldState.name},
       {t::kJointState.name, t::kPuckDetection.name, t::kAgentAction.name, t::kEpisodeControl.name}, false,
       "puck filter and world state"},
      {"safety", {"safety"}, {t::kJointVelocityCommand.name, t::kSafetyStatus.name},
       {t::kJointState.name, t::kAgentAction.name, t::kEpisodeControl.name, t::kPa10State.name}, false,
       "ATACOM: the only writer of joint velocity commands"},
      {"reset", {"reset"}, {t::kPa10Command.name, t::kResetStatus.name},
       {t::kResetRequest.name, t::kPa10State.name, t::kPuckState.name, t::kSafetyStatus.name, t::kEpisodeControl.name},
       false, "PA10 reset sequencer"},
      {"learner", {"learner"}, {t::kAgentAction.name, t::kLearnerStatus.name},
       {t::kWorldState.name, t::kLearnerCommand.name, t::kEpisodeControl.name}, false, "SAC learner"},
      {"coordinator", {"coordinator"},
       {t::kEpisodeControl.name, t::kResetRequest.name, t::kLearnerCommand.name, t::kEpisodeSummary.name,
        t::kCampaignStatus.name},
       {t::kWorldState.name, t::kAgentAction.name, t::kSafetyStatus.name, t::kResetStatus.name, t::kLearnerStatus.name,
        t::kGroundTruth.name, t::kEpisodeControl.name},
       false, "campaign coordinator"},
      {"operator", {"operator"}, {t::kEpisodeControl.name}, {}, false,
       "the person's commands (airhockey operator clear-fault|home)"},
      {"monitor", {"health", "status", "echo", "hz", "topics", "record", "latency"}, {}, {"*"}, false,
       "read-only tools: status, health, echo, hz, topics, record, latency"},
      {"test_agent", {"test_agent"}, {t::kAgentAction.name},
       {t::kJointState.name, t::kWorldState.name, t::kEpisodeControl.name}, true,
       "the test agent (random or scripted actions)"},
      {"safety_client", {"safety_client"}, {t::kJointState.name, t::kAgentAction.name, t::kEpisodeControl.name},
       {t::kJointState.name, t::kJointVelocityCommand.name, t::kSafetyStatus.name}, true,
       "the safety service's test client: robot, learner and coordinator in one"},
  };
  return table;
}

const Identity* find_identity(const std::string& name) {
  for (const auto& id : identities())
    if (id.name == name) return &id;
  return nullptr;
}

const Identity* identity_of_program(const std::string& program) {
  for (const auto& id : identities())
    if (std::find(id.programs.begin(), id.programs.end(), program) != id.programs.end()) return &id;
  return nullptr;
}

std::string subject_name(const std::string& identity, const Subject& subject) {
  return "CN=" + identity + ", O=" + subject.organisation + ", C=" + subject.country;
}

std::string openssl_subject(const std::string& identity, const Subject& subject) {
  return "/C=" + subject.country + "/O=" + subject.organisation + "/CN=" + identity;
}

namespace {
void domains_xml(std::ostringstream& o, const DomainRange& d, const char* indent) {
  o << indent << "<domains><id_range><min>" << d.min << "</min><max>" << d.max << "</max></id_range></domains>\n";
}
void topics_xml(std::ostringstream& o, const char* element, const std::vector<std::string>& names) {
  if (names.empty()) return;
  o << "        <" << element << ">\n          <topics>\n";
  for (const auto& n : names) o << "            <topic>" << n << "</topic>\n";
  o << "          </topics>\n        </" << element << ">\n";
}
}  // namespace

const std::vector<TopicProtection>& topic_protections() {
  static const std::vector<TopicProtection> rules{
      {t::kCameraFrame.name, "SIGN", "NONE",
       "camera frames (900 KiB at 120 Hz): signed, not encrypted; encrypted they cost 3x the plain "
       "exposure-to-reception time (docs/deployment.md, \"The secured camera path\")"},
      {"*", "ENCRYPT", "ENCRYPT", "every other topic: submessage and payload encrypted"},
  };
  return rules;
}

std::string governance_xml(const DomainRange& domains) {
  std::ostringstream o;
  o << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
       "<!-- The air hockey lab's DDS Security governance (written by `airhockey security documents`). -->\n"
       "<dds xmlns:xsi=\"http://www.w3.org/2001/XMLSchema-instance\"\n"
       "     xsi:noNamespaceSchemaLocation=\"http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_governance.xsd\">\n"
       "  <domain_access_rules>\n    <domain_rule>\n";
  domains_xml(o, domains, "      ");
  // RTPS protection (the whole message, once more) is off: every topic's submessages are
  // protected by their own rule below, and on the camera frames it doubled the encryption.
  o << "      <allow_unauthenticated_participants>false</allow_unauthenticated_participants>\n"
       "      <enable_join_access_control>true</enable_join_access_control>\n"
       "      <discovery_protection_kind>ENCRYPT</discovery_protection_kind>\n"
       "      <liveliness_protection_kind>ENCRYPT</liveliness_protection_kind>\n"
       "      <rtps_protection_kind>NONE</rtps_protection_kind>\n"
       "      <topic_access_rules>\n";
  // The first rule whose expression matches a topic applies to it.
  for (const auto& r : topic_protections())
    o << "        <!-- " << r.why << " -->\n"
      << "        <topic_rule>\n"
         "          <topic_expression>" << r.topic_expression << "</topic_expression>\n"
         "          <enable_discovery_protection>true</enable_discovery_protection>\n"
         "          <enable_liveliness_protection>true</enable_liveliness_protection>\n"
         "          <enable_read_access_control>true</enable_read_access_control>\n"
         "          <enable_write_access_control>true</enable_write_access_control>\n"
         "          <metadata_protection_kind>" << r.metadata_protection << "</metadata_protection_kind>\n"
         "          <data_protection_kind>" << r.data_protection << "</data_protection_kind>\n"
         "        </topic_rule>\n";
  o << "      </topic_access_rules>\n"
       "    </domain_rule>\n  </domain_access_rules>\n</dds>\n";
  return o.str();
}

std::string permissions_xml(const Identity& identity, const DomainRange& domains, const Validity& validity,
                            const Subject& subject) {
  std::vector<std::string> publish = identity.publish;
  if (std::find(publish.begin(), publish.end(), std::string("*")) == publish.end() &&
      std::find(publish.begin(), publish.end(), std::string(t::kHeartbeat.name)) == publish.end())
    publish.push_back(t::kHeartbeat.name);
  std::ostringstream o;
  o << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
       "<!-- Permissions of the lab identity '"
    << identity.name << "': " << identity.purpose
    << " (written by `airhockey security documents`). -->\n"
       "<dds xmlns:xsi=\"http://www.w3.org/2001/XMLSchema-instance\"\n"
       "     xsi:noNamespaceSchemaLocation=\"http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_permissions.xsd\">\n"
       "  <permissions>\n    <grant name=\""
    << identity.name << "\">\n      <subject_name>" << subject_name(identity.name, subject)
    << "</subject_name>\n      <validity><not_before>" << validity.not_before << "</not_before><not_after>"
    << validity.not_after << "</not_after></validity>\n      <allow_rule>\n";
  domains_xml(o, domains, "        ");
  topics_xml(o, "publish", publish);
  topics_xml(o, "subscribe", identity.subscribe);
  o << "      </allow_rule>\n      <default>DENY</default>\n    </grant>\n  </permissions>\n</dds>\n";
  return o.str();
}

SecurityFiles security_files(const std::string& dir, const std::string& identity) {
  SecurityFiles f;
  f.identity_ca = dir + "/identity_ca.pem";
  f.permissions_ca = dir + "/permissions_ca.pem";
  f.governance = dir + "/governance.p7s";
  f.identity_crl = dir + "/identity_crl.pem";
  const std::string id = dir + "/identities/" + identity;
  f.certificate = id + "/cert.pem";
  f.private_key = id + "/key.pem";
  f.permissions = id + "/permissions.p7s";
  return f;
}

}  // namespace airhockey::dds::access
