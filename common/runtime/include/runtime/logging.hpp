#pragma once
// Logging through spdlog: one logger per process, named after the service, lines stamped with
// wall time, level and the service name, written to stderr (the launcher redirects it to the
// service's log file).
#include <string>

#include <spdlog/spdlog.h>

namespace airhockey::runtime {

/// Sets up the default logger; level is one of trace, debug, info, warn, error, critical, off.
/// Throws std::invalid_argument for another level.
void init_logging(const std::string& service_name, const std::string& level = "info");

}  // namespace airhockey::runtime
