#include "physics/profile.hpp"

#include <cmath>

#include "config/config.hpp"

namespace airhockey::physics {

using config::Range;

void read_config(config::Node& n, PuckProfile& c) {
  n.optional("linear_damping", c.linear_damping, Range{0.0, 10.0});
  n.optional("yaw_damping", c.yaw_damping, Range{0.0, 1.0});
  n.optional("sliding_friction", c.sliding_friction, Range{0.0, 1.0});
  n.optional("rim_restitution", c.rim_restitution, Range{0.05, 0.99});
  n.optional("rim_friction", c.rim_friction, Range{0.0, 2.0});
  n.optional("mallet_restitution", c.mallet_restitution, Range{0.05, 0.99});
  n.optional("mallet_friction", c.mallet_friction, Range{0.0, 2.0});
  n.optional("contact_frequency", c.contact_frequency, Range{50.0, 1000.0});
}

void read_config(config::Node& n, DriftProfile& c) {
  n.optional("accel_left", c.accel_left, Range{-5.0, 5.0});
  n.optional("accel_right", c.accel_right, Range{-5.0, 5.0});
  n.optional("blend_width", c.blend_width, Range{1e-3, 2.0});
  n.optional("ripple_amplitude", c.ripple_amplitude, Range{0.0, 5.0});
  n.optional("ripple_wavelength", c.ripple_wavelength, Range{0.01, 10.0});
}

void read_config(config::Node& n, RobotProfile& c) {
  n.optional("joint_damping_scale", c.joint_damping_scale, Range{0.0, 10.0});
  n.optional("joint_friction_scale", c.joint_friction_scale, Range{0.0, 10.0});
  n.optional("command_delay_s", c.command_delay_s, Range{0.0, 0.2});
  n.optional("actuator_delay_ticks", c.actuator_delay_ticks, Range{0, 10});
}

void read_config(config::Node& n, SensorProfile& c) {
  n.optional("joint_position_noise_std", c.joint_position_noise_std, Range{0.0, 0.1});
  n.optional("joint_velocity_noise_std", c.joint_velocity_noise_std, Range{0.0, 1.0});
  n.optional("joint_velocity_filter_ratio", c.joint_velocity_filter_ratio, Range{0.01, 1.0});
  n.optional("joint_state_latency_s", c.joint_state_latency_s, Range{0.0, 0.2});
  n.optional("camera_noise_std", c.camera_noise_std, Range{0.0, 50.0});
  n.optional("camera_latency_s", c.camera_latency_s, Range{0.0, 0.5});
  n.optional("camera_lighting_variation", c.camera_lighting_variation, Range{0.0, 0.5});
  n.optional("camera_calibration_error_m", c.camera_calibration_error_m, Range{-0.1, 0.1});
}

void read_config(config::Node& n, Profile& c) {
  n.required("name", c.name);
  n.optional("puck", c.puck);
  n.optional("drift", c.drift);
  n.optional("robot", c.robot);
  n.optional("sensors", c.sensors);
  std::int64_t seed = static_cast<std::int64_t>(c.seed);
  n.optional("seed", seed, Range{0.0, 9.0e15});
  c.seed = static_cast<std::uint64_t>(seed);
}

Profile load_profile(const std::string& path) { return config::load_config_file<Profile>(path); }

std::array<double, 2> drift_acceleration(const DriftProfile& d, double x, double y) {
  // Smooth blend from the -y half (w = 0) to the +y half (w = 1).
  const double w = 0.5 * (1.0 + std::tanh(y / d.blend_width));
  const double ripple = d.ripple_amplitude *
                        std::sin(2.0 * M_PI * x / d.ripple_wavelength) *
                        std::cos(2.0 * M_PI * y / d.ripple_wavelength);
  return {w * d.accel_left[0] + (1.0 - w) * d.accel_right[0] + ripple,
          w * d.accel_left[1] + (1.0 - w) * d.accel_right[1] + ripple};
}

}  // namespace airhockey::physics
