#include "runtime/shutdown.hpp"

#include <pthread.h>
#include <ucontext.h>
#include <unistd.h>

#include <csignal>

namespace airhockey::runtime {
namespace {
sigset_t shutdown_signals() {
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGINT);
  sigaddset(&set, SIGTERM);
  sigaddset(&set, SIGUSR2);  // used internally to wake the waiter on destruction
  return set;
}

// Threads started before main() (OpenBLAS starts its pool in a library constructor when OpenCV or
// LibTorch is linked) have SIGINT/SIGTERM unblocked, so the kernel may deliver the signal to one
// of them, and the default action would end the process without a clean stop. This handler only
// ever runs in such a foreign thread: it blocks the signals there for good (the mask is restored
// from the context on return) and raises the signal again, so that it stays pending until the
// waiter thread takes it with sigwait.
void forward_to_waiter(int sig, siginfo_t* /*info*/, void* context) {
  auto* uc = static_cast<ucontext_t*>(context);
  sigaddset(&uc->uc_sigmask, SIGINT);
  sigaddset(&uc->uc_sigmask, SIGTERM);
  kill(getpid(), sig);
}
}  // namespace

ShutdownSignal::ShutdownSignal() {
  struct sigaction action {};
  action.sa_sigaction = forward_to_waiter;
  action.sa_flags = SA_SIGINFO | SA_RESTART;
  sigemptyset(&action.sa_mask);
  sigaction(SIGINT, &action, nullptr);
  sigaction(SIGTERM, &action, nullptr);
  // Block in this thread, so every thread created from now on inherits the mask.
  const sigset_t set = shutdown_signals();
  pthread_sigmask(SIG_BLOCK, &set, nullptr);
  waiter_ = std::thread([this] { run(); });
}

ShutdownSignal::~ShutdownSignal() {
  pthread_kill(waiter_.native_handle(), SIGUSR2);
  waiter_.join();
}

void ShutdownSignal::run() {
  const sigset_t set = shutdown_signals();
  int sig = 0;
  while (sigwait(&set, &sig) == 0) {
    if (sig == SIGUSR2) return;
    std::lock_guard<std::mutex> lock(mutex_);
    requested_ = true;
    signal_ = sig;
    cv_.notify_all();
  }
}

bool ShutdownSignal::requested() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return requested_;
}

int ShutdownSignal::signal_number() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return signal_;
}

void ShutdownSignal::request() {
  std::lock_guard<std::mutex> lock(mutex_);
  requested_ = true;
  cv_.notify_all();
}

bool ShutdownSignal::wait_for(std::chrono::nanoseconds timeout) const {
  std::unique_lock<std::mutex> lock(mutex_);
  return cv_.wait_for(lock, timeout, [this] { return requested_; });
}

void ShutdownSignal::wait() const {
  std::unique_lock<std::mutex> lock(mutex_);
  cv_.wait(lock, [this] { return requested_; });
}

}  // namespace airhockey::runtime
