#include "runtime/service_options.hpp"

#include <unistd.h>

#include <cstdlib>
#include <stdexcept>

#include <CLI/CLI.hpp>

#include "config/data_root.hpp"

namespace airhockey::runtime {

void add_service_options(CLI::App& app, ServiceOptions& options, bool config_required) {
  auto* config = app.add_option("-c,--config", options.config_file, "service configuration (YAML)");
  if (config_required) config->required();
  config->check(CLI::ExistingFile);
  app.add_option("-d,--domain", options.domain_id,
                 "DDS domain id (default: $AIRHOCKEY_DOMAIN_ID, then the config, then 0)")
      ->check(CLI::Range(0, kMaxDomainId));
  app.add_option("--dds-profiles", options.dds_profiles_file,
                 "Fast DDS XML profiles (default: $AIRHOCKEY_DDS_PROFILES, then configs/dds/profiles.xml)")
      ->check(CLI::ExistingFile);
  app.add_option("--dds-participant", options.dds_participant_profile,
                 "participant profile of the XML file (airhockey.participant | airhockey.participant.udp | ....secure)");
  app.add_option("--dds-security", options.dds_security_dir,
                 "DDS Security folder (make-pki.sh), with a secure participant profile (default: "
                 "$AIRHOCKEY_DDS_SECURITY_DIR)")
      ->check(CLI::ExistingDirectory);
  app.add_option("--dds-identity", options.dds_identity,
                 "DDS Security identity (default: $AIRHOCKEY_DDS_IDENTITY, then the program's own)");
  app.add_option("--log-level", options.log_level, "trace, debug, info, warn, error")
      ->check(CLI::IsMember({"trace", "debug", "info", "warn", "error", "critical", "off"}));
  app.add_option("--name", options.name, "instance name shown by `airhockey status`");
  app.add_option("--realtime-priority", options.realtime_priority,
                 "SCHED_FIFO priority of every thread of the service (1..99; 0: normal scheduling)")
      ->check(CLI::Range(0, 99));
}

int resolve_domain_id(const ServiceOptions& options, std::optional<int> from_config) {
  int domain = 0;
  if (options.domain_id) {
    domain = *options.domain_id;
  } else if (const char* env = std::getenv("AIRHOCKEY_DOMAIN_ID"); env && *env) {
    std::size_t used = 0;
    try {
      domain = std::stoi(env, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used == 0 || env[used] != '\0')
      throw std::invalid_argument(std::string("AIRHOCKEY_DOMAIN_ID is not an integer: '") + env + "'");
  } else if (from_config) {
    domain = *from_config;
  }
  if (domain < 0 || domain > kMaxDomainId)
    throw std::invalid_argument("DDS domain id " + std::to_string(domain) + " is outside [0, 232]");
  return domain;
}

std::string source_dir() { return config::data_root(); }

std::string resolve_dds_profiles(const ServiceOptions& options) {
  if (!options.dds_profiles_file.empty()) return options.dds_profiles_file;
  if (const char* env = std::getenv("AIRHOCKEY_DDS_PROFILES"); env && *env) return env;
  return source_dir() + "/configs/dds/profiles.xml";
}

std::string host_name() {
  char buffer[256] = {};
  if (gethostname(buffer, sizeof(buffer) - 1) != 0) return "unknown";
  return buffer;
}

}  // namespace airhockey::runtime
