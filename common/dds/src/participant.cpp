#include "dds/participant.hpp"

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>
#include <fastdds/rtps/transport/SocketTransportDescriptor.h>

#include "airhockey_msgs/commonTypeObject.h"
#include "airhockey_msgs/learningTypeObject.h"
#include "airhockey_msgs/opsTypeObject.h"
#include "airhockey_msgs/resetTypeObject.h"
#include "airhockey_msgs/robotTypeObject.h"
#include "airhockey_msgs/safetyTypeObject.h"
#include "airhockey_msgs/visionTypeObject.h"
#include "dds/access.hpp"

namespace airhockey::dds {

using fastdds::dds::DomainParticipantFactory;
using fastrtps::types::ReturnCode_t;

const char* qos_class_name(QosClass qos) {
  switch (qos) {
    case QosClass::kSensorStream: return "sensor_stream";
    case QosClass::kCommand: return "command";
    case QosClass::kLatchedState: return "latched_state";
    case QosClass::kEvent: return "event";
  }
  return "unknown";
}

namespace {
std::mutex& profiles_mutex() {
  static std::mutex m;
  return m;
}
}  // namespace

namespace {
// Fast DDS 2.9's TypeObjectFactory is not thread-safe. Two measures keep its discovery threads
// away from it while this process mutates it:
//  - every type's TypeObject is registered once, before any participant exists (constructing a
//    generated PubSubType registers its file's types);
//  - endpoints announce no legacy TypeObject (auto_fill_type_object(false) in topic_for), so a
//    discovery thread never builds a dynamic type from a remote TypeObject. That build raced with
//    type registration and crashed a process now and then (seen: SIGSEGV in
//    TypeObjectFactory::build_dynamic_type).
// XTypes TypeInformation: Fast DDS 2.9 puts one in its discovery data (parameter 0x75) that fails
// Cyclone DDS 0.10's validity check, and Cyclone drops the whole endpoint ("invalid parameter list
// ... pid 75 (TYPE_INFORMATION) invalid"). Without it every vendor matches our endpoints by topic
// and type name (Fast DDS 2.9's EDP::checkTypeValidation falls back to the name when neither side
// sends a type object, identifier or information). The starts that failed that way (2026-12-19)
// were a crash of ours in the generated type-object registration, fixed 2026-12-22 (above;
// docs/interop.md); without it, 50 of 50 starts of the demo set matched every endpoint
// (bench/dds/self_match_starts.sh, 2026-12-25). So it is off by default: any vendor sees every
// endpoint. AIRHOCKEY_DDS_TYPE_INFORMATION=on puts it back (a Fast DDS-only set whose tools want
// XTypes type discovery).
bool type_information_enabled() {
  static const bool enabled = [] {
    const char* v = std::getenv("AIRHOCKEY_DDS_TYPE_INFORMATION");
    return v != nullptr && std::string(v) == "on";
  }();
  return enabled;
}

std::string from_env(const std::string& given, const char* variable) {
  if (!given.empty()) return given;
  const char* v = std::getenv(variable);
  return v ? std::string(v) : std::string();
}

// DDS Security: a profile that names the builtin authentication plugin gets the lab's files for
// this participant's identity (dds/access.hpp has the folder's layout). A security folder with a
// plain profile is refused too: whoever set it expects a secured participant.
bool apply_security(fastdds::dds::DomainParticipantQos& qos, const ParticipantOptions& o) {
  auto& props = qos.properties().properties();
  const bool secure = std::any_of(props.begin(), props.end(), [](const auto& p) { return p.name() == "dds.sec.auth.plugin"; });
  const std::string dir = from_env(o.security_dir, "AIRHOCKEY_DDS_SECURITY_DIR");
  if (!secure) {
    if (!dir.empty())
      throw DdsError("a DDS security folder is set (" + dir + ") but participant profile '" + o.participant_profile +
                     "' does not enable DDS Security: use airhockey.participant.secure or airhockey.participant.udp.secure");
    return false;
  }
  if (dir.empty())
    throw DdsError("participant profile '" + o.participant_profile +
                   "' enables DDS Security: name the lab's security folder with --dds-security DIR or "
                   "AIRHOCKEY_DDS_SECURITY_DIR (deploy/security/make-pki.sh makes one)");
  std::string identity = from_env(o.security_identity, "AIRHOCKEY_DDS_IDENTITY");
  if (identity.empty()) {
    const auto* known = access::identity_of_program(o.service_name);
    identity = known ? known->name : o.service_name;
  }
  const auto files = access::security_files(std::filesystem::absolute(dir).lexically_normal().string(), identity);
  const std::pair<const char*, const std::string*> entries[] = {
      {"dds.sec.auth.builtin.PKI-DH.identity_ca", &files.identity_ca},
      {"dds.sec.auth.builtin.PKI-DH.identity_certificate", &files.certificate},
      {"dds.sec.auth.builtin.PKI-DH.private_key", &files.private_key},
      {"dds.sec.access.builtin.Access-Permissions.permissions_ca", &files.permissions_ca},
      {"dds.sec.access.builtin.Access-Permissions.governance", &files.governance},
      {"dds.sec.access.builtin.Access-Permissions.permissions", &files.permissions},
  };
  for (const auto& [name, path] : entries) {
    if (!std::filesystem::exists(*path))
      throw DdsError("DDS Security: identity '" + identity + "' needs " + *path + " (" + name + "), which does not exist");
    props.emplace_back(name, "file://" + *path);  // Fast DDS 2.9 takes "file://" + the path
  }
  if (std::filesystem::exists(files.identity_crl))
    props.emplace_back("dds.sec.auth.builtin.PKI-DH.identity_crl", "file://" + files.identity_crl);
  return true;
}

// Every type object of the IDL, once per process, before the first participant exists (so before
// any Fast DDS thread runs): the generated message constructors do not register them
// (idl/strip_type_registration.cmake says why), and Fast DDS's TypeObjectFactory is not safe to
// fill while other threads construct or match types.
void register_all_types() {
  static std::once_flag once;
  std::call_once(once, [] {
    registercommonTypes();
    registerrobotTypes();
    registervisionTypes();
    registerlearningTypes();
    registersafetyTypes();
    registerresetTypes();
    registeropsTypes();
  });
}
}  // namespace

namespace {
// A kernel limit in bytes (/proc/sys/net/core/...), 0 if unreadable.
std::uint64_t kernel_limit(const char* path) {
  std::ifstream in(path);
  std::uint64_t v = 0;
  in >> v;
  return in ? v : 0;
}

// What a participant's UDP sockets will not get of what its profile asks.
std::string shortfall_of(const fastdds::dds::DomainParticipantQos& qos) {
  std::uint32_t receive = 0, send = 0;
  for (const auto& t : qos.transport().user_transports)
    if (const auto* socket = dynamic_cast<const fastdds::rtps::SocketTransportDescriptor*>(t.get())) {
      receive = std::max(receive, socket->receiveBufferSize);
      send = std::max(send, socket->sendBufferSize);
    }
  const std::uint64_t rmem_max = kernel_limit("/proc/sys/net/core/rmem_max");
  const std::uint64_t wmem_max = kernel_limit("/proc/sys/net/core/wmem_max");
  std::string why;
  if (rmem_max > 0 && receive > rmem_max)
    why += "UDP receive buffers capped at net.core.rmem_max = " + std::to_string(rmem_max) + " bytes (the profile asks " +
           std::to_string(receive) + ")";
  if (wmem_max > 0 && send > wmem_max)
    why += std::string(why.empty() ? "" : "; ") + "UDP send buffers capped at net.core.wmem_max = " +
           std::to_string(wmem_max) + " bytes (the profile asks " + std::to_string(send) + ")";
  if (!why.empty()) why += ": install deploy/sysctl/60-airhockey-dds.conf (docs/deployment.md)";
  return why;
}
}  // namespace

Participant::Participant(const ParticipantOptions& options) : options_(options) {
  register_all_types();
  if (options_.domain_id < 0 || options_.domain_id > 232)
    throw DdsError("DDS domain id " + std::to_string(options_.domain_id) + " is outside [0, 232]");
  auto* factory = DomainParticipantFactory::get_instance();
  {
    // Profiles are process-wide in Fast DDS; loading the same file twice is harmless.
    std::lock_guard<std::mutex> lock(profiles_mutex());
    if (factory->load_XML_profiles_file(options_.profiles_file) != ReturnCode_t::RETCODE_OK)
      throw DdsError("cannot load Fast DDS profiles from '" + options_.profiles_file + "'");
  }
  fastdds::dds::DomainParticipantQos qos;
  if (factory->get_participant_qos_from_profile(options_.participant_profile, qos) != ReturnCode_t::RETCODE_OK)
    throw DdsError("no participant profile '" + options_.participant_profile + "' in '" + options_.profiles_file + "'");
  qos.name(options_.service_name);
  auto& discovery = qos.wire_protocol().builtin.discovery_config.discoveryProtocol;
  if (options_.listener && discovery == fastrtps::rtps::DiscoveryProtocol_t::CLIENT)
    discovery = fastrtps::rtps::DiscoveryProtocol_t::SUPER_CLIENT;
  socket_buffer_shortfall_ = shortfall_of(qos);
  const bool secure = apply_security(qos, options_);
  participant_ = factory->create_participant(options_.domain_id, qos, options_.listener,
                                             fastdds::dds::StatusMask::none());
  if (!participant_)
    throw DdsError("cannot create a DDS participant on domain " + std::to_string(options_.domain_id) +
                   (secure ? " (secured: are its certificate, permissions and governance signed by the folder's CAs, "
                             "its permissions' subject its certificate's, and all of them valid now?)"
                           : ""));
  publisher_ = participant_->create_publisher(fastdds::dds::PUBLISHER_QOS_DEFAULT);
  subscriber_ = participant_->create_subscriber(fastdds::dds::SUBSCRIBER_QOS_DEFAULT);
  if (!publisher_ || !subscriber_) {
    factory->delete_participant(participant_);
    throw DdsError("cannot create the DDS publisher and subscriber");
  }
}

Participant::~Participant() {
  participant_->delete_contained_entities();
  DomainParticipantFactory::get_instance()->delete_participant(participant_);
}

std::shared_ptr<EndpointCounters> Participant::register_counters(const std::string& topic, bool is_writer) {
  auto counters = std::make_shared<EndpointCounters>();
  counters->topic = topic;
  counters->is_writer = is_writer;
  std::lock_guard<std::mutex> lock(mutex_);
  counters_.push_back(counters);
  return counters;
}

std::vector<std::shared_ptr<const EndpointCounters>> Participant::counters() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return {counters_.begin(), counters_.end()};
}

