#include "hitting_task/hitting_env.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <stdexcept>

#include <Eigen/Core>

#include "airhockey_constraints/airhockey_constraints.hpp"
#include "atacom/controller.hpp"
#include "iiwa_kinematics/iiwa_kinematics.hpp"
#include "safety/action_path.hpp"
#include "safety/command_timing.hpp"

namespace airhockey::hitting_task {

const char* to_string(Termination t) {
  switch (t) {
    case Termination::kNone: return "none";
    case Termination::kSuccess: return "success";
    case Termination::kHorizon: return "horizon";
    case Termination::kPuckReturned: return "puck_returned";
    case Termination::kOffTable: return "off_table";
    case Termination::kOwnGoal: return "own_goal";
    case Termination::kPuckStopped: return "puck_stopped";
  }
  return "unknown";
}

Termination classify(const physics::RefereeEvents& events, const physics::PuckState& puck) {
  switch (events.outcome) {
    case physics::Outcome::kGoalAway: return Termination::kSuccess;
    case physics::Outcome::kGoalHome: return Termination::kOwnGoal;
    case physics::Outcome::kOffTable: return Termination::kOffTable;
    case physics::Outcome::kNone: break;
  }
  if (puck.x > 0.0 && puck.vx < 0.0) return Termination::kPuckReturned;
  if (events.mallet_hits > 0 && puck.x < 0.0 && std::hypot(puck.vx, puck.vy) < kPuckStoppedSpeed)
    return Termination::kPuckStopped;
  return Termination::kNone;
}

RewardTerms HittingReward::step(double puck_x, double puck_y, double puck_vx, double mallet_x,
                                double mallet_y, bool absorbing) {
  RewardTerms r;
  const double d = std::hypot(puck_x - mallet_x, puck_y - mallet_y);
  r.approach = config_.approach_gain * std::max(min_distance_ - d, 0.0);
  min_distance_ = std::min(min_distance_, d);
  if (puck_x > 0.0) r.velocity = config_.velocity_gain * puck_vx;
  if (absorbing) r.goal = goal_term(puck_x, puck_y);
  return r;
}

double HittingReward::goal_term(double puck_x, double puck_y) const {
  const double dg = std::hypot(puck_x - config_.goal_x, puck_y - config_.goal_y);
  return (config_.goal_offset - dg) / (1.0 - config_.gamma);
}

struct HittingEnv::Workspace {
  Eigen::VectorXd q = Eigen::VectorXd::Zero(7);
  Eigen::VectorXd k, empty = Eigen::VectorXd::Zero(0);
  Eigen::MatrixXd jq, jz;
  int ticks_per_period = 20;
};

namespace {
physics::SimulationConfig make_sim_config(const HittingTaskConfig& c,
                                          const kinematics::StrikerGeometry& striker) {
  const std::filesystem::path d(c.sim_config_dir);
  physics::SimulationConfig s = physics::load_simulation_config(
      (d / (c.profile + ".yaml")).string(), (d / "driver.yaml").string(), (d / "camera.yaml").string(),
      (d / "pa10.yaml").string());
  s.striker = striker;  // the constraints file is the one source of the striker geometry
  s.camera_enabled = false;  // pre-training observes the true puck; no frames are rendered
  return s;
}

}  // namespace

HittingEnv::HittingEnv(const HittingTaskConfig& config)
    : config_(config), reward_(config.reward), ws_(std::make_unique<Workspace>()),
      camera_rng_(config.puck_observation.seed) {
  if (config_.puck_observation.mode == "camera")
    puck_filter_ = std::make_unique<estimator::PuckFilter>(config_.puck_observation.filter);
  if (config_.safety_config.empty()) {
    config_.safety_config = safety::default_config_path();
    config_.safety = safety::default_config();
  }
  validate(config_);
  const safety::SafetyConfig& sc = config_.safety;
  const airhockey_constraints::AirHockeyConstraintConfig& cc = sc.nominal.constraints;
  sim_ = std::make_unique<physics::Simulation>(make_sim_config(config_, cc.striker));
  constraints_ = std::make_unique<atacom::ConstraintSet>(airhockey_constraints::make_constraint_set(cc));
  kinematics_ = std::make_unique<kinematics::IiwaKinematics>(cc.striker);

  const std::vector<double>& limits = cc.atacom.velocity_limit;
  const kinematics::JointLimits hard = kinematics::iiwa14_limits();
  // The safety service's action path (common/safety), built from the same file by the same
  // function: filter, ATACOM, rank-loss fallback, the acceleration-aware scaling against the
  // driver's reference model, the command timing, the clamp.
  for (std::size_t i = 0; i < kActionSize; ++i) {
    velocity_limit_[i] = limits.size() == kActionSize ? limits[i] : hard.velocity[static_cast<int>(i)];
    action_gain_[i] = config_.action_scale * velocity_limit_[i];
  }
  path_ = safety::make_action_path(sc);
  timing_ = std::make_unique<safety::CommandTimingEstimator>(sc.timing, sc.control_period_s);
  const int n = constraints_->size();
  ws_->k = Eigen::VectorXd::Zero(n);
  ws_->jq = Eigen::MatrixXd::Zero(n, 7);
  ws_->jz = Eigen::MatrixXd::Zero(n, 0);
  const double tick = sim_->physics().timestep();
  ws_->ticks_per_period = static_cast<int>(std::lround(sim_->config().driver.control_period_s / tick));
  reset(0.5 * (config_.start.x_min + config_.start.x_max), 0.0);
}

HittingEnv::~HittingEnv() = default;

std::array<double, 2> HittingEnv::sample_start(std::mt19937_64& rng) const {
  return hitting_task::sample_start(config_.start, rng);
}

std::array<double, 2> HittingEnv::training_start(std::uint64_t episode) const {
  return hitting_task::training_start(config_.start, config_.seed, episode);
}

Observation HittingEnv::reset(double puck_x, double puck_y) {
  const physics::TableGeometry& t = sim_->physics().table();
  if (!std::isfinite(puck_x) || !std::isfinite(puck_y) || std::abs(puck_x) > t.half_length - t.puck_radius ||
      std::abs(puck_y) > t.half_width - t.puck_radius)
    throw std::invalid_argument("hitting_task: puck start outside the table");
  sim_->reset(puck_x, puck_y);
  if (puck_filter_) {
    // The estimator has tracked the resting puck through the reset: a quarter second of frames.
    puck_filter_->reset();
    pending_measurements_.clear();
    const physics::Simulation::CameraTiming c = sim_->camera_timing();
    const std::int64_t now = sim_->time_ns();
    std::normal_distribution<double> noise(0.0, config_.puck_observation.position_std_m);
    const auto& bias = sim_->config().profile.sensors.camera_calibration_error_m;
    for (int k = 30; k >= 1; --k)
      puck_filter_->update({now - k * c.period_ns, puck_x + bias[0] + noise(camera_rng_),
                            puck_y + bias[1] + noise(camera_rng_), 0.0, false});
    next_exposure_ns_ = now;
  }
  // The clock starts over: a new stream of stamps for the timing estimator, which keeps its fit.
  timing_->new_stream();
  path_->atacom().reset();
  path_->filter().reset();
  path_->sync_reference(sim_->joint_state().qd);  // at rest at home
  u_prev_.fill(0.0);
  last_command_.fill(0.0);
  stats_ = EpisodeStats{};
  stats_.puck_start_x = puck_x;
  stats_.puck_start_y = puck_y;
  in_violation_ = false;
  done_ = false;
  first_hit_ns_ = -1;
  measure_constraints();
  build_observation();
  reward_.reset(std::hypot(puck_x - mallet_[0], puck_y - mallet_[1]));
  return observation_;
}

void HittingEnv::observation_bounds(std::vector<double>& low, std::vector<double>& high) const {
  namespace ob = observation::obs;
  const physics::TableGeometry& t = sim_->physics().table();
  std::array<double, kObservationSize> h{};
  h[ob::kPuckPose + 0] = t.half_length;
  h[ob::kPuckPose + 1] = t.half_width;
  h[ob::kPuckPose + 2] = M_PI;
  h[ob::kPuckVelocity + 0] = 3.0;
  h[ob::kPuckVelocity + 1] = 3.0;
  h[ob::kPuckVelocity + 2] = 50.0;
  const kinematics::JointVector q_max = kinematics::iiwa14_limits().position_upper;
  for (std::size_t i = 0; i < 7; ++i) {
    h[ob::kJointPosition + i] = q_max[static_cast<int>(i)];
    h[ob::kJointVelocity + i] = velocity_limit_[i];
    h[ob::kPreviousAction + i] = action_gain_[i];
  }
  h[ob::kRelativePosition + 0] = 2.0 * t.half_length;
  h[ob::kRelativePosition + 1] = 2.0 * t.half_width;
  h[ob::kRelativePosition + 2] = 0.2;
  h[ob::kRelativeVelocity + 0] = 5.0;
  h[ob::kRelativeVelocity + 1] = 5.0;
  h[ob::kRelativeVelocity + 2] = 1.0;
  low.resize(kObservationSize);
  high.resize(kObservationSize);
  for (std::size_t i = 0; i < kObservationSize; ++i) {
    low[i] = -h[i];
    high[i] = h[i];
  }
}

Action HittingEnv::agent_action_for(const physics::JointArray& joint_velocity) {
  const physics::JointStateSample& js = sim_->joint_state();
  for (int i = 0; i < 7; ++i) ws_->q[i] = js.q[static_cast<std::size_t>(i)];
  observation::ActionVector tangent{};
  Action a{};
  if (!path_->tangent_action_for(ws_->q, joint_velocity, action_gain_, tangent)) return a;
  // Invert the filter u = r_u a_s + (1 - r_u) u_prev, then the agent's scaling.
  const double r = config_.safety.action_filter_ratio;
  for (std::size_t i = 0; i < kActionSize; ++i)
    a[i] = std::clamp((tangent[i] - (1.0 - r) * u_prev_[i]) / r / action_gain_[i], -1.0, 1.0);
  return a;
}

void HittingEnv::reset_residual_margin() { path_->reset_residual_margin(); }
double HittingEnv::command_latency_s() const { return path_->command_latency_s(); }
double HittingEnv::tracking_lag_s() const { return path_->tracking_lag_s(); }
safety::TimingEstimate HittingEnv::timing_estimate() const { return timing_->estimate(); }

void HittingEnv::update_timing() {
  const safety::CommandTimingConfig& t = config_.safety.timing;
  if (!t.identify) return;
  const safety::TimingEstimate e = timing_->estimate();
  if (!e.identified) return;
  if (e.latency_s > t.max_latency_s || e.tracking_lag_s > t.max_tracking_lag_s)
    throw std::runtime_error("hitting_task: command timing beyond the safety file's bounds: latency " +
                             std::to_string(e.latency_s) + " s (max " + std::to_string(t.max_latency_s) +
                             "), tracking lag " + std::to_string(e.tracking_lag_s) + " s (max " +
                             std::to_string(t.max_tracking_lag_s) + ")");
  path_->set_timing(e.latency_s, e.tracking_lag_s);
}

void HittingEnv::measure_constraints() {
  // What the safety path sees: the published joint state.
  {
    const physics::JointStateSample& js = sim_->joint_state();
    for (int i = 0; i < 7; ++i) ws_->q[i] = js.q[static_cast<std::size_t>(i)];
    constraints_->evaluate(ws_->q, ws_->empty, ws_->k, ws_->jq, ws_->jz);
    stats_.max_constraint_seen = std::max(stats_.max_constraint_seen, ws_->k.maxCoeff());
  }
  const physics::RobotState r = sim_->physics().robot_state();
  for (int i = 0; i < 7; ++i) ws_->q[i] = r.q[static_cast<std::size_t>(i)];
  constraints_->evaluate(ws_->q, ws_->empty, ws_->k, ws_->jq, ws_->jz);
  Eigen::Index row = 0;
  const double k = ws_->k.maxCoeff(&row);
  if (k > stats_.max_constraint) {
    stats_.max_constraint = k;
    stats_.max_constraint_row = static_cast<int>(row);
  }
  const bool violating = k > config_.violation_tolerance;
  if (violating) {
    ++stats_.violation_ticks;
    if (!in_violation_) ++stats_.violation_events;
  }
  in_violation_ = violating;
}

std::array<double, 21> HittingEnv::constraint_values() const {
  const physics::RobotState r = sim_->physics().robot_state();
  Eigen::VectorXd q(7);
  for (int i = 0; i < 7; ++i) q[i] = r.q[static_cast<std::size_t>(i)];
  const Eigen::VectorXd k = constraints_->values(q);
  std::array<double, 21> out{};
  for (std::size_t i = 0; i < out.size() && static_cast<Eigen::Index>(i) < k.size(); ++i)
    out[i] = k[static_cast<Eigen::Index>(i)];
  return out;
}

physics::PuckState HittingEnv::observed_puck() const {
  if (!puck_filter_) return sim_->physics().puck_state();
  const estimator::PuckEstimate e = puck_filter_->predict(sim_->joint_state().stamp_ns);
  physics::PuckState p;
  p.x = e.state[0];
  p.y = e.state[1];
  p.yaw = e.state[2];
  p.vx = e.state[3];
  p.vy = e.state[4];
  p.yaw_rate = e.state[5];
  return p;
}

void HittingEnv::camera_tick() {
  const physics::Simulation::CameraTiming c = sim_->camera_timing();
  const std::int64_t now = sim_->time_ns();
  // An exposure whose middle has passed: the puck then, with the detector's noise.
  if (now >= next_exposure_ns_ + c.exposure_ns / 2) {
    const physics::PuckState p = sim_->physics().puck_state();
    std::normal_distribution<double> noise(0.0, config_.puck_observation.position_std_m);
    std::normal_distribution<double> yaw_noise(0.0, config_.puck_observation.filter.yaw_std);
    // The calibration's error moves every measurement (the profile's camera_calibration_error_m).
    const auto& bias = sim_->config().profile.sensors.camera_calibration_error_m;
    PendingMeasurement pm;
    pm.m = {next_exposure_ns_ + c.exposure_ns / 2, p.x + bias[0] + noise(camera_rng_),
            p.y + bias[1] + noise(camera_rng_), p.yaw + yaw_noise(camera_rng_), true};
    pm.due_ns = next_exposure_ns_ + c.exposure_ns + c.latency_ns;
    if (std::abs(p.x) <= sim_->physics().table().half_length + 0.05 && std::abs(p.y) <= sim_->physics().table().half_width + 0.05)
      pending_measurements_.push_back(pm);
    next_exposure_ns_ += c.period_ns;
  }
  // The mallet of the published joint state, as every joint state gives it to the estimator.
  const physics::JointStateSample& js = sim_->joint_state();
  kinematics::JointVector q, qd;
  for (int i = 0; i < 7; ++i) {
    q[i] = js.q[static_cast<std::size_t>(i)];
    qd[i] = js.qd[static_cast<std::size_t>(i)];
  }
  const Eigen::Vector3d m = kinematics::robot_to_table(kinematics_->mallet_position(q));
  const Eigen::Vector3d mv = kinematics_->mallet_jacobian(q) * qd;
  puck_filter_->set_mallet(js.stamp_ns, m[0], m[1], mv[0], mv[1]);
  while (!pending_measurements_.empty() && pending_measurements_.front().due_ns <= now) {
    puck_filter_->update(pending_measurements_.front().m);
    pending_measurements_.pop_front();
  }
}

void HittingEnv::build_observation() {
  const physics::JointStateSample& js = sim_->joint_state();
  const physics::PuckState p = observed_puck();
  kinematics::JointVector q, qd;
  for (int i = 0; i < 7; ++i) {
    q[i] = js.q[static_cast<std::size_t>(i)];
    qd[i] = js.qd[static_cast<std::size_t>(i)];
  }
  const Eigen::Vector3d m = kinematics::robot_to_table(kinematics_->mallet_position(q));
  const Eigen::Vector3d mv = kinematics_->mallet_jacobian(q) * qd;
  ObservationInputs in;
  in.puck_pose = {p.x, p.y, p.yaw};
  in.puck_velocity = {p.vx, p.vy, p.yaw_rate};
  in.q = js.q;
  in.qd = js.qd;
  for (std::size_t i = 0; i < 3; ++i) {
    in.mallet_position[i] = m[static_cast<Eigen::Index>(i)];
    in.mallet_velocity[i] = mv[static_cast<Eigen::Index>(i)];
    mallet_[i] = in.mallet_position[i];
  }
  in.previous_action = u_prev_;
  observation_ = assemble_observation(in);
}

StepResult HittingEnv::step(const Action& action) {
  if (done_) throw std::logic_error("hitting_task: step() after the episode ended; call reset()");
  // Agent action -> tangent-space action (the safety service's units).
  bool invalid = false;
  observation::ActionVector sample{};
  for (std::size_t i = 0; i < kActionSize; ++i) {
    double a = action[i];
    if (!std::isfinite(a)) {
      a = 0.0;
      invalid = true;
    } else if (std::abs(a) > 1.0) {
      a = std::clamp(a, -1.0, 1.0);
      invalid = true;
    }
    sample[i] = a * action_gain_[i];
  }
  if (invalid) ++stats_.invalid_actions;

  // The safety service's action path at the measured joint state: filter, ATACOM (rank loss:
  // contraction only, the filter starts over), acceleration-aware scaling, clamp.
  const physics::JointStateSample& js = sim_->joint_state();
  for (int i = 0; i < 7; ++i) ws_->q[i] = js.q[static_cast<std::size_t>(i)];
  physics::JointArray command{};
  const safety::PathResult pr = path_->map_action(ws_->q, sample, command);
  if (pr.status == atacom::StepStatus::saturated) ++stats_.atacom_saturated;
  if (pr.outcome != safety::PathOutcome::mapped) ++stats_.atacom_not_ok;
  if (pr.acceleration_scale < 1.0) ++stats_.acceleration_scaled;
  if (pr.braking) ++stats_.braking_periods;
  u_prev_ = path_->filter().state();
  const physics::JointArray before = path_->reference();
  path_->commanded(command);
  const bool identify = config_.safety.timing.identify;
  // The command was computed at the joint state of js's stamp (the timing model's stamp).
  if (identify) timing_->on_command(js.stamp_ns, before, path_->reference());
  last_command_ = command;
  sim_->set_joint_velocity_command(command, sim_->time_ns());

  // One control period; constraints and the midline crossing at every tick.
  for (int k = 0; k < ws_->ticks_per_period; ++k) {
    const double x_before = sim_->physics().puck_state().x;
    sim_->step();
    if (identify) timing_->on_joint_state(sim_->joint_state().stamp_ns, sim_->joint_state().q);
    if (puck_filter_) camera_tick();
    measure_constraints();
    const physics::PuckState p = sim_->physics().puck_state();
    if (stats_.puck_speed_at_midline < 0.0 && x_before <= 0.0 && p.x > 0.0)
      stats_.puck_speed_at_midline = std::hypot(p.vx, p.vy);
    // The first hit: the mallet's speed at its onset, the puck's largest speed in the 0.1 s after.
    if (stats_.mallet_speed_at_hit < 0.0 && sim_->physics().events().mallet_hits > 0) {
      const physics::Vec3 mv = sim_->physics().mallet_pose().velocity;
      stats_.mallet_speed_at_hit = std::hypot(mv[0], mv[1]);
      first_hit_ns_ = sim_->time_ns();
    }
    if (first_hit_ns_ >= 0 && sim_->time_ns() - first_hit_ns_ <= 100000000)
      stats_.puck_speed_after_hit = std::max(stats_.puck_speed_after_hit, std::hypot(p.vx, p.vy));
  }
  ++stats_.steps;
  // Ten times a second, as the safety service does.
  if (identify && ++steps_since_timing_ >= 5) {
    steps_since_timing_ = 0;
    update_timing();
  }

  StepResult out;
  const physics::PuckState truth = sim_->physics().puck_state();
  const physics::RefereeEvents& ev = sim_->physics().events();
  stats_.mallet_hits = ev.mallet_hits;
  out.termination = classify(ev, truth);
  out.terminal = out.termination != Termination::kNone;
  if (!out.terminal && stats_.steps >= config_.horizon) out.termination = Termination::kHorizon;
  out.done = out.termination != Termination::kNone;

  build_observation();
  out.observation = observation_;
  const physics::PuckState p = observed_puck();
  out.terms = reward_.step(p.x, p.y, p.vx, mallet_[0], mallet_[1], out.terminal);
  out.reward = out.terms.total();
  stats_.episode_return += out.reward;
  stats_.reward_sums.approach += out.terms.approach;
  stats_.reward_sums.velocity += out.terms.velocity;
  stats_.reward_sums.goal += out.terms.goal;
  if (out.done) {
    done_ = true;
    stats_.termination = out.termination;
    stats_.success = out.termination == Termination::kSuccess;
  }
  return out;
}

}  // namespace airhockey::hitting_task
