#pragma once
// A launch manifest: which services to start on this host, with which config, and how to
// supervise them. Loaded from YAML (see configs/launch/*.yaml):
//
//   name: demo
//   log_dir: logs/demo            # relative to the working directory; one <service>.log each
//   stop_timeout_s: 5.0           # SIGTERM, then SIGKILL after this long
//   services:
//     - name: health
//       executable: airhockey-health   # bare names are looked up in the build's bin folder
//       config: configs/health.yaml    # passed as --config; relative to the repository root
//       args: []
//       restart: on-failure            # never | on-failure | always
//       max_restarts: 5
//       restart_delay_s: 1.0
//       hosts: []                      # empty: every host; else only on these host names
#include <string>
#include <vector>

#include "config/config.hpp"

namespace airhockey::launcher {

enum class RestartPolicy { kNever, kOnFailure, kAlways };

struct ServiceEntry {
  std::string name;
  std::string executable;
  std::string config;  ///< empty: no --config argument
  std::vector<std::string> args;
  std::string restart = "on-failure";
  int max_restarts = 5;
  double restart_delay_s = 1.0;
  std::vector<std::string> hosts;

  RestartPolicy restart_policy() const;
  bool runs_on(const std::string& host) const;
};

struct Manifest {
  std::string name;
  std::string log_dir = "logs";
  double stop_timeout_s = 5.0;
  std::vector<ServiceEntry> services;
};

void read_config(config::Node& node, ServiceEntry& entry);
void read_config(config::Node& node, Manifest& manifest);

/// Loads and validates a manifest (unique service names, executables named); ConfigError on
/// any problem.
Manifest load_manifest(const std::string& path);

}  // namespace airhockey::launcher
