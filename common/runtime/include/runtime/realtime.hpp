#pragma once
// Real-time scheduling for the robot PC's control paths (docs/deployment.md, "Real-time").
//
// set_realtime_priority(p) puts the CALLING thread under SCHED_FIFO at priority p (1..99). Linux
// threads inherit the policy of the thread that creates them, so a service calls it before it
// creates its DDS participant: Fast DDS's reception threads, where the safety service computes its
// commands, then run with it too. Needs CAP_SYS_NICE (root, or systemd's LimitRTPRIO; the robot
// host's unit drop-in grants it).
#include <string>

namespace airhockey::runtime {

constexpr int kMaxRealtimePriority = 99;

/// 0: leaves the scheduling as it is and returns "". 1..99: SCHED_FIFO at that priority;
/// returns "" on success, else why it was refused (the thread keeps its policy). Out of range:
/// throws std::invalid_argument.
std::string set_realtime_priority(int priority);

/// The calling thread's policy and priority, e.g. "SCHED_FIFO 10" or "SCHED_OTHER 0".
std::string current_scheduling();

}  // namespace airhockey::runtime
