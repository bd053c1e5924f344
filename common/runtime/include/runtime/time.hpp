#pragma once
// Clocks. All times are int64 nanoseconds.
//  - monotonic_ns(): CLOCK_MONOTONIC, for durations, timeouts and rates inside one process.
//  - wall_ns(): CLOCK_REALTIME, for logs and files a person reads.
// Message stamps (header.stamp_ns) come from the clock owner (hardware or simulator), never
// from these functions in a service that only reacts to data.
#include <cstdint>

namespace airhockey::runtime {

std::int64_t monotonic_ns();
std::int64_t wall_ns();

constexpr std::int64_t kNsPerSecond = 1'000'000'000;
constexpr double ns_to_s(std::int64_t ns) { return static_cast<double>(ns) * 1e-9; }
constexpr std::int64_t s_to_ns(double s) { return static_cast<std::int64_t>(s * 1e9); }

}  // namespace airhockey::runtime
