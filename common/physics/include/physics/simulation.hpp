#pragma once
// The whole simulated lab in one object, without DDS: MuJoCo physics (PhysicsCore), the iiwa's
// robot driver, the emulated camera and the emulated PA10, under one clock. A DDS service drives
// it (publish what the accessors return, feed what the subscriptions receive into the setters);
// in-process pre-training uses it directly.
//
// Clock: int64 nanoseconds since reset(), advanced only by step() (one 1 ms physics tick) and
// step_control_period() (20 ticks = 20 ms). Real time, time scaling or lock-step are the
// caller's business: call step() as fast or as slowly as wanted.
// Frames and units: table frame, SI units (see physics/types.hpp).
//
// Typical service loop, per tick: feed commands (set_joint_velocity_command, pa10_command),
// step(), publish joint_state() (1 kHz), take_camera_frame() when it returns true, pa10_state(),
// ground_truth() (evaluation only). Not thread-safe: one thread owns the Simulation.

#include <array>
#include <cstdint>
#include <deque>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "camera_model/camera_model.hpp"
#include "pa10/pa10.hpp"
#include "physics/physics_core.hpp"
#include "physics/profile.hpp"
#include "physics/types.hpp"
#include "robot_driver/robot_driver.hpp"

namespace airhockey::physics {

/// Absolute path of configs/sim in the source tree (compile-time default).
std::string default_config_dir();

/// Absolute path of configs/atacom/airhockey_constraints.yaml in the source tree: the one source
/// of the striker geometry (its `striker` block).
std::string default_constraints_file();

struct SimulationConfig {
  std::string model_path = default_model_path();
  /// The striker of the model (the universal joint's place): from the constraints file.
  kinematics::StrikerGeometry striker;
  Profile profile;
  robot_driver::DriverConfig driver;
  camera_model::CameraConfig camera;
  pa10::Pa10Config pa10;
  bool camera_enabled = true;  ///< false: no frames are rendered (fast pre-training)
  /// Home pose: the mallet (universal joint centre) at (0.65, 0, 0.1645) in the robot frame.
  Vec3 home_mallet_position{-0.86, 0.0, 0.0645};
  JointArray home_seed{0.0, 0.7, 0.0, -1.3, 0.0, 1.0, 0.0};  ///< IK seed for the home pose [rad]
  double home_tolerance = 0.05;           ///< "iiwa at home": every |q - q_home| below [rad]
  double home_velocity_tolerance = 0.05;  ///< and every |qd| below [rad/s]
};

/// Loads the four files of configs/sim (profile, driver, camera, PA10) and the striker block of
/// the constraints file. Throws config::ConfigError naming the file and key.
SimulationConfig load_simulation_config(const std::string& profile_yaml,
                                        const std::string& driver_yaml,
                                        const std::string& camera_yaml,
                                        const std::string& pa10_yaml,
                                        const std::string& constraints_yaml = default_constraints_file());
/// The same with the files of default_config_dir() and default_constraints_file(); profile is
/// "nominal" or "real_world".
SimulationConfig load_default_simulation_config(const std::string& profile = "nominal");

/// Joint states as the robot's interface publishes them (with the profile's noise, velocity
/// filter and latency applied).
struct JointStateSample {
  std::int64_t stamp_ns = 0;   ///< measurement instant
  JointArray q{}, qd{}, tau{}; ///< [rad], [rad/s], [N m]
};

/// Everything evaluation may know (never fed to the learner).
struct GroundTruth {
  std::int64_t stamp_ns = 0;
  PuckState puck;
  bool puck_held = false;  ///< the PA10 holds the puck (puck state meaningless)
  MalletPose mallet;
  RobotState robot;
  RefereeEvents events;
  bool iiwa_at_home = false;
};

class Simulation {
 public:
  /// Throws std::runtime_error / std::invalid_argument when the model, the home pose or a
  /// component config is unusable.
  explicit Simulation(const SimulationConfig& config = {});

  const SimulationConfig& config() const { return config_; }

