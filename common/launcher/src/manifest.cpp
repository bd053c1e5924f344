#include "launcher/manifest.hpp"

#include <algorithm>
#include <set>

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
  if (entry.name.empty()) node.fail("name", "must not be empty");
  if (entry.executable.empty()) node.fail("executable", "must not be empty");
}

void read_config(config::Node& node, Manifest& manifest) {
  node.required("name", manifest.name);
  node.optional("log_dir", manifest.log_dir);
  node.optional("stop_timeout_s", manifest.stop_timeout_s, config::Range{0.1, 120.0});
  node.required("services", manifest.services);
  std::set<std::string> names;
  for (const auto& s : manifest.services)
    if (!names.insert(s.name).second) node.fail("services", "service name '" + s.name + "' is used twice");
}

Manifest load_manifest(const std::string& path) { return config::load_config_file<Manifest>(path); }

}  // namespace airhockey::launcher
