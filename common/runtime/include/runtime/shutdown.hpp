#pragma once
// Clean shutdown on SIGINT and SIGTERM.
//
// Construct one ShutdownSignal at the top of main(), before any thread is started (DDS creates
// threads): it blocks SIGINT/SIGTERM in every thread and waits for them on a thread of its own,
// so no code runs inside a signal handler. Threads that existed before (started by libraries
// before main) get a forwarding handler that re-raises the signal for the waiter.
#include <chrono>
#include <condition_variable>
#include <mutex>
#include <thread>

namespace airhockey::runtime {

class ShutdownSignal {
 public:
  ShutdownSignal();
  ~ShutdownSignal();
  ShutdownSignal(const ShutdownSignal&) = delete;
  ShutdownSignal& operator=(const ShutdownSignal&) = delete;

  bool requested() const;
  /// The signal number that asked for shutdown, 0 if none (or if request() was called).
  int signal_number() const;
  /// Asks for shutdown from inside the program.
  void request();
  /// Waits until shutdown is requested or the timeout passes; true if requested.
  bool wait_for(std::chrono::nanoseconds timeout) const;
  void wait() const;

 private:
  void run();
  mutable std::mutex mutex_;
  mutable std::condition_variable cv_;
  bool requested_ = false;
  int signal_ = 0;
  std::thread waiter_;
};

}  // namespace airhockey::runtime
