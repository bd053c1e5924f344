#pragma once
// A launch manifest: which services to start on this host, with which config, and how to
// supervise them. Loaded from YAML (see configs/launch/*.yaml):
//
//   name: demo
//   log_dir: logs/demo            # relative to the working directory; one <service>.log each
//   stop_timeout_s: 5.0           # SIGTERM, then SIGKILL after this long
//   hosts: [robot, vision]        # optional: the host names entries and --host may use
//   dds_profiles: configs/dds/profiles.xml   # optional: AIRHOCKEY_DDS_PROFILES of every child
//   dds_participant: airhockey.participant.lab  # optional: --dds-participant of every service
//   clean_shared_memory: true     # after stopping, remove what killed services left in /dev/shm
//   services:
//     - name: health
//       executable: airhockey-health   # bare names are looked up in the build's bin folder
//       config: configs/health.yaml    # passed as --config; relative to the repository root
//       args: []
//       restart: on-failure            # never | on-failure | always
//       max_restarts: 5
//       restart_delay_s: 1.0
//       hosts: []                      # empty: every host; else only on these host names
//       service_options: true          # false: a program that is no airhockey service (the
//                                      # discovery server) gets no --domain / --dds-participant
//       when_secured: run              # run | skip: skip leaves it out of a secured launch
//                                      # (--dds-security): lab.yaml's discovery servers, which
//                                      # Fast DDS 2.9.1 cannot secure
//
// In `args`, "{root}" stands for the configuration root (the repository, or the installed
// share folder) and "{dds_profiles}" for the resolved Fast DDS profiles file.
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
  bool service_options = true;
  std::string when_secured = "run";  ///< "run" | "skip": left out when the set runs secured

  RestartPolicy restart_policy() const;
  bool runs_on(const std::string& host) const;
};

struct Manifest {
  std::string name;
  std::string log_dir = "logs";
  double stop_timeout_s = 5.0;
  std::vector<std::string> hosts;   ///< empty: any host name
  std::string dds_profiles;         ///< empty: the services' own default
  std::string dds_participant;      ///< empty: the services' own default
  bool clean_shared_memory = true;
  std::vector<ServiceEntry> services;

  /// The entries that run on `host`, in manifest order.
  std::vector<ServiceEntry> services_on(const std::string& host) const;
};

void read_config(config::Node& node, ServiceEntry& entry);
void read_config(config::Node& node, Manifest& manifest);

/// Loads and validates a manifest (unique service names, executables named); ConfigError on
/// any problem.
Manifest load_manifest(const std::string& path);

/// Throws std::invalid_argument naming the manifest's hosts if the manifest lists hosts and
/// `host` is not one of them (a typo in `--host` would otherwise start nothing, silently).
void check_host(const Manifest& manifest, const std::string& host);

}  // namespace airhockey::launcher
