#include "launcher/supervisor.hpp"

#include <csignal>
#include <filesystem>

namespace airhockey::launcher {

namespace fs = std::filesystem;

Supervisor::Supervisor(Manifest manifest, SupervisorOptions options, EventLog log)
    : manifest_(std::move(manifest)), options_(std::move(options)), log_(std::move(log)) {
  if (!log_) log_ = [](const std::string&) {};
  for (const auto& entry : manifest_.services)
    if (entry.runs_on(options_.host)) children_.push_back(Child{entry, Process{}, 0, false, std::nullopt, {}, false});
}

Supervisor::~Supervisor() { stop_all(); }

std::string Supervisor::log_file(const std::string& service) const {
  return (fs::path(manifest_.log_dir) / (service + ".log")).string();
}

std::vector<std::string> Supervisor::command_line(const ServiceEntry& entry) const {
  std::vector<std::string> argv{find_executable(entry.executable)};
  if (!entry.config.empty()) {
    fs::path config(entry.config);
    if (config.is_relative() && !options_.config_root.empty()) config = fs::path(options_.config_root) / config;
    argv.push_back("--config");
    argv.push_back(config.string());
  }
  argv.insert(argv.end(), entry.args.begin(), entry.args.end());
  argv.insert(argv.end(), options_.extra_args.begin(), options_.extra_args.end());
  return argv;
}

void Supervisor::launch(Child& child) {
  child.process = Process::start(command_line(child.entry), log_file(child.entry.name), options_.extra_env);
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
    s.last_exit = child.last_exit;
    out.push_back(s);
  }
  return out;
}

}  // namespace airhockey::launcher
