#pragma once
// What `airhockey topics` shows, knowing nothing of DDS: the participants and endpoints that
// discovery reported, grouped by topic, with each endpoint's service and host and the QoS class
// its reliability and durability amount to.
#include <functional>
#include <map>
#include <string>
#include <vector>

namespace airhockey::health {

struct DiscoveredParticipant {
  std::string guid;     ///< its GUID prefix, as text
  std::string name;     ///< the participant's name: our services use their service name
  std::string address;  ///< a unicast address it announced ("" if none)
};

struct DiscoveredEndpoint {
  std::string guid;
  std::string participant_guid;
  std::string topic;
  std::string type;
  bool is_writer = false;
  bool reliable = false;
  bool transient_local = false;
};

/// "sensor_stream" (best effort, volatile), "latched_state" (reliable, transient local),
/// "reliable" (reliable, volatile: `command` or `event`, which differ only in history), or
/// "best_effort_transient_local" (none of ours).
std::string qos_class_of(bool reliable, bool transient_local);

class TopicGraph {
 public:
  void add_participant(const DiscoveredParticipant& p);
  /// Removes the participant and every endpoint of it.
  void remove_participant(const std::string& guid);
  void add_endpoint(const DiscoveredEndpoint& e);  ///< replaces one with the same guid
  void remove_endpoint(const std::string& guid);

  struct TopicRow {
    std::string topic, type, qos_class;
    std::vector<std::string> writers, readers;  ///< "service@host"
    bool qos_mixed = false;                     ///< endpoints of the topic differ in class
  };
  /// One row per topic, by name. `host_of(participant name)` gives a host (e.g. from the
  /// services' heartbeats); "" falls back to the participant's address.
  std::vector<TopicRow> rows(const std::function<std::string(const std::string&)>& host_of) const;

  /// The table: TOPIC TYPE QOS WRITERS READERS, then an indented line per endpoint.
  /// `expected_class(topic)` ("" if unknown) adds a warning when the QoS differs from it; a
  /// reliable row whose expected class is command or event is shown with that name.
  std::string format(const std::function<std::string(const std::string&)>& host_of,
                     const std::function<std::string(const std::string&)>& expected_class) const;

  std::size_t participants() const { return participants_.size(); }
  std::size_t endpoints() const { return endpoints_.size(); }

 private:
  std::map<std::string, DiscoveredParticipant> participants_;
  std::map<std::string, DiscoveredEndpoint> endpoints_;
};

}  // namespace airhockey::health
