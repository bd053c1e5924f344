#include "launcher/manifest.hpp"

#include <algorithm>
#include <set>
#include <stdexcept>

namespace airhockey::launcher {

RestartPolicy ServiceEntry::restart_policy() const {
  if (restart == "never") return RestartPolicy::kNever;
  if (restart == "always") return RestartPolicy::kAlways;
  return RestartPolicy::kOnFailure;
}

bool ServiceEntry::runs_on(const std::string& host) const {
  return hosts.empty() || std::find(hosts.begin(), hosts.end(), host) != hosts.end();
}

void read_config(config::Node& node, ServiceEntry& entry) {
  node.required("name", entry.name);
  node.required("executable", entry.executable);
  node.optional("config", entry.config);
  node.optional("args", entry.args);
  node.optional("restart", entry.restart, config::OneOf{{"never", "on-failure", "always"}});
  node.optional("max_restarts", entry.max_restarts, config::Range{0, 1000});
  node.optional("restart_delay_s", entry.restart_delay_s, config::Range{0.0, 600.0});
  node.optional("hosts", entry.hosts);
  node.optional("service_options", entry.service_options);
  node.optional("when_secured", entry.when_secured, config::OneOf{{"run", "skip"}});
  if (entry.name.empty()) node.fail("name", "must not be empty");
  if (entry.executable.empty()) node.fail("executable", "must not be empty");
}

void read_config(config::Node& node, Manifest& manifest) {
  node.required("name", manifest.name);
  node.optional("log_dir", manifest.log_dir);
  node.optional("stop_timeout_s", manifest.stop_timeout_s, config::Range{0.1, 120.0});
  node.optional("hosts", manifest.hosts);
  node.optional("dds_profiles", manifest.dds_profiles);
  node.optional("dds_participant", manifest.dds_participant);
  node.optional("clean_shared_memory", manifest.clean_shared_memory);
  node.required("services", manifest.services);
  std::set<std::string> names;
  for (const auto& s : manifest.services)
    if (!names.insert(s.name).second) node.fail("services", "service name '" + s.name + "' is used twice");
  std::set<std::string> hosts;
  for (const auto& h : manifest.hosts) {
    if (h.empty()) node.fail("hosts", "a host name must not be empty");
    if (!hosts.insert(h).second) node.fail("hosts", "host '" + h + "' is listed twice");
  }
  if (!hosts.empty()) {
    for (const auto& s : manifest.services)
      for (const auto& h : s.hosts)
        if (!hosts.count(h))
          node.fail("services", "service '" + s.name + "' names host '" + h + "', which is not in the manifest's hosts");
  }
}

std::vector<ServiceEntry> Manifest::services_on(const std::string& host) const {
  std::vector<ServiceEntry> out;
  for (const auto& s : services)
    if (s.runs_on(host)) out.push_back(s);
  return out;
}

void check_host(const Manifest& manifest, const std::string& host) {
  if (manifest.hosts.empty() || std::find(manifest.hosts.begin(), manifest.hosts.end(), host) != manifest.hosts.end())
    return;
  std::string list;
  for (const auto& h : manifest.hosts) list += (list.empty() ? "" : ", ") + h;
  throw std::invalid_argument("host '" + host + "' is not one of the hosts of manifest '" + manifest.name + "' (" + list + ")");
}

Manifest load_manifest(const std::string& path) { return config::load_config_file<Manifest>(path); }

}  // namespace airhockey::launcher
