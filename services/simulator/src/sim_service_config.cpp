#include "sim_service_config.hpp"

#include <filesystem>
#include <stdexcept>

#include "config/config.hpp"

namespace airhockey::simulator {

const char* to_string(ClockMode mode) {
  switch (mode) {
    case ClockMode::kRealTime: return "real_time";
    case ClockMode::kScaled: return "scaled";
    case ClockMode::kLockStep: return "lock_step";
  }
  return "?";
}

ClockMode parse_clock_mode(const std::string& text) {
  if (text == "real_time") return ClockMode::kRealTime;
  if (text == "scaled") return ClockMode::kScaled;
  if (text == "lock_step") return ClockMode::kLockStep;
  throw std::invalid_argument("clock mode '" + text + "' is not real_time, scaled or lock_step");
}

void read_config(config::Node& n, ClockConfig& c) {
  n.optional("mode", c.mode, config::OneOf{{"real_time", "scaled", "lock_step"}});
  n.optional("time_scale", c.time_scale, config::Range{0.01, 1000.0});
  n.optional("lock_step_timeout_s", c.lock_step_timeout_s, config::Range{0.001, 3600.0});
  n.optional("lock_step_on_timeout", c.lock_step_on_timeout, config::OneOf{{"advance", "hold"}});
  n.optional("lock_step_republish_s", c.lock_step_republish_s, config::Range{0.0, 3600.0});
  n.optional("lock_step_vision_lag_s", c.lock_step_vision_lag_s, config::Range{0.0, 10.0});
  n.optional("lock_step_vision_wait_s", c.lock_step_vision_wait_s, config::Range{0.001, 60.0});
  n.optional("max_lag_s", c.max_lag_s, config::Range{0.002, 10.0});
  n.optional("realtime_priority", c.realtime_priority, config::Range{0, 99});
  if (c.mode == "real_time" && c.time_scale != 1.0)
    n.fail("time_scale", "applies to mode 'scaled' only (real_time runs at 1.0)");
}

void read_config(config::Node& n, CameraServiceConfig& c) {
  n.optional("enabled", c.enabled);
  n.optional("camera_id", c.camera_id);
  n.optional("queue_depth", c.queue_depth, config::Range{1, 64});
  if (c.camera_id.empty() || c.camera_id.size() > 32) n.fail("camera_id", "must have 1 to 32 characters");
}

void read_config(config::Node& n, Pa10ServiceConfig& c) {
  n.optional("state_period_s", c.state_period_s, config::Range{0.001, 10.0});
  n.optional("home_position", c.home_position, config::Range{-5.0, 5.0});
  n.optional("transit_height", c.transit_height, config::Range{0.0, 2.0});
  n.optional("grip_height", c.grip_height, config::Range{0.0, 2.0});
}

void read_config(config::Node& n, OperatorServiceConfig& c) {
  n.optional("enabled", c.enabled);
  n.optional("delay_s", c.delay_s, config::Range{0.0, 3600.0});
  n.optional("place", c.place, config::Range{-0.9, 0.9});
}

void read_config(config::Node& n, GoalReturnConfig& c) {
  n.optional("enabled", c.enabled);
  n.optional("delay_s", c.delay_s, config::Range{0.0, 600.0});
  n.optional("place_away", c.place_away, config::Range{-0.9, 0.9});
  n.optional("place_home", c.place_home, config::Range{-0.9, 0.9});
}

void read_config(config::Node& n, SimulatorServiceConfig& c) {
  n.optional("domain_id", c.domain_id, config::Range{0, 232});
  n.optional("profile", c.profile);
  n.optional("config_dir", c.config_dir);
  n.optional("constraints_file", c.constraints_file);
  n.optional("clock", c.clock);
  n.optional("camera", c.camera);
  n.optional("pa10", c.pa10);
  n.optional("operator", c.lab_operator);
  n.optional("goal_return", c.goal_return);
  n.optional("initial_puck", c.initial_puck, config::Range{-1.0, 1.0});
  n.optional("report_period_s", c.report_period_s, config::Range{0.5, 3600.0});
  n.optional("command_watchdog", c.command_watchdog);
  if (c.profile.empty() || c.profile.find('/') != std::string::npos)
    n.fail("profile", "must be a profile name in the config folder (nominal, real_world)");
  c.file_dir = std::filesystem::absolute(std::filesystem::path(n.file())).parent_path().string();
}

namespace {
std::string normal(const std::filesystem::path& p) {
  std::filesystem::path n = p.lexically_normal();
  if (n.has_parent_path() && n.filename().empty()) n = n.parent_path();  // no trailing '/'
  return n.string();
}
}  // namespace

std::string resolve_config_dir(const SimulatorServiceConfig& c) {
  if (c.config_dir.empty()) return physics::default_config_dir();
  const std::filesystem::path p(c.config_dir);
  if (p.is_absolute() || c.file_dir.empty()) return normal(p);
  return normal(std::filesystem::path(c.file_dir) / p);
}

std::string resolve_constraints_file(const SimulatorServiceConfig& c) {
  if (c.constraints_file.empty()) return physics::default_constraints_file();
  const std::filesystem::path p(c.constraints_file);
  if (p.is_absolute() || c.file_dir.empty()) return normal(p);
  return normal(std::filesystem::path(c.file_dir) / p);
}

physics::SimulationConfig load_simulation_config(const SimulatorServiceConfig& c) {
  const std::string d = resolve_config_dir(c) + "/";
  physics::SimulationConfig s = physics::load_simulation_config(d + c.profile + ".yaml", d + "driver.yaml",
                                                                d + "camera.yaml", d + "pa10.yaml",
                                                                resolve_constraints_file(c));
  // The service renders frames on its camera thread (sim_runner.hpp), never inside a tick.
  s.camera_enabled = false;
  return s;
}

}  // namespace airhockey::simulator
