#include "safety/safety_config.hpp"

#include <filesystem>
#include <stdexcept>

#include "config/data_root.hpp"

namespace airhockey::safety {

std::string default_constraints_path() { return config::data_path("configs/atacom/airhockey_constraints.yaml"); }

std::string default_config_path() { return config::data_path("configs/safety/safety.yaml"); }

SafetyConfig default_config() { return config::load_config_file<SafetyConfig>(default_config_path()); }

const char* to_string(ReachRule r) {
  switch (r) {
    case ReachRule::braking_distance: return "braking_distance";
    case ReachRule::drift_cap: return "drift_cap";
  }
  return "unknown";
}

ReachRule parse_reach_rule(const std::string& text) {
  if (text == "braking_distance") return ReachRule::braking_distance;
  if (text == "drift_cap") return ReachRule::drift_cap;
  throw std::invalid_argument("unknown reach rule '" + text + "' (braking_distance | drift_cap)");
}

void read_config(config::Node& n, GuardConfig& c) {
  n.optional("action_timeout_s", c.action_timeout_s, config::Range{1e-3, 10.0})
      .optional("joint_state_max_age_s", c.joint_state_max_age_s, config::Range{1e-4, 10.0})
      .optional("joint_state_timeout_wall_s", c.joint_state_timeout_wall_s, config::Range{1e-3, 60.0})
      .optional("action_limit_scale", c.action_limit_scale, config::Range{1e-3, 100.0})
      .optional("violation_tolerance", c.violation_tolerance, config::Range{0.0, 1.0})
      .optional("fault_threshold", c.fault_threshold, config::Range{0.0, 10.0})
      .optional("stop_time_s", c.stop_time_s, config::Range{1e-3, 10.0});
}

void read_config(config::Node& n, HomingConfig& c) {
  n.optional("mallet_position", c.mallet_position, config::Range{-3.0, 3.0})
      .optional("seed", c.seed, config::Range{-3.2, 3.2})
      .optional("gain", c.gain, config::Range{1e-3, 100.0})
      .optional("damping", c.damping, config::Range{1e-4, 1.0})
      .optional("speed_scale", c.speed_scale, config::Range{1e-3, 1.0})
      .optional("position_tolerance", c.position_tolerance, config::Range{1e-5, 1.0})
      .optional("velocity_tolerance", c.velocity_tolerance, config::Range{1e-5, 10.0})
      .optional("timeout_s", c.timeout_s, config::Range{0.1, 600.0})
      .optional("escape_slack_rate", c.escape_slack_rate, config::Range{0.0, 1.0});
}

void read_config(config::Node& n, NominalModelConfig& c) {
  // The constraint file first (a path relative to this YAML file), then the overrides.
  std::string file;
  n.optional("constraints_file", file);
  std::filesystem::path path = file.empty() ? std::filesystem::path(default_constraints_path())
                                            : std::filesystem::path(file);
  if (path.is_relative()) path = std::filesystem::path(n.file()).parent_path() / path;
  if (!std::filesystem::exists(path)) n.fail("constraints_file", "no such file: " + path.string());
  c.constraints = airhockey_constraints::load(path.string());

  auto& a = c.constraints.atacom;
  n.optional("velocity_limit_scale", c.velocity_limit_scale, config::Range{0.05, 10.0})
      .optional("acceleration_aware", c.acceleration_aware)
      .optional("acceleration_per_velocity", c.acceleration_per_velocity, config::Range{0.1, 1000.0})
      .optional("reference_velocity_scale", c.reference_velocity_scale, config::Range{0.1, 1.0})
      .optional("drift_reach_factor", c.drift_reach_factor, config::Range{1.0, 2.0})
      .optional("braking_distance_fraction", c.braking_distance_fraction, config::Range{1e-3, 1.0})
      .optional("braking_lag_periods", c.braking_lag_periods, config::Range{0.0, 10.0})
      .optional("braking_acceleration_scale", c.braking_acceleration_scale, config::Range{0.05, 1.0})
      .optional("residual_margin_periods", c.residual_margin_periods, config::Range{0.0, 1e6})
      .optional("residual_margin_scale", c.residual_margin_scale, config::Range{0.0, 10.0})
      .optional("residual_margin_max", c.residual_margin_max, config::Range{1e-6, 0.05})
      .optional("lambda", a.lambda, config::Range{1e-3, 1e3})
      .optional("slack_tolerance", a.slack_tolerance, config::Range{1e-12, 1.0})
      .optional("drift_clipping", a.drift_clipping)
      .optional("rank_threshold", a.rank_threshold, config::Range{1e-16, 1.0})
      .optional("smooth_basis", a.smooth_basis)
      .optional("beta", c.constraints.beta);
  std::string rule = to_string(c.reach_rule);
  n.optional("reach_rule", rule, config::OneOf{{"braking_distance", "drift_cap"}});
  c.reach_rule = parse_reach_rule(rule);
  std::string slack = atacom::to_string(a.slack);
  n.optional("slack", slack, config::OneOf{{"linear", "exponential"}});
  a.slack = atacom::parse_slack_type(slack);
}

void read_config(config::Node& n, SafetyConfig& c) {
  n.optional("control_period_s", c.control_period_s, config::Range{1e-3, 1.0})
      .optional("action_filter_ratio", c.action_filter_ratio, config::Range{1e-3, 1.0})
      .optional("nominal_model", c.nominal)
      .optional("command_timing", c.timing)
      .optional("guards", c.guards)
      .optional("homing", c.homing);
  if (!n.has("nominal_model")) c.nominal.constraints = airhockey_constraints::load(default_constraints_path());
}

void validate(const SafetyConfig& c) {
  const auto& g = c.guards;
  if (!(c.action_filter_ratio > 0.0 && c.action_filter_ratio <= 1.0))
    throw std::invalid_argument("safety: action_filter_ratio must be in (0, 1]");
  if (!(c.control_period_s > 0.0)) throw std::invalid_argument("safety: control_period_s must be > 0");
  if (!(g.action_timeout_s > c.control_period_s))
    throw std::invalid_argument("safety: guards.action_timeout_s must exceed the control period");
  if (!(g.fault_threshold >= g.violation_tolerance))
    throw std::invalid_argument("safety: guards.fault_threshold must be >= violation_tolerance");
  if (!(g.stop_time_s > 0.0)) throw std::invalid_argument("safety: guards.stop_time_s must be > 0");
  if (!(c.nominal.velocity_limit_scale > 0.0))
    throw std::invalid_argument("safety: nominal_model.velocity_limit_scale must be > 0");
  airhockey_constraints::validate(c.nominal.constraints);
  validate(c.timing, c.control_period_s);
}

}  // namespace airhockey::safety
