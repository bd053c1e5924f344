#pragma once
// The command line every service takes, and the resolution of the DDS settings.
//
//   <service> --config FILE [--domain N] [--dds-profiles FILE] [--dds-participant PROFILE]
//             [--dds-security DIR] [--dds-identity NAME] [--log-level LEVEL] [--name NAME]
//             [--realtime-priority P]
//
// Domain id: --domain, else the AIRHOCKEY_DOMAIN_ID environment variable, else the config
// file's value, else 0. Profiles: --dds-profiles, else AIRHOCKEY_DDS_PROFILES, else the
// repository's configs/dds/profiles.xml.
#include <optional>
#include <string>

namespace CLI {
class App;
}

namespace airhockey::runtime {

struct ServiceOptions {
  std::string config_file;
  std::optional<int> domain_id;
  std::string dds_profiles_file;
  /// The participant profile of the XML file: "airhockey.participant" (shared memory and UDP) or
  /// "airhockey.participant.udp" (UDP only: services that exchange no large samples).
  std::string dds_participant_profile = "airhockey.participant";
  /// DDS Security, with a secure participant profile: the lab's security folder and this
  /// process's identity (empty: the environment, then the program's own; dds/access.hpp).
  std::string dds_security_dir;
  std::string dds_identity;
  std::string log_level = "info";
  std::string name;  ///< instance name; defaults to the service's own name
  /// SCHED_FIFO priority for the service's threads (runtime/realtime.hpp), 1..99; 0: normal
  /// scheduling. The robot PC's services in the lab manifest run with it.
  int realtime_priority = 0;
};

/// Adds the common options to `app`. `config_required` makes --config mandatory.
void add_service_options(CLI::App& app, ServiceOptions& options, bool config_required = true);

constexpr int kMaxDomainId = 232;

/// Resolves the domain id as documented above; throws std::invalid_argument if out of [0, 232]
/// or if the environment variable is not an integer.
int resolve_domain_id(const ServiceOptions& options, std::optional<int> from_config = std::nullopt);

/// Resolves the XML profiles file as documented above.
std::string resolve_dds_profiles(const ServiceOptions& options);

/// The repository's root, for default config paths: config::data_root() (AIRHOCKEY_SOURCE_DIR
/// overrides; an installed package's share/airhockey).
std::string source_dir();

/// This host's name.
std::string host_name();

}  // namespace airhockey::runtime
