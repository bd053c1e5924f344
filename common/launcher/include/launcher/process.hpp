#pragma once
// One child process: started with fork/exec in a process group of its own, stdout and stderr
// appended to a log file, stopped with SIGTERM then SIGKILL (the whole group). A child never
// outlives its parent: it gets SIGTERM when the parent ends, however it ends (a test binary killed
// by ctest's timeout, a launcher killed with SIGKILL), so no service is left running unsupervised.
// Linux sends that signal when the *thread* that started the child ends: start processes from a
// thread that outlives them (every caller here starts them from its main thread).
#include <sys/types.h>

#include <chrono>
#include <optional>
#include <string>
#include <vector>

namespace airhockey::launcher {

struct ExitStatus {
  int code = 0;        ///< exit code, if it exited
  int signal = 0;      ///< terminating signal, if it was killed
  bool success() const { return signal == 0 && code == 0; }
  std::string describe() const;
};

class Process {
 public:
  Process() = default;
  ~Process();  ///< stops the process if it still runs
  Process(Process&& other) noexcept;
  Process& operator=(Process&& other) noexcept;
  Process(const Process&) = delete;
  Process& operator=(const Process&) = delete;

  /// Starts argv[0] (a path) with argv; output goes to log_file (appended) or, if empty, is
  /// inherited. Extra environment entries are "KEY=VALUE". Throws std::runtime_error if the
  /// executable cannot be started.
  static Process start(const std::vector<std::string>& argv, const std::string& log_file = "",
                       const std::vector<std::string>& extra_env = {});

  pid_t pid() const { return pid_; }
  bool running();                             ///< reaps the child if it has exited
  std::optional<ExitStatus> exit_status() const { return exit_; }
  void signal(int sig) const;                 ///< to the whole process group
  /// Waits for exit; nullopt on timeout.
  std::optional<ExitStatus> wait_for(std::chrono::milliseconds timeout);
  /// SIGTERM, wait up to `grace`, then SIGKILL; returns how it ended.
  ExitStatus stop(std::chrono::milliseconds grace);

 private:
  pid_t pid_ = -1;
  std::optional<ExitStatus> exit_;
};

/// Finds a service executable: a path with '/' is used as given; a bare name is looked up in
/// $AIRHOCKEY_BIN_DIR, then next to the running executable, then on $PATH. Throws if absent.
std::string find_executable(const std::string& name);

}  // namespace airhockey::launcher
