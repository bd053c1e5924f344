#pragma once
// Starts the services of a manifest that run on this host and keeps them running according to
// their restart policy, until stop_all().
#include <chrono>
#include <functional>
#include <string>
#include <vector>

#include "launcher/manifest.hpp"
#include "launcher/process.hpp"

namespace airhockey::launcher {

struct SupervisorOptions {
  std::string host;                      ///< this host's name (which entries to start)
  std::string config_root;               ///< relative config paths are resolved against this
  std::vector<std::string> extra_args;   ///< appended to every service (e.g. --domain 17), not to
                                         ///< entries with service_options: false
  std::vector<std::string> extra_env;    ///< KEY=VALUE for every child
  std::string dds_profiles;              ///< overrides the manifest's dds_profiles (empty: keep)
  /// DDS Security for every service (empty: none): the lab's security folder
  /// (deploy/security/make-pki.sh), passed as --dds-security, and every service's participant
  /// profile (its own, the manifest's, or airhockey.participant) replaced by its secured twin
  /// "<profile>.secure" (configs/dds/profiles.xml). Entries with service_options: false run as
  /// they are.
  std::string dds_security_dir;
};

/// The secured twin of a participant profile: "<profile>.secure" (unchanged if it is one already;
/// empty: airhockey.participant's).
std::string secure_participant_profile(const std::string& profile);

struct ServiceStatus {
  std::string name;
  pid_t pid = -1;
  bool running = false;
  int restarts = 0;
  bool gave_up = false;                  ///< restart budget spent, or policy says no
  bool service_options = true;           ///< an airhockey service (publishes a heartbeat)
  std::optional<ExitStatus> last_exit;
};

class Supervisor {
 public:
  using EventLog = std::function<void(const std::string& line)>;

  Supervisor(Manifest manifest, SupervisorOptions options, EventLog log = {});
  ~Supervisor();  ///< stop_all()

  /// Starts every entry for this host. Throws if an executable is missing.
  void start_all();
  /// Reaps exited children and restarts them per policy; call periodically.
  void poll();
  /// Stops every child: SIGTERM, then SIGKILL after the manifest's stop timeout.
  void stop_all();

  std::vector<ServiceStatus> status() const;
  /// The full command line of an entry, as it is started.
  std::vector<std::string> command_line(const ServiceEntry& entry) const;
  const Manifest& manifest() const { return manifest_; }
  std::string log_file(const std::string& service) const;
  /// The Fast DDS profiles file the children get (AIRHOCKEY_DDS_PROFILES), resolved against the
  /// config root; empty if neither the manifest nor the options name one.
  std::string dds_profiles() const;
  /// KEY=VALUE entries every child gets: the options' extra_env, and AIRHOCKEY_DDS_PROFILES.
  std::vector<std::string> child_env() const;

 private:
  struct Child {
    ServiceEntry entry;
    Process process;
    int restarts = 0;
    bool gave_up = false;
    std::optional<ExitStatus> last_exit;
    std::chrono::steady_clock::time_point restart_at{};
    bool restart_pending = false;
  };
  void launch(Child& child);

  Manifest manifest_;
  SupervisorOptions options_;
  EventLog log_;
  std::vector<Child> children_;
  bool stopping_ = false;
};

}  // namespace airhockey::launcher