  /// Time 0, robot at rest at its home pose, puck at rest at (puck_x, puck_y), PA10 idle,
  /// commands and queued sensor data dropped, referee events cleared.
  void reset(double puck_x = -0.5, double puck_y = 0.0);
  /// Puts the puck in a given state / the robot at q (at rest); the driver holds q.
  void set_puck_state(const PuckState& puck);
  void set_robot_state(const JointArray& q);

  std::int64_t time_ns() const { return physics_->time_ns(); }
  const JointArray& home_pose() const { return home_q_; }

  /// Desired joint velocity [rad/s] for the driver, stamped by the sender with this clock.
  /// It reaches the driver after the profile's command delay. Non-finite commands are rejected.
  robot_driver::CommandResult set_joint_velocity_command(const JointArray& qd, std::int64_t stamp_ns);
  /// A PA10 command, executed at the current time.
  pa10::CommandResult pa10_command(const pa10::Command& command);

  /// One physics tick (1 ms): driver, physics, PA10, sensors, camera.
  void step();
  /// One control period (20 ticks).
  void step_control_period();

  /// The newest published joint state (noisy and delayed per profile).
  const JointStateSample& joint_state() const { return published_; }
  GroundTruth ground_truth() const;
  /// Moves the oldest delivered frame into `out`; false when none is due. Frames are due
  /// camera latency after their exposure ended.
  bool take_camera_frame(camera_model::CameraFrame& out);
  const pa10::State& pa10_state() const { return pa10_->state(); }
  const robot_driver::DriverStatus& driver_status() const { return driver_->status(); }
  bool iiwa_at_home() const;

  PhysicsCore& physics() { return *physics_; }
  const PhysicsCore& physics() const { return *physics_; }
  camera_model::CameraModel* camera() { return camera_.get(); }

  /// Exposure timing of the camera (simulated time, ns): one exposure every period_ns, each
  /// exposure_ns long, delivered latency_ns (the profile's camera latency) after it ended.
  struct CameraTiming {
    std::int64_t period_ns = 0;
    std::int64_t exposure_ns = 0;
    std::int64_t latency_ns = 0;
  };
  CameraTiming camera_timing() const { return camera_timing_; }
  /// What the camera sees now (puck, mallet, their velocities for the motion blur, table frame).
  /// An exposure is rendered from the scene at its middle; a service that renders frames on a
  /// thread of its own (the simulator service) takes the scene here at that tick.
  camera_model::SceneState camera_scene() const;
  /// The camera's config with the profile's noise and flicker applied (what the frames use).
  const camera_model::CameraConfig& camera_config() const { return config_.camera; }

 private:
  struct PendingCommand {
    std::int64_t due_ns;
    std::int64_t stamp_ns;
    JointArray qd;
  };
  struct PendingFrame {
    std::int64_t due_ns;
    camera_model::CameraFrame frame;
  };
  void record_joint_state();
  void run_camera();
  void apply_pa10(const pa10::Effects& fx);

  SimulationConfig config_;
  std::unique_ptr<PhysicsCore> physics_;
  std::unique_ptr<robot_driver::RobotDriver> driver_;
  std::unique_ptr<CoreDynamics> dynamics_;
  std::unique_ptr<camera_model::CameraModel> camera_;
  std::unique_ptr<pa10::Pa10Emulator> pa10_;
  JointArray home_q_{};
  std::int64_t command_delay_ns_ = 0;
  std::deque<PendingCommand> commands_;
  std::vector<JointArray> torque_ring_;
  std::size_t torque_head_ = 0;
  std::vector<JointStateSample> joint_ring_;
  std::size_t joint_head_ = 0;
  JointStateSample published_;
  JointArray filtered_qd_{};
  std::mt19937_64 rng_;
  std::normal_distribution<double> normal_{0.0, 1.0};
  CameraTiming camera_timing_;
  std::int64_t next_exposure_ns_ = 0;
  std::deque<PendingFrame> frames_;
  std::vector<camera_model::CameraFrame> spare_frames_;
};

}  // namespace airhockey::physics
