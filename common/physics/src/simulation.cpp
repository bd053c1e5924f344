#include "physics/simulation.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "airhockey_constraints/airhockey_constraints.hpp"
#include "config/data_root.hpp"


namespace airhockey::physics {

std::string default_config_dir() { return config::data_path("configs/sim"); }
std::string default_constraints_file() { return config::data_path("configs/atacom/airhockey_constraints.yaml"); }

SimulationConfig load_simulation_config(const std::string& profile_yaml, const std::string& driver_yaml,
                                        const std::string& camera_yaml, const std::string& pa10_yaml,
                                        const std::string& constraints_yaml) {
  SimulationConfig c;
  c.striker = airhockey_constraints::load(constraints_yaml).striker;
  c.profile = load_profile(profile_yaml);
  c.driver = robot_driver::load_driver_config(driver_yaml);
  c.camera = camera_model::load_camera_config(camera_yaml);
  c.pa10 = pa10::load_pa10_config(pa10_yaml);
  return c;
}

SimulationConfig load_default_simulation_config(const std::string& profile) {
  const std::string d = default_config_dir() + "/";
  return load_simulation_config(d + profile + ".yaml", d + "driver.yaml", d + "camera.yaml", d + "pa10.yaml");
}

Simulation::Simulation(const SimulationConfig& config)
    : config_(config), rng_(config.profile.seed) {
  physics_ = std::make_unique<PhysicsCore>(config.model_path, config.profile, config.striker);
  // The driver works at the physics tick; the profile's sensors override the camera's noise.
  config_.driver.tick_s = physics_->timestep();
  driver_ = std::make_unique<robot_driver::RobotDriver>(config_.driver);
  dynamics_ = std::make_unique<CoreDynamics>(*physics_);
  config_.camera.noise_std = config.profile.sensors.camera_noise_std;
  config_.camera.lighting_variation = config.profile.sensors.camera_lighting_variation;
  // A calibration error e: the markers lie at surveyed - e, so the pose found from them (with the
  // surveyed positions) puts every table point at its true position + e.
  for (auto& m : config_.camera.markers) {
    m.center[0] -= config.profile.sensors.camera_calibration_error_m[0];
    m.center[1] -= config.profile.sensors.camera_calibration_error_m[1];
  }
  if (config.camera_enabled) camera_ = std::make_unique<camera_model::CameraModel>(config_.camera);
  pa10_ = std::make_unique<pa10::Pa10Emulator>(config.pa10);
  if (!physics_->solve_mallet_ik(config.home_mallet_position, config.home_seed, home_q_))
    throw std::runtime_error("Simulation: no home pose reaches the configured mallet position");

  const std::int64_t tick = physics_->tick_ns();
  command_delay_ns_ = static_cast<std::int64_t>(std::llround(config.profile.robot.command_delay_s * 1e9));
  torque_ring_.assign(static_cast<std::size_t>(config.profile.robot.actuator_delay_ticks) + 1, JointArray{});
  const auto latency_ticks = static_cast<std::size_t>(
      std::llround(config.profile.sensors.joint_state_latency_s * 1e9 / static_cast<double>(tick)));
  joint_ring_.assign(latency_ticks + 1, JointStateSample{});
  camera_timing_.period_ns = static_cast<std::int64_t>(std::llround(1e9 / config_.camera.rate_hz));
  camera_timing_.exposure_ns = static_cast<std::int64_t>(std::llround(config_.camera.exposure_s * 1e9));
  camera_timing_.latency_ns = static_cast<std::int64_t>(std::llround(config.profile.sensors.camera_latency_s * 1e9));
  reset();
}

void Simulation::reset(double puck_x, double puck_y) {
  physics_->reset();
  physics_->set_robot_state(home_q_, JointArray{});
  physics_->set_puck_state(PuckState{puck_x, puck_y, 0.0, 0.0, 0.0, 0.0});
  physics_->clear_events();
  driver_->reset(home_q_, 0);
  pa10_ = std::make_unique<pa10::Pa10Emulator>(config_.pa10);
  commands_.clear();
  std::fill(torque_ring_.begin(), torque_ring_.end(), JointArray{});
  torque_head_ = 0;
  frames_.clear();
  next_exposure_ns_ = 0;
  filtered_qd_ = JointArray{};
  // Every queued joint state starts as the true initial state.
  JointStateSample s;
  const RobotState r = physics_->robot_state();
  s.q = r.q;
  std::fill(joint_ring_.begin(), joint_ring_.end(), s);
  joint_head_ = 0;
  published_ = s;
}

void Simulation::set_puck_state(const PuckState& puck) { physics_->set_puck_state(puck); }

void Simulation::set_robot_state(const JointArray& q) {
  physics_->set_robot_state(q, JointArray{});
  driver_->reset(q, time_ns());
  commands_.clear();
}

robot_driver::CommandResult Simulation::set_joint_velocity_command(const JointArray& qd, std::int64_t stamp_ns) {
  for (double v : qd)
    if (!std::isfinite(v)) return robot_driver::CommandResult::kRejectedNonFinite;
  if (command_delay_ns_ == 0) return driver_->set_command(qd, stamp_ns);
  if (commands_.size() >= 256) commands_.pop_front();  // a sender far ahead of the clock
  commands_.push_back({time_ns() + command_delay_ns_, stamp_ns, qd});
  return robot_driver::CommandResult::kAccepted;
}

pa10::CommandResult Simulation::pa10_command(const pa10::Command& command) {
  const PuckState p = physics_->puck_state();
  pa10::Environment env{iiwa_at_home(), p.x, p.y, std::hypot(p.vx, p.vy)};
  return pa10_->command(command, time_ns(), env);
}

bool Simulation::iiwa_at_home() const {
  const RobotState r = physics_->robot_state();
  for (std::size_t i = 0; i < static_cast<std::size_t>(kNumJoints); ++i)
    if (std::abs(r.q[i] - home_q_[i]) > config_.home_tolerance ||
        std::abs(r.qd[i]) > config_.home_velocity_tolerance)
      return false;
  return true;
}

void Simulation::step() {
  const std::int64_t now = time_ns();
  // Commands whose transport delay has passed reach the driver.
  while (!commands_.empty() && commands_.front().due_ns <= now) {
    driver_->set_command(commands_.front().qd, commands_.front().stamp_ns);
    commands_.pop_front();
  }
  const RobotState r = physics_->robot_state();
  const JointArray tau = driver_->update(now, r.q, r.qd, *dynamics_);
  // Actuator delay: apply the torque computed actuator_delay_ticks ago.
  torque_ring_[torque_head_] = tau;
  torque_head_ = (torque_head_ + 1) % torque_ring_.size();
  physics_->tick(torque_ring_[torque_head_]);

  const PuckState p = physics_->puck_state();
  const pa10::Environment env{iiwa_at_home(), p.x, p.y, std::hypot(p.vx, p.vy)};
  apply_pa10(pa10_->update(time_ns(), env));
  record_joint_state();
  if (camera_) run_camera();
}

void Simulation::step_control_period() {
  for (int k = 0; k < driver_->ticks_per_period(); ++k) step();
}

void Simulation::apply_pa10(const pa10::Effects& fx) {
  if (fx.grab_puck) physics_->park_puck();
  if (fx.place_puck) physics_->set_puck_state(PuckState{fx.place_x, fx.place_y, 0.0, 0.0, 0.0, 0.0});
}

void Simulation::record_joint_state() {
  const SensorProfile& s = config_.profile.sensors;
  const RobotState r = physics_->robot_state();
  JointStateSample m;
  m.stamp_ns = time_ns();
  for (std::size_t i = 0; i < static_cast<std::size_t>(kNumJoints); ++i) {
    const double v = r.qd[i] + s.joint_velocity_noise_std * normal_(rng_);
    filtered_qd_[i] = s.joint_velocity_filter_ratio * v + (1.0 - s.joint_velocity_filter_ratio) * filtered_qd_[i];
    m.q[i] = r.q[i] + s.joint_position_noise_std * normal_(rng_);
    m.qd[i] = filtered_qd_[i];
    m.tau[i] = r.tau[i];
  }
  // Latency: publish the sample taken joint_ring_.size() - 1 ticks ago.
  joint_ring_[joint_head_] = m;
  joint_head_ = (joint_head_ + 1) % joint_ring_.size();
  published_ = joint_ring_[joint_head_];
}

camera_model::SceneState Simulation::camera_scene() const {
  const PuckState p = physics_->puck_state();
  const MalletPose m = physics_->mallet_pose();
  camera_model::SceneState scene;
  scene.puck_x = p.x; scene.puck_y = p.y; scene.puck_yaw = p.yaw;
  scene.puck_vx = p.vx; scene.puck_vy = p.vy; scene.puck_yaw_rate = p.yaw_rate;
  scene.puck_visible = !physics_->puck_parked();
  scene.mallet_x = m.tip[0]; scene.mallet_y = m.tip[1];
  scene.mallet_vx = m.tip_velocity[0]; scene.mallet_vy = m.tip_velocity[1];
  return scene;
}

void Simulation::run_camera() {
  const std::int64_t now = time_ns();
  const CameraTiming& t = camera_timing_;
  // Render at the tick that reaches mid-exposure, from the state at that instant.
  if (now >= next_exposure_ns_ + t.exposure_ns / 2) {
    PendingFrame f;
    if (!spare_frames_.empty()) {
      f.frame = std::move(spare_frames_.back());
      spare_frames_.pop_back();
    }
    camera_->render(camera_scene(), next_exposure_ns_, f.frame);
    f.due_ns = next_exposure_ns_ + t.exposure_ns + t.latency_ns;
    frames_.push_back(std::move(f));
    // Nobody reads frames: keep the newest few only.
    while (frames_.size() > 8) {
      spare_frames_.push_back(std::move(frames_.front().frame));
      frames_.pop_front();
    }
    next_exposure_ns_ += t.period_ns;
  }
}

bool Simulation::take_camera_frame(camera_model::CameraFrame& out) {
  if (frames_.empty() || frames_.front().due_ns > time_ns()) return false;
  std::swap(out, frames_.front().frame);
  spare_frames_.push_back(std::move(frames_.front().frame));
  frames_.pop_front();
  return true;
}

GroundTruth Simulation::ground_truth() const {
  GroundTruth g;
  g.stamp_ns = time_ns();
  g.puck = physics_->puck_state();
  g.puck_held = physics_->puck_parked();
  g.mallet = physics_->mallet_pose();
  g.robot = physics_->robot_state();
  g.events = physics_->events();
  g.iiwa_at_home = iiwa_at_home();
  return g;
}

}  // namespace airhockey::physics
