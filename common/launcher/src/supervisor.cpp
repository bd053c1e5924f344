#include "launcher/supervisor.hpp"

#include <csignal>
#include <algorithm>
#include <filesystem>
#include <stdexcept>

namespace airhockey::launcher {

namespace fs = std::filesystem;

Supervisor::Supervisor(Manifest manifest, SupervisorOptions options, EventLog log)
    : manifest_(std::move(manifest)), options_(std::move(options)), log_(std::move(log)) {
  if (!log_) log_ = [](const std::string&) {};
  for (const auto& entry : manifest_.services) {
    if (!entry.runs_on(options_.host)) continue;
    if (!options_.dds_security_dir.empty() && entry.when_secured == "skip") {
      log_(entry.name + ": not started (when_secured: skip; the set runs secured)");
      continue;
    }
    children_.push_back(Child{entry, Process{}, 0, false, std::nullopt, {}, false});
  }
}

Supervisor::~Supervisor() { stop_all(); }

std::string Supervisor::log_file(const std::string& service) const {
  return (fs::path(manifest_.log_dir) / (service + ".log")).string();
}

namespace {
std::string from_root(const std::string& root, const std::string& path) {
  fs::path p(path);
  if (p.is_relative() && !root.empty()) p = fs::path(root) / p;
  return p.string();
}

void replace_all(std::string& s, const std::string& what, const std::string& with) {
  for (std::size_t at = s.find(what); at != std::string::npos; at = s.find(what, at + with.size()))
    s.replace(at, what.size(), with);
}
}  // namespace

std::string secure_participant_profile(const std::string& profile) {
  const std::string base = profile.empty() ? std::string("airhockey.participant") : profile;
  const std::string suffix = ".secure";
  const bool already = base.size() >= suffix.size() && base.compare(base.size() - suffix.size(), suffix.size(), suffix) == 0;
  return already ? base : base + suffix;
}

std::string Supervisor::dds_profiles() const {
  const std::string& file = options_.dds_profiles.empty() ? manifest_.dds_profiles : options_.dds_profiles;
  return file.empty() ? std::string() : from_root(options_.config_root, file);
}

std::vector<std::string> Supervisor::child_env() const {
  std::vector<std::string> env = options_.extra_env;
  if (const std::string profiles = dds_profiles(); !profiles.empty()) env.push_back("AIRHOCKEY_DDS_PROFILES=" + profiles);
  return env;
}

std::vector<std::string> Supervisor::command_line(const ServiceEntry& entry) const {
  std::vector<std::string> argv{find_executable(entry.executable)};
  if (!entry.config.empty()) {
    argv.push_back("--config");
    argv.push_back(from_root(options_.config_root, entry.config));
  }
  const std::string root = options_.config_root.empty() ? std::string(".") : options_.config_root;
  const std::string profiles = dds_profiles();
  for (std::string arg : entry.args) {
    replace_all(arg, "{root}", root);
    if (arg.find("{dds_profiles}") != std::string::npos) {
      if (profiles.empty())
        throw std::runtime_error("service '" + entry.name + "' uses {dds_profiles} but the manifest names no dds_profiles");
      replace_all(arg, "{dds_profiles}", profiles);
    }
    argv.push_back(arg);
  }
  if (!entry.service_options) return argv;
  auto own_participant = std::find(argv.begin(), argv.end(), "--dds-participant");
  if (own_participant != argv.end() && own_participant + 1 == argv.end())
    throw std::runtime_error("service '" + entry.name + "': --dds-participant without a profile");
  if (own_participant == argv.end() && (!manifest_.dds_participant.empty() || !options_.dds_security_dir.empty())) {
    argv.push_back("--dds-participant");
    argv.push_back(manifest_.dds_participant.empty() ? "airhockey.participant" : manifest_.dds_participant);
    own_participant = argv.end() - 2;
  }
  if (!options_.dds_security_dir.empty()) {
    *(own_participant + 1) = secure_participant_profile(*(own_participant + 1));
    argv.push_back("--dds-security");
    argv.push_back(options_.dds_security_dir);
  }
  argv.insert(argv.end(), options_.extra_args.begin(), options_.extra_args.end());
  return argv;
}

void Supervisor::launch(Child& child) {
  child.process = Process::start(command_line(child.entry), log_file(child.entry.name), child_env());
  child.restart_pending = false;
  log_("started " + child.entry.name + " (pid " + std::to_string(child.process.pid()) + ")");
}

void Supervisor::start_all() {
  fs::create_directories(manifest_.log_dir);
  // Resolve every executable first, so that a typo starts nothing.
  for (const auto& child : children_) command_line(child.entry);
  stopping_ = false;
  for (auto& child : children_) launch(child);
}

void Supervisor::poll() {
  if (stopping_) return;
  const auto now = std::chrono::steady_clock::now();
  for (auto& child : children_) {
    if (child.gave_up) continue;
    if (child.restart_pending) {
      if (now >= child.restart_at) {
        ++child.restarts;
        try {
          launch(child);
        } catch (const std::exception& e) {
          // A restart that cannot start (the executable being replaced by a build, say) spends
          // one of the budget's restarts and is tried again after the delay; it never takes the
          // supervisor, and with it every other service, down.
          if (child.restarts >= child.entry.max_restarts) {
            child.restart_pending = false;
            child.gave_up = true;
            log_(child.entry.name + ": cannot restart (" + e.what() + "); restart budget spent, giving up");
          } else {
            child.restart_at = now + std::chrono::milliseconds(static_cast<int>(child.entry.restart_delay_s * 1000));
            log_(child.entry.name + ": cannot restart (" + e.what() + "); trying again in " +
                 std::to_string(child.entry.restart_delay_s) + " s");
          }
        }
      }
      continue;
    }
    if (child.process.pid() <= 0 || child.process.running()) continue;
    child.last_exit = child.process.exit_status();
    const ExitStatus exit = child.last_exit.value_or(ExitStatus{});
    const auto policy = child.entry.restart_policy();
    const bool wanted = policy == RestartPolicy::kAlways || (policy == RestartPolicy::kOnFailure && !exit.success());
    if (!wanted) {
      child.gave_up = true;
      log_(child.entry.name + " " + exit.describe() + "; not restarted (policy " + child.entry.restart + ")");
    } else if (child.restarts >= child.entry.max_restarts) {
      child.gave_up = true;
      log_(child.entry.name + " " + exit.describe() + "; restart budget of " +
           std::to_string(child.entry.max_restarts) + " spent, giving up");
    } else {
      child.restart_pending = true;
      child.restart_at = now + std::chrono::milliseconds(static_cast<int>(child.entry.restart_delay_s * 1000));
      log_(child.entry.name + " " + exit.describe() + "; restarting in " +
           std::to_string(child.entry.restart_delay_s) + " s");
    }
  }
}

void Supervisor::stop_all() {
  if (stopping_) return;
  stopping_ = true;
  // SIGTERM to all first, so they shut down in parallel; then wait and escalate.
  std::vector<bool> was_running;
  for (auto& child : children_) {
    was_running.push_back(child.process.pid() > 0 && child.process.running());
    child.process.signal(SIGTERM);
  }
  const auto grace = std::chrono::milliseconds(static_cast<int>(manifest_.stop_timeout_s * 1000));
  for (std::size_t i = 0; i < children_.size(); ++i) {
    Child& child = children_[i];
    if (child.process.pid() <= 0) continue;
    const ExitStatus e = child.process.stop(grace);
    if (was_running[i]) log_("stopped " + child.entry.name + ": " + e.describe());
  }
}

std::vector<ServiceStatus> Supervisor::status() const {
  std::vector<ServiceStatus> out;
  for (const auto& child : children_) {
    ServiceStatus s;
    s.name = child.entry.name;
    s.pid = child.process.pid();
    s.running = child.process.pid() > 0 && !child.process.exit_status() && !child.restart_pending;
    s.restarts = child.restarts;
    s.gave_up = child.gave_up;
    s.service_options = child.entry.service_options;
    s.last_exit = child.last_exit;
    out.push_back(s);
  }
  return out;
}

}  // namespace airhockey::launcher
