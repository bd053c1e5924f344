#include "atacom/config_io.hpp"

#include <limits>
#include <stdexcept>

namespace airhockey::atacom {

SlackType parse_slack_type(const std::string& s) {
  if (s == "linear") return SlackType::linear;
  if (s == "exponential") return SlackType::exponential;
  throw std::invalid_argument("unknown slack type '" + s + "' (linear | exponential)");
}

BasisMethod parse_basis_method(const std::string& s) {
  if (s == "qr") return BasisMethod::qr;
  if (s == "svd") return BasisMethod::svd;
  throw std::invalid_argument("unknown basis method '" + s + "' (qr | svd)");
}

VelocityObservation parse_velocity_observation(const std::string& s) {
  if (s == "exact") return VelocityObservation::exact;
  if (s == "finite_difference") return VelocityObservation::finite_difference;
  if (s == "none") return VelocityObservation::none;
  throw std::invalid_argument("unknown velocity observation '" + s + "' (exact | finite_difference | none)");
}

const char* to_string(SlackType s) { return s == SlackType::linear ? "linear" : "exponential"; }

const char* to_string(VelocityObservation v) {
  switch (v) {
    case VelocityObservation::exact: return "exact";
    case VelocityObservation::finite_difference: return "finite_difference";
    case VelocityObservation::none: return "none";
  }
  return "unknown";
}

void read_config(config::Node& node, AtacomConfig& c) {
  constexpr double kInf = std::numeric_limits<double>::infinity();
  const config::Range positive{1e-300, kInf};
  std::string slack = to_string(c.slack);
  std::string basis = c.basis == BasisMethod::qr ? "qr" : "svd";
  std::string obs = to_string(c.velocity_observation);
  node.optional("lambda", c.lambda, positive)
      .optional("slack", slack, config::OneOf{{"linear", "exponential"}})
      .optional("beta", c.beta, positive)
      .optional("slack_tolerance", c.slack_tolerance, positive)
      .optional("drift_compensation", c.drift_compensation)
      .optional("drift_clipping", c.drift_clipping)
      .optional("basis", basis, config::OneOf{{"qr", "svd"}})
      .optional("smooth_basis", c.smooth_basis)
      .optional("rank_threshold", c.rank_threshold, positive)
      .optional("feasibility_tolerance", c.feasibility_tolerance, positive)
      .optional("velocity_observation", obs, config::OneOf{{"exact", "finite_difference", "none"}})
      .optional("period", c.period, positive)
      .optional("velocity_limit", c.velocity_limit, positive);
  c.slack = parse_slack_type(slack);
  c.basis = parse_basis_method(basis);
  c.velocity_observation = parse_velocity_observation(obs);
}

}  // namespace airhockey::atacom
