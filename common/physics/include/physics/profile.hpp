#pragma once
// Simulation profiles: the numbers in which the "nominal" model and the "real world" lab differ.
// Files: configs/sim/nominal.yaml and configs/sim/real_world.yaml (load with load_profile()).
//
// Frames and units as in physics/types.hpp (table frame, SI units). "Left" is the +y half of the
// table as seen from the robot (which stands at x = -1.51 looking towards +x).

#include <array>
#include <cstdint>
#include <string>

namespace airhockey::config {
class Node;
}

namespace airhockey::physics {

/// Puck on the air table.
struct PuckProfile {
  double linear_damping = 0.005;   ///< viscous damping per axis [N s/m] (puck mass 0.01 kg)
  double yaw_damping = 2e-6;       ///< [N m s/rad]
  double sliding_friction = 0.0;   ///< Coulomb friction per slide axis [N] (0: ideal air cushion)
  double rim_restitution = 0.7424; ///< normal restitution of puck-rim impacts
  double rim_friction = 0.1418;    ///< tangential friction coefficient at the rims
  double mallet_restitution = 0.8; ///< normal restitution of puck-mallet impacts
  double mallet_friction = 0.1;    ///< tangential friction coefficient puck-mallet
  /// Natural frequency of the soft contacts [rad/s]; sets their stiffness (penetration about
  /// v / frequency). 400 keeps the contact stable at the 1 ms step.
  double contact_frequency = 400.0;
};

/// Uneven air flow: a horizontal acceleration field acting on the puck. The +y half and the -y
/// half each have their own base acceleration, blended smoothly across y = 0 over blend_width;
/// a spatial ripple of the given amplitude and wavelength is added on top.
struct DriftProfile {
  std::array<double, 2> accel_left{0.0, 0.0};   ///< (ax, ay) on the +y half [m/s^2]
  std::array<double, 2> accel_right{0.0, 0.0};  ///< (ax, ay) on the -y half [m/s^2]
  double blend_width = 0.1;          ///< width of the tanh blend across y = 0 [m]
  double ripple_amplitude = 0.0;     ///< [m/s^2]
  double ripple_wavelength = 0.5;    ///< [m]
};

/// Robot joints and their low-level tracking.
struct RobotProfile {
  double joint_damping_scale = 1.0;   ///< multiplies the model's viscous joint damping
  double joint_friction_scale = 1.0;  ///< multiplies the model's Coulomb joint friction
  /// Transport and processing delay of the desired joint velocity before the driver uses it [s].
  double command_delay_s = 0.0;
  /// Motor torque delay: the torque computed at tick k is applied at tick k + this [ticks].
  int actuator_delay_ticks = 0;
};

/// Sensors as the other services see them (the driver's own PD loop uses the true encoders).
struct SensorProfile {
  double joint_position_noise_std = 0.0;  ///< published joint positions [rad]
  double joint_velocity_noise_std = 0.0;  ///< published joint velocities [rad/s]
  /// Low-pass ratio of the published joint velocity: v <- r v_meas + (1 - r) v (1: unfiltered).
  double joint_velocity_filter_ratio = 1.0;
  double joint_state_latency_s = 0.0;     ///< publication delay of joint states [s]
  double camera_noise_std = 2.0;          ///< camera pixel noise, grey levels (0..255)
  double camera_latency_s = 0.0;          ///< delay from the end of exposure to delivery [s]
  double camera_lighting_variation = 0.05;  ///< relative amplitude of the lighting flicker
  /// The camera calibration's error, table frame [m]: the vision's puck positions are the true
  /// ones plus this. The calibration markers lie this much the other way from their surveyed
  /// positions (the simulator draws them there), so the table pose found from them is off by it.
  /// In process (hitting_task's camera observation) the measurements carry it. 0: a true pose.
  std::array<double, 2> camera_calibration_error_m{0.0, 0.0};
};

struct Profile {
  std::string name = "nominal";
  PuckProfile puck;
  DriftProfile drift;
  RobotProfile robot;
  SensorProfile sensors;
  std::uint64_t seed = 1;  ///< seed of every random number of the simulation
};

void read_config(config::Node& n, PuckProfile& c);
void read_config(config::Node& n, DriftProfile& c);
void read_config(config::Node& n, RobotProfile& c);
void read_config(config::Node& n, SensorProfile& c);
void read_config(config::Node& n, Profile& c);

/// Loads a profile YAML file; throws config::ConfigError naming the file and key.
Profile load_profile(const std::string& path);

/// The drift acceleration (ax, ay) [m/s^2] at table position (x, y) [m].
std::array<double, 2> drift_acceleration(const DriftProfile& drift, double x, double y);

}  // namespace airhockey::physics