fastdds::dds::Topic* Participant::topic_for(const std::string& topic, const std::string& type_name,
                                            std::unique_ptr<fastdds::dds::TopicDataType> type) {
  std::lock_guard<std::mutex> lock(mutex_);
  // One Topic per name per participant, shared by all its endpoints.
  if (auto* description = participant_->lookup_topicdescription(topic))
    return static_cast<fastdds::dds::Topic*>(description);
  type->auto_fill_type_object(false);
  // Type information only where the environment does not switch it off (see above).
  if (!type_information_enabled()) type->auto_fill_type_information(false);
  fastdds::dds::TypeSupport support(type.release());
  if (participant_->find_type(support.get_type_name()) == nullptr &&
      support.register_type(participant_) != ReturnCode_t::RETCODE_OK)
    throw DdsError("cannot register type " + type_name);
  auto* created = participant_->create_topic(topic, support.get_type_name(), fastdds::dds::TOPIC_QOS_DEFAULT);
  if (!created) throw DdsError("cannot create topic '" + topic + "' of type " + type_name);
  return created;
}

fastdds::dds::DataWriter* Participant::create_raw_writer(const std::string& topic, const std::string& type_name,
                                                         std::unique_ptr<fastdds::dds::TopicDataType> type,
                                                         QosClass qos) {
  auto* t = topic_for(topic, type_name, std::move(type));
  const std::string profile = std::string(qos_class_name(qos)) + ".writer";
  auto* writer = publisher_->create_datawriter_with_profile(t, profile);
  if (!writer) throw DdsError("cannot create a writer for '" + topic + "' with profile '" + profile + "'");
  return writer;
}

fastdds::dds::DataReader* Participant::create_raw_reader(const std::string& topic, const std::string& type_name,
                                                         std::unique_ptr<fastdds::dds::TopicDataType> type,
                                                         QosClass qos, fastdds::dds::DataReaderListener* listener) {
  auto* t = topic_for(topic, type_name, std::move(type));
  const std::string profile = std::string(qos_class_name(qos)) + ".reader";
  auto* reader = subscriber_->create_datareader_with_profile(t, profile, listener);
  if (!reader) throw DdsError("cannot create a reader for '" + topic + "' with profile '" + profile + "'");
  return reader;
}

void Participant::delete_writer(fastdds::dds::DataWriter* writer) { publisher_->delete_datawriter(writer); }

void Participant::delete_reader(fastdds::dds::DataReader* reader) {
  reader->set_listener(nullptr);
  subscriber_->delete_datareader(reader);
}

}  // namespace airhockey::dds
