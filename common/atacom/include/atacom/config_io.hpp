#pragma once
// YAML reading of AtacomConfig (airhockey::config). Keys, all optional, with their defaults in
// controller.hpp: lambda, slack (linear | exponential), beta, slack_tolerance,
// drift_compensation, drift_clipping, basis (qr | svd), smooth_basis, rank_threshold,
// feasibility_tolerance, velocity_observation (exact | finite_difference | none), period,
// velocity_limit (list).

#include <string>

#include "atacom/controller.hpp"
#include "config/config.hpp"

namespace airhockey::atacom {

void read_config(config::Node& node, AtacomConfig& c);

SlackType parse_slack_type(const std::string& s);            ///< throws std::invalid_argument
BasisMethod parse_basis_method(const std::string& s);
VelocityObservation parse_velocity_observation(const std::string& s);
const char* to_string(SlackType s);
const char* to_string(VelocityObservation v);

}  // namespace airhockey::atacom
