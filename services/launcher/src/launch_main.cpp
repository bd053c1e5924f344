// airhockey-launch (also `airhockey launch`): starts the services of a manifest that belong to
// this host, supervises them (restart policy, one log file each), and stops them all on Ctrl-C,
// SIGTERM, or after --duration-s. After stopping, the Fast DDS shared-memory files that killed
// services left behind are removed (launcher/shm_cleanup.hpp). That runs only once every service
// has stopped: `fastdds shm clean` run beside live participants was seen to take their lock
// files, after which they leave their port files behind at exit.
//
//   airhockey launch MANIFEST [--domain N] [--log-dir DIR] [--host NAME] [--dds-profiles XML]
//                             [--dds-security DIR] [--duration-s S] [--status-after-s S]
//
// --dds-security DIR (or $AIRHOCKEY_DDS_SECURITY_DIR) runs every service secured (DDS Security,
// docs/deployment.md): the lab's security folder for each, each one's participant profile
// replaced by its ".secure" twin, and the entries with `when_secured: skip` left out.
//
// On a lab of several hosts every machine runs the same manifest with its own --host (default:
// the machine's host name): it starts the entries whose `hosts:` name that host (and those with
// no `hosts:`). A --host the manifest's `hosts:` list does not name is an error (exit 2).
// A manifest with `clean_shared_memory: false` (UDP-only profiles: nothing in /dev/shm) skips
// the clean-up.
#include <unistd.h>

#include <filesystem>
#include <iostream>

#include <CLI/CLI.hpp>

#include "launcher/shm_cleanup.hpp"
#include "launcher/supervisor.hpp"
#include "runtime/service_options.hpp"
#include "runtime/shutdown.hpp"
#include "runtime/time.hpp"

namespace {

using namespace airhockey;
namespace fs = std::filesystem;

void log_line(const std::string& line) {
  const std::int64_t ns = runtime::wall_ns();
  const std::time_t t = static_cast<std::time_t>(ns / runtime::kNsPerSecond);
  char stamp[32];
  std::strftime(stamp, sizeof(stamp), "%H:%M:%S", std::localtime(&t));
  std::cout << stamp << " [launch] " << line << std::endl;
}

}  // namespace

int main(int argc, char** argv) {
  runtime::ShutdownSignal shutdown;
  std::string manifest_path;
  std::optional<int> domain;
  std::string log_dir;
  std::string host = runtime::host_name();
  double duration_s = 0.0;
  double status_after_s = 0.0;
  std::string dds_profiles;
  std::string dds_security;

  CLI::App app{"Start and supervise the services of a launch manifest"};
  app.add_option("manifest", manifest_path, "launch manifest (YAML)")->required()->check(CLI::ExistingFile);
  app.add_option("-d,--domain", domain, "DDS domain id passed to every service")->check(CLI::Range(0, 232));
  app.add_option("--log-dir", log_dir, "folder for the services' log files (default: the manifest's)");
  app.add_option("--host", host, "host name that selects the manifest's entries (default: this host)");
  app.add_option("--dds-profiles", dds_profiles, "Fast DDS profiles for every child (default: the manifest's dds_profiles)")
      ->check(CLI::ExistingFile);
  app.add_option("--dds-security", dds_security,
                 "DDS Security folder (deploy/security/make-pki.sh): every service secured, its profile's .secure twin "
                 "(default: $AIRHOCKEY_DDS_SECURITY_DIR, as the systemd units set it)")
      ->envname("AIRHOCKEY_DDS_SECURITY_DIR")
      ->check(CLI::ExistingDirectory);
  app.add_option("--duration-s", duration_s, "stop everything after this long (0: run until Ctrl-C)")
      ->check(CLI::Range(0.0, 1e7));
  app.add_option("--status-after-s", status_after_s, "run `airhockey status` once after this long (0: never)")
      ->check(CLI::Range(0.0, 1e7));
  CLI11_PARSE(app, argc, argv);

  launcher::Manifest manifest;
  try {
    manifest = launcher::load_manifest(manifest_path);
  } catch (const config::ConfigError& e) {
    std::cerr << "configuration error: " << e.what() << "\n";
    return 2;
  }
  if (!log_dir.empty()) manifest.log_dir = log_dir;
  try {
    launcher::check_host(manifest, host);
  } catch (const std::invalid_argument& e) {
    std::cerr << "configuration error: " << manifest_path << ": " << e.what() << "\n";
    return 2;
  }

  launcher::SupervisorOptions options;
  options.host = host;
  options.config_root = runtime::source_dir();
  options.dds_profiles = dds_profiles;
  options.dds_security_dir = dds_security.empty() ? "" : fs::absolute(dds_security).string();
  if (domain) {
    options.extra_args = {"--domain", std::to_string(*domain)};
    options.extra_env = {"AIRHOCKEY_DOMAIN_ID=" + std::to_string(*domain)};
  }
  launcher::Supervisor supervisor(manifest, options, log_line);
  std::string names;
  for (const auto& s : supervisor.status()) names += (names.empty() ? "" : " ") + s.name;
  log_line("manifest '" + manifest.name + "': " + std::to_string(supervisor.status().size()) +
           " services for host " + host + " (" + names + "), logs in " + fs::absolute(manifest.log_dir).string() +
           (supervisor.dds_profiles().empty() ? "" : ", DDS profiles " + supervisor.dds_profiles()));
  try {
    supervisor.start_all();
  } catch (const std::exception& e) {
    log_line(std::string("cannot start: ") + e.what());
    supervisor.stop_all();
    return 1;
  }

  const std::int64_t start = runtime::monotonic_ns();
  bool status_done = status_after_s <= 0.0;
  int exit_code = 0;
  while (!shutdown.wait_for(std::chrono::milliseconds(100))) {
    supervisor.poll();
    const double elapsed = runtime::ns_to_s(runtime::monotonic_ns() - start);
    if (!status_done && elapsed >= status_after_s) {
      status_done = true;
      std::vector<std::string> argv_status{launcher::find_executable("airhockey-status")};
      if (domain) argv_status.insert(argv_status.end(), {"--domain", std::to_string(*domain)});
      std::string participant = manifest.dds_participant;
      if (!options.dds_security_dir.empty()) participant = launcher::secure_participant_profile(participant);
      if (!participant.empty()) argv_status.insert(argv_status.end(), {"--dds-participant", participant});
      if (!options.dds_security_dir.empty())
        argv_status.insert(argv_status.end(), {"--dds-security", options.dds_security_dir});
      for (const auto& s : supervisor.status())
        if (s.service_options) argv_status.insert(argv_status.end(), {"--expect", s.name});
      launcher::Process status = launcher::Process::start(argv_status, "", supervisor.child_env());
      const auto result = status.wait_for(std::chrono::seconds(30));
      if (!result || !result->success()) exit_code = 3;
    }
    if (duration_s > 0.0 && elapsed >= duration_s) break;
  }
  log_line(shutdown.requested() ? "shutdown requested, stopping all services" : "duration reached, stopping all services");
  supervisor.stop_all();
  int domain_id = 0;
  try {
    runtime::ServiceOptions resolved;
    resolved.domain_id = domain;
    domain_id = runtime::resolve_domain_id(resolved);
  } catch (const std::exception&) {
  }
  if (manifest.clean_shared_memory)
    for (const auto& name : launcher::clean_shared_memory(domain_id)) log_line("removed stale /dev/shm/" + name);
  for (const auto& s : supervisor.status())
    if (s.gave_up && s.last_exit && !s.last_exit->success()) exit_code = exit_code ? exit_code : 4;
  log_line("all services stopped");
  return exit_code;
}
