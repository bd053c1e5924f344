#include "runtime/realtime.hpp"

#include <pthread.h>
#include <sched.h>

#include <cstring>
#include <stdexcept>

namespace airhockey::runtime {

std::string set_realtime_priority(int priority) {
  if (priority < 0 || priority > kMaxRealtimePriority)
    throw std::invalid_argument("real-time priority " + std::to_string(priority) + " is outside [0, 99]");
  if (priority == 0) return {};
  sched_param param{};
  param.sched_priority = priority;
  const int err = pthread_setschedparam(pthread_self(), SCHED_FIFO, &param);
  if (err != 0) return "SCHED_FIFO priority " + std::to_string(priority) + " refused: " + std::strerror(err);
  return {};
}

std::string current_scheduling() {
  int policy = 0;
  sched_param param{};
  if (pthread_getschedparam(pthread_self(), &policy, &param) != 0) return "unknown";
  const char* name = policy == SCHED_FIFO ? "SCHED_FIFO" : policy == SCHED_RR ? "SCHED_RR" : policy == SCHED_OTHER ? "SCHED_OTHER" : "other";
  return std::string(name) + " " + std::to_string(param.sched_priority);
}

}  // namespace airhockey::runtime
