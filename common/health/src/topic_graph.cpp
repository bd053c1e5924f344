#include "health/topic_graph.hpp"

#include <algorithm>
#include <cstdio>
#include <set>

namespace airhockey::health {

std::string qos_class_of(bool reliable, bool transient_local) {
  if (!reliable) return transient_local ? "best_effort_transient_local" : "sensor_stream";
  return transient_local ? "latched_state" : "reliable";
}

void TopicGraph::add_participant(const DiscoveredParticipant& p) { participants_[p.guid] = p; }

void TopicGraph::remove_participant(const std::string& guid) {
  participants_.erase(guid);
  for (auto it = endpoints_.begin(); it != endpoints_.end();)
    it = it->second.participant_guid == guid ? endpoints_.erase(it) : std::next(it);
}

void TopicGraph::add_endpoint(const DiscoveredEndpoint& e) { endpoints_[e.guid] = e; }

void TopicGraph::remove_endpoint(const std::string& guid) { endpoints_.erase(guid); }

std::vector<TopicGraph::TopicRow> TopicGraph::rows(const std::function<std::string(const std::string&)>& host_of) const {
  std::map<std::string, TopicRow> by_topic;
  std::map<std::string, std::set<std::string>> classes;
  for (const auto& [guid, e] : endpoints_) {
    TopicRow& row = by_topic[e.topic];
    row.topic = e.topic;
    if (row.type.empty()) row.type = e.type;
    std::string name = "?", host;
    if (const auto p = participants_.find(e.participant_guid); p != participants_.end()) {
      name = p->second.name.empty() ? "(unnamed)" : p->second.name;
      host = host_of ? host_of(p->second.name) : "";
      if (host.empty()) host = p->second.address;
    }
    (e.is_writer ? row.writers : row.readers).push_back(host.empty() ? name : name + "@" + host);
    classes[e.topic].insert(qos_class_of(e.reliable, e.transient_local));
  }
  std::vector<TopicRow> out;
  for (auto& [topic, row] : by_topic) {
    std::sort(row.writers.begin(), row.writers.end());
    std::sort(row.readers.begin(), row.readers.end());
    const auto& c = classes[topic];
    row.qos_mixed = c.size() > 1;
    row.qos_class = *c.begin();
    out.push_back(row);
  }
  return out;
}

std::string TopicGraph::format(const std::function<std::string(const std::string&)>& host_of,
                               const std::function<std::string(const std::string&)>& expected_class) const {
  std::string out;
  char line[1024];
  std::snprintf(line, sizeof line, "%-42s %-38s %-14s %7s %7s\n", "TOPIC", "TYPE", "QOS", "WRITERS", "READERS");
  out += line;
  for (const auto& row : rows(host_of)) {
    const std::string expected = expected_class ? expected_class(row.topic) : "";
    std::string shown = row.qos_class;
    std::string note;
    if (row.qos_mixed) note = "  (endpoints differ in QoS)";
    if (shown == "reliable" && (expected == "command" || expected == "event")) shown = expected;
    else if (!expected.empty() && shown != expected) note += "  (the table says " + expected + ")";
    if (expected.empty()) note += "  (not in the system's topic table)";
    std::snprintf(line, sizeof line, "%-42s %-38s %-14s %7zu %7zu%s\n", row.topic.c_str(), row.type.c_str(),
                  shown.c_str(), row.writers.size(), row.readers.size(), note.c_str());
    out += line;
    for (const auto& w : row.writers) out += "    writer " + w + "\n";
    for (const auto& r : row.readers) out += "    reader " + r + "\n";
  }
  return out;
}

}  // namespace airhockey::health
