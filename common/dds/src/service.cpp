#include "dds/service.hpp"

#include <unistd.h>

#include <cstdlib>
#include <iostream>

#include "dds/access.hpp"
#include "runtime/realtime.hpp"

namespace airhockey::dds {

int run_service_impl(const std::string& default_name, int argc, char** argv, bool config_required,
                     const std::function<void(CLI::App&)>& add_options,
                     const std::function<std::optional<int>(const std::string& config_file)>& load_config,
                     const std::function<int(ServiceContext&)>& body,
                     fastdds::dds::DomainParticipantListener* listener) {
  // Before any thread exists, so that every thread inherits the blocked signals.
  runtime::ShutdownSignal shutdown;
  runtime::ServiceOptions options;
  CLI::App app{"airhockey service: " + default_name};
  runtime::add_service_options(app, options, config_required);
  if (add_options) add_options(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  const std::string name = options.name.empty() ? default_name : options.name;
  try {
    runtime::init_logging(name, options.log_level);
  } catch (const std::exception& e) {
    std::cerr << e.what() << "\n";
    return 2;
  }

  std::optional<int> config_domain;
  try {
    config_domain = load_config(options.config_file);
  } catch (const config::ConfigError& e) {
    spdlog::critical("configuration error: {}", e.what());
    return 2;
  }

  int domain_id = 0;
  try {
    domain_id = runtime::resolve_domain_id(options, config_domain);
  } catch (const std::exception& e) {
    spdlog::critical("{}", e.what());
    return 2;
  }

  // Before the participant, so that Fast DDS's threads inherit it.
  if (options.realtime_priority > 0) {
    const std::string refused = runtime::set_realtime_priority(options.realtime_priority);
    if (refused.empty()) spdlog::info("{}: every thread SCHED_FIFO priority {}", name, options.realtime_priority);
    else spdlog::warn("{}: {}; running with normal scheduling", name, refused);
  }

  try {
    ParticipantOptions participant_options;
    participant_options.domain_id = domain_id;
    participant_options.profiles_file = runtime::resolve_dds_profiles(options);
    participant_options.participant_profile = options.dds_participant_profile;
    participant_options.service_name = name;
    participant_options.security_dir = options.dds_security_dir;
    participant_options.security_identity = options.dds_identity;
    // An instance name (--name) keeps its program's identity.
    if (participant_options.security_identity.empty() && std::getenv("AIRHOCKEY_DDS_IDENTITY") == nullptr)
      if (const auto* id = access::identity_of_program(default_name)) participant_options.security_identity = id->name;
    participant_options.listener = listener;
    Participant participant(participant_options);
    HeartbeatPublisher heartbeat(participant, runtime::host_name());
    spdlog::info("{} started on domain {} (pid {}, profiles {}, participant {})", name, domain_id, getpid(),
                 participant_options.profiles_file, participant_options.participant_profile);
    if (!participant.socket_buffer_shortfall().empty()) spdlog::warn("{}", participant.socket_buffer_shortfall());
    ServiceContext ctx{shutdown, options, participant, heartbeat, name, domain_id};
    const int code = body(ctx);
    spdlog::info("{} stopped (exit code {})", name, code);
    spdlog::default_logger()->flush();
    return code;
  } catch (const std::exception& e) {
    spdlog::critical("{} failed: {}", name, e.what());
    spdlog::default_logger()->flush();
    return 1;
  }
}

}  // namespace airhockey::dds
