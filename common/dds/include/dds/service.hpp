#pragma once
// The pattern every service's main() follows:
//
//   struct MyConfig { std::optional<int> domain_id; ... };      // plain struct, defaults here
//   void read_config(config::Node& n, MyConfig& c);              // n.optional("domain_id", ...)
//   int main(int argc, char** argv) {
//     return dds::run_service<MyConfig>("my_service", argc, argv,
//         [](dds::ServiceContext& ctx, const MyConfig& cfg) { ...; ctx.shutdown.wait(); return 0; });
//   }
//
// run_service parses the common command line (--config, --domain, --dds-profiles, --log-level,
// --name), sets up logging and SIGINT/SIGTERM handling, loads and validates the config (an error
// names the file and key and exits with code 2), creates the participant from the XML profiles
// and starts the heartbeat. The body owns the service's logic and returns the exit code; an
// exception escaping it is logged and gives exit code 1.
#include <functional>
#include <memory>
#include <optional>
#include <string>

#include <CLI/CLI.hpp>

#include "config/config.hpp"
#include "dds/heartbeat.hpp"
#include "dds/participant.hpp"
#include "runtime/logging.hpp"
#include "runtime/service_options.hpp"
#include "runtime/shutdown.hpp"

namespace airhockey::dds {

struct ServiceContext {
  runtime::ShutdownSignal& shutdown;
  const runtime::ServiceOptions& options;
  Participant& participant;
  HeartbeatPublisher& heartbeat;
  std::string name;
  int domain_id;
};

/// Everything that does not depend on the config type (in service.cpp).
int run_service_impl(const std::string& default_name, int argc, char** argv, bool config_required,
                     const std::function<void(CLI::App&)>& add_options,
                     const std::function<std::optional<int>(const std::string& config_file)>& load_config,
                     const std::function<int(ServiceContext&)>& body,
                     fastdds::dds::DomainParticipantListener* listener = nullptr);

template <typename Config>
int run_service(const std::string& name, int argc, char** argv,
                const std::function<int(ServiceContext&, const Config&)>& body,
                const std::function<void(CLI::App&)>& add_options = {}, bool config_required = true,
                fastdds::dds::DomainParticipantListener* listener = nullptr) {
  Config config{};
  return run_service_impl(
      name, argc, argv, config_required, add_options,
      [&config](const std::string& file) -> std::optional<int> {
        if (!file.empty()) config = config::load_config_file<Config>(file);
        return config.domain_id;
      },
      [&](ServiceContext& ctx) { return body(ctx, config); }, listener);
}

}  // namespace airhockey::dds
