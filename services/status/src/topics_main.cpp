// airhockey-topics (also `airhockey topics`): every topic on the domain, like `ros2 topic list
// -v`: its type, the QoS class its endpoints have, and each writer and reader with its service
// and host, whatever its vendor. What Fast DDS discovery reports (participants, publications,
// subscriptions) goes into health::TopicGraph; hosts come from the services' heartbeats, else the
// participant's announced address.
//
//   airhockey topics [--domain N] [--listen-s 3]
//
// Exit code 0 when it found at least one topic, 1 otherwise.
#include <unistd.h>

#include <iostream>
#include <mutex>
#include <sstream>

#include <fastdds/rtps/participant/ParticipantDiscoveryInfo.h>
#include <fastdds/rtps/reader/ReaderDiscoveryInfo.h>
#include <fastdds/rtps/writer/WriterDiscoveryInfo.h>
#include <fastrtps/utils/IPLocator.h>

#include "dds/service.hpp"
#include "health/topic_graph.hpp"

namespace airhockey::status {

struct TopicsConfig {
  std::optional<int> domain_id;
};
void read_config(config::Node& n, TopicsConfig& c) { n.optional("domain_id", c.domain_id, config::Range{0, 232}); }

double listen_s = 3.0;

template <typename T>
std::string text(const T& v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

/// Discovery into the topic graph (on Fast DDS's threads).
class DiscoveryListener : public eprosima::fastdds::dds::DomainParticipantListener {
 public:
  void on_participant_discovery(eprosima::fastdds::dds::DomainParticipant*, eprosima::fastrtps::rtps::ParticipantDiscoveryInfo&& info) override {
    using S = eprosima::fastrtps::rtps::ParticipantDiscoveryInfo;
    const std::string guid = text(info.info.m_guid.guidPrefix);
    std::lock_guard<std::mutex> lock(mutex);
    if (info.status == S::REMOVED_PARTICIPANT || info.status == S::DROPPED_PARTICIPANT) {
      graph.remove_participant(guid);
      return;
    }
    health::DiscoveredParticipant p;
    p.guid = guid;
    p.name = info.info.m_participantName.to_string();
    for (const auto& l : info.info.default_locators.unicast)
      if (l.kind == LOCATOR_KIND_UDPv4 && p.address.empty()) p.address = eprosima::fastrtps::rtps::IPLocator::toIPv4string(l);
    for (const auto& l : info.info.metatraffic_locators.unicast)
      if (l.kind == LOCATOR_KIND_UDPv4 && p.address.empty()) p.address = eprosima::fastrtps::rtps::IPLocator::toIPv4string(l);
    graph.add_participant(p);
  }
  void on_subscriber_discovery(eprosima::fastdds::dds::DomainParticipant*, eprosima::fastrtps::rtps::ReaderDiscoveryInfo&& info) override {
    using S = eprosima::fastrtps::rtps::ReaderDiscoveryInfo;
    const auto& d = info.info;
    std::lock_guard<std::mutex> lock(mutex);
    if (info.status == S::REMOVED_READER) {
      graph.remove_endpoint(text(d.guid()));
      return;
    }
    graph.add_endpoint({text(d.guid()), text(d.guid().guidPrefix), d.topicName().to_string(), d.typeName().to_string(),
                        false, d.m_qos.m_reliability.kind == eprosima::fastdds::dds::RELIABLE_RELIABILITY_QOS,
                        d.m_qos.m_durability.kind == eprosima::fastdds::dds::TRANSIENT_LOCAL_DURABILITY_QOS});
  }
  void on_publisher_discovery(eprosima::fastdds::dds::DomainParticipant*, eprosima::fastrtps::rtps::WriterDiscoveryInfo&& info) override {
    using S = eprosima::fastrtps::rtps::WriterDiscoveryInfo;
    const auto& d = info.info;
    std::lock_guard<std::mutex> lock(mutex);
    if (info.status == S::REMOVED_WRITER) {
      graph.remove_endpoint(text(d.guid()));
      return;
    }
    graph.add_endpoint({text(d.guid()), text(d.guid().guidPrefix), d.topicName().to_string(), d.typeName().to_string(),
                        true, d.m_qos.m_reliability.kind == eprosima::fastdds::dds::RELIABLE_RELIABILITY_QOS,
                        d.m_qos.m_durability.kind == eprosima::fastdds::dds::TRANSIENT_LOCAL_DURABILITY_QOS});
  }

  std::mutex mutex;
  health::TopicGraph graph;
};

DiscoveryListener listener;

int run(dds::ServiceContext& ctx, const TopicsConfig&) {
  std::mutex mutex;
  std::map<std::string, std::string> hosts;  // service -> host, from the heartbeats
  const auto self = static_cast<std::uint32_t>(getpid());
  auto reader = ctx.participant.create_reader(dds::topics::kHeartbeat, [&](const msgs::Heartbeat& hb) {
    if (hb.pid() == self) return;
    std::lock_guard<std::mutex> lock(mutex);
    hosts[hb.service().to_string()] = hb.host().to_string();
  });
  ctx.heartbeat.set_state(msgs::SERVICE_RUNNING, "topics client");
  if (ctx.shutdown.wait_for(std::chrono::milliseconds(static_cast<int>(listen_s * 1000)))) return 130;
  std::map<std::string, std::string> expected;
  dds::for_each_topic([&](const auto& spec) { expected[spec.name] = dds::qos_class_name(spec.qos); });
  std::string table;
  std::size_t rows = 0;
  {
    std::lock_guard<std::mutex> lock_hosts(mutex);
    std::lock_guard<std::mutex> lock_graph(listener.mutex);
    listener.graph.remove_participant(text(ctx.participant.native()->guid().guidPrefix));
    rows = listener.graph.rows({}).size();
    table = listener.graph.format(
        [&](const std::string& name) {
          const auto it = hosts.find(name);
          return it == hosts.end() ? std::string() : it->second;
        },
        [&](const std::string& topic) {
          const auto it = expected.find(topic);
          return it == expected.end() ? std::string() : it->second;
        });
  }
  std::cout << "domain " << ctx.domain_id << " (this command's own participant left out)\n" << table << std::flush;
  return rows > 0 ? 0 : 1;
}

}  // namespace airhockey::status

int main(int argc, char** argv) {
  using namespace airhockey::status;
  return airhockey::dds::run_service<TopicsConfig>(
      "topics", argc, argv, run,
      [](CLI::App& app) {
        app.add_option("--listen-s", listen_s, "how long to listen to discovery before printing")->check(CLI::Range(0.5, 60.0));
      },
      /*config_required=*/false, &listener);
}
