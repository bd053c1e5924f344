#include "safety/safety_controller.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <stdexcept>

#include <Eigen/QR>

namespace airhockey::safety {

namespace ahc = airhockey::airhockey_constraints;

const char* to_string(Mode m) {
  switch (m) {
    case Mode::idle: return "idle";
    case Mode::episode: return "episode";
    case Mode::homing: return "homing";
    case Mode::fault: return "fault";
  }
  return "unknown";
}

const char* to_string(Fallback f) {
  switch (f) {
    case Fallback::none: return "none";
    case Fallback::zero_tangent: return "zero_tangent";
    case Fallback::hold: return "hold";
    case Fallback::stop: return "stop";
  }
  return "unknown";
}

const char* to_string(Guard g) {
  switch (g) {
    case Guard::late_action: return "late_action";
    case Guard::malformed_action: return "malformed_action";
    case Guard::unknown_episode: return "unknown_episode";
    case Guard::out_of_order: return "out_of_order";
    case Guard::stale_joint_state: return "stale_joint_state";
    case Guard::malformed_joint_state: return "malformed_joint_state";
    case Guard::constraint_violation: return "constraint_violation";
    case Guard::rank_deficient: return "rank_deficient";
  }
  return "unknown";
}

namespace {

std::int64_t now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

std::int64_t to_ns(double s) { return static_cast<std::int64_t>(std::llround(s * 1e9)); }

ahc::AirHockeyConstraintConfig nominal_constraints(const SafetyConfig& c, JointArray& true_limit,
                                                   JointArray& nominal_limit) {
  ahc::AirHockeyConstraintConfig k = c.nominal.constraints;
  if (k.atacom.velocity_limit.size() != static_cast<std::size_t>(kNumJoints))
    throw std::invalid_argument("safety: nominal_model constraints need 7 velocity limits (atacom.velocity_limit)");
  for (int i = 0; i < kNumJoints; ++i) {
    const auto u = static_cast<std::size_t>(i);
    true_limit[u] = k.atacom.velocity_limit[u];
    nominal_limit[u] = c.nominal.velocity_limit_scale * true_limit[u];
    k.atacom.velocity_limit[u] = nominal_limit[u];
  }
  k.atacom.period = c.control_period_s;
  return k;
}

}  // namespace

SafetyController::SafetyController(const SafetyConfig& config)
    : config_(config), constraints_(kNumJoints) {
  validate(config_);
  const auto k = nominal_constraints(config_, true_limit_, nominal_limit_);
  atacom_ = ahc::make_controller(k);
  constraints_ = ahc::make_constraint_set(k);
  for (int i = 0; i < kNumJoints; ++i) {
    const auto u = static_cast<std::size_t>(i);
    action_limit_[u] = config_.guards.action_limit_scale * nominal_limit_[u];
  }

  // Home pose: IK of the configured mallet point from the seed.
  kinematics::StrikerGeometry g;
  g.flange_length = k.striker.flange_length;
  g.striker_length = k.striker.striker_length;
  g.mallet_tip_offset = k.striker.mallet_tip_offset;
  const kinematics::IiwaKinematics kin(g);
  kinematics::JointVector seed, q;
  for (int i = 0; i < kNumJoints; ++i) seed[i] = config_.homing.seed[static_cast<std::size_t>(i)];
  const Eigen::Vector3d target(config_.homing.mallet_position[0], config_.homing.mallet_position[1],
                               config_.homing.mallet_position[2]);
  if (!kin.solve_mallet_ik(target, seed, q, 1e-7, 500))
    throw std::runtime_error("safety: no inverse kinematics solution for the home mallet position");
  for (int i = 0; i < kNumJoints; ++i) home_[static_cast<std::size_t>(i)] = q[i];
  const Eigen::VectorXd home_k = constraints_.values(q);
  if (home_k.maxCoeff() > 0.0)
    throw std::invalid_argument("safety: the home pose violates a constraint (" +
                                constraints_.row_name(static_cast<int>(std::distance(
                                    home_k.data(), std::max_element(home_k.data(), home_k.data() + home_k.size())))) +
                                ")");

  period_ns_ = to_ns(config_.control_period_s);
  action_timeout_ns_ = to_ns(config_.guards.action_timeout_s);
  js_max_age_ns_ = to_ns(config_.guards.joint_state_max_age_s);
  js_timeout_wall_ns_ = to_ns(config_.guards.joint_state_timeout_wall_s);

  const int n = atacom_->action_dim();
  q_ = Eigen::VectorXd::Zero(kNumJoints);
  u_prev_ = Eigen::VectorXd::Zero(n);
  a_ = Eigen::VectorXd::Zero(n);
  zero_action_ = Eigen::VectorXd::Zero(n);
  u_safe_ = Eigen::VectorXd::Zero(kNumJoints);
  k_ = Eigen::VectorXd::Zero(constraints_.size());
  jq_ = Eigen::MatrixXd::Zero(constraints_.size(), kNumJoints);
  jz_ = Eigen::MatrixXd::Zero(constraints_.size(), 0);
  empty_ = Eigen::VectorXd::Zero(0);
  status_.constraint_values.fill(0.0);
}

void SafetyController::latch_fault(const std::string& reason) {
  if (status_.mode != Mode::fault) status_.fault_reason = reason;
  status_.mode = Mode::fault;
}

bool SafetyController::violating() const {
  return status_.have_joint_state && status_.max_constraint_current > config_.guards.violation_tolerance;
}

void SafetyController::measure_constraints() {
  for (int i = 0; i < kNumJoints; ++i) q_[i] = js_.position[static_cast<std::size_t>(i)];
  jq_.setZero();
  constraints_.evaluate(q_, empty_, k_, jq_, jz_);
  int row = 0;
  double max_k = k_[0];
  for (int i = 0; i < k_.size(); ++i) {
    status_.constraint_values[static_cast<std::size_t>(i)] = k_[i];
    if (k_[i] > max_k) {
      max_k = k_[i];
      row = i;
    }
  }
  status_.max_constraint_current = max_k;
  if (max_k > status_.max_constraint_episode) {
    status_.max_constraint_episode = max_k;
    status_.max_constraint_row = row;
  }
  status_.max_constraint_total = std::max(status_.max_constraint_total, max_k);

  const auto& g = config_.guards;
  if (max_k > g.violation_tolerance) {
    ++status_.violating_joint_states_total;
    if (!in_violation_) {
      // One violation = one run of violating joint states.
      in_violation_ = true;
      ++status_.violations_total;
      if (status_.mode == Mode::episode || status_.mode == Mode::homing) ++status_.violations_episode;
      count(Guard::constraint_violation);
    }
    if (max_k > g.fault_threshold && status_.mode != Mode::fault)
      latch_fault(ahc::row_name(row) + " = " + std::to_string(max_k) + " beyond the fault threshold");
  } else {
    in_violation_ = false;
  }
}

Command SafetyController::on_joint_state(const JointStateInput& js, std::int64_t wall_ns) {
  ++status_.joint_states;
  const auto& hard = config_.nominal.constraints.joint_position_limit;
  for (int i = 0; i < kNumJoints; ++i) {
    const auto u = static_cast<std::size_t>(i);
    // Beyond the hard limits by more than 0.1 rad is physically impossible: a broken sample.
    if (!std::isfinite(js.position[u]) || !std::isfinite(js.velocity[u]) ||
        std::abs(js.position[u]) > hard[u] + 0.1) {
      count(Guard::malformed_joint_state);
      return {};
    }
  }
  if (status_.have_joint_state && js.stamp_ns <= js_.stamp_ns) {
    // A repeated or older joint state: the newest one stays.
    count(Guard::stale_joint_state);
    return {};
  }
  js_ = js;
  js_wall_ns_ = wall_ns;
  if (!status_.have_joint_state) {
    status_.have_joint_state = true;
    last_command_stamp_ = js.stamp_ns - period_ns_;  // idle: a hold at once
  }
  measure_constraints();

  const std::int64_t since = js_.stamp_ns - last_command_stamp_;
  switch (status_.mode) {
    case Mode::idle:
      if (since >= period_ns_) return hold_command();
      break;
    case Mode::homing:
      if (js_.stamp_ns - homing_start_ns_ > to_ns(config_.homing.timeout_s)) {
        latch_fault("homing did not reach the home pose within " + std::to_string(config_.homing.timeout_s) + " s");
        return stop_command();
      }
      if (since >= period_ns_) return homing_command();
      break;
    case Mode::fault:
      if (since >= period_ns_) return stop_command();
      break;
    case Mode::episode:
      if (since >= (late_ ? period_ns_ : action_timeout_ns_)) {
        // No action in time: this period runs on drift compensation and contraction alone.
        count(Guard::late_action);
        late_ = true;
        ++late_since_action_;
        u_prev_.setZero();
        return zero_tangent_command();
      }
      break;
  }
  return {};
}

Command SafetyController::on_action(const ActionInput& a, std::int64_t wall_ns) {
  if (status_.mode == Mode::fault && a.episode_id == status_.episode_id) {
    // The learner keeps acting during a fault: it gets the controlled stop and sees the mode.
    Command c = stop_command();
    c.step = a.step;
    return c;
  }
  if (status_.mode != Mode::episode || a.episode_id != status_.episode_id) {
    count(Guard::unknown_episode);
    return {};
  }
  if (have_step_ && (a.step <= last_step_ || a.stamp_ns < last_action_stamp_)) {
    count(Guard::out_of_order);
    return {};
  }
  if (have_step_ && a.step > last_step_ + 1) {
    // Missing steps the late guard did not already cover.
    const std::uint64_t gap = a.step - last_step_ - 1;
    if (gap > late_since_action_) status_.guards[static_cast<int>(Guard::late_action)] += gap - late_since_action_;
  }
  have_step_ = true;
  last_step_ = a.step;
  last_action_stamp_ = a.stamp_ns;
  late_ = false;
  late_since_action_ = 0;

  Command c;
  bool malformed = a.data == nullptr || static_cast<int>(a.size) != atacom_->action_dim();
  for (std::size_t i = 0; !malformed && i < a.size; ++i)
    if (!std::isfinite(a.data[i]) || std::abs(a.data[i]) > action_limit_[std::min<std::size_t>(i, kNumJoints - 1)])
      malformed = true;
  const bool stale = !status_.have_joint_state || a.stamp_ns - js_.stamp_ns > js_max_age_ns_ ||
                     wall_ns - js_wall_ns_ > js_timeout_wall_ns_;
  if (malformed) {
    count(Guard::malformed_action);
    u_prev_.setZero();
    c = stale ? hold_command() : zero_tangent_command();
  } else if (stale) {
    count(Guard::stale_joint_state);
    u_prev_.setZero();
    c = hold_command();
  } else if (violating()) {
    // Beyond a bound: contraction only until the constraint is back within its tolerance.
    u_prev_.setZero();
    c = zero_tangent_command();
  } else {
    ++status_.actions_accepted;
    const double r = config_.action_filter_ratio;
    for (int i = 0; i < a_.size(); ++i) a_[i] = r * a.data[i] + (1.0 - r) * u_prev_[i];
    JointArray v{};
    const auto st = run_atacom(a_, v);
    if (st == atacom::StepStatus::rank_deficient || st == atacom::StepStatus::infeasible) {
      count(Guard::rank_deficient);
      u_prev_.setZero();
      c = zero_tangent_command();
    } else if (st == atacom::StepStatus::invalid_input || st == atacom::StepStatus::dimension_mismatch) {
      u_prev_.setZero();
      c = hold_command();
    } else {
      u_prev_ = a_;
      c = make_command(Fallback::none);
      c.velocity = v;
      finalize(c);
    }
  }
  c.step = a.step;
  status_.step = a.step;
  return c;
}

Command SafetyController::on_episode_control(EpisodeCommand command, std::uint64_t episode_id) {
  switch (command) {
    case EpisodeCommand::start:
      if (status_.mode == Mode::fault) break;  // refused until cleared
      status_.mode = Mode::episode;
      status_.episode_id = episode_id;
      status_.violations_episode = 0;
      status_.max_constraint_episode = status_.have_joint_state ? status_.max_constraint_current : -1e9;
      status_.step = 0;
      have_step_ = false;
      late_ = false;
      late_since_action_ = 0;
      last_action_stamp_ = js_.stamp_ns;
      last_command_stamp_ = js_.stamp_ns;  // the first action is due from now
      in_violation_ = violating();
      u_prev_.setZero();
      break;
    case EpisodeCommand::stop:
    case EpisodeCommand::abort:
      if ((status_.mode == Mode::episode && episode_id == status_.episode_id) || status_.mode == Mode::homing) {
        status_.mode = Mode::idle;
      } else if (status_.mode != Mode::fault) {
        count(Guard::unknown_episode);
      }
      break;
    case EpisodeCommand::home:
      if (status_.mode == Mode::fault) break;
      status_.mode = Mode::homing;
      status_.episode_id = episode_id;
      status_.violations_episode = 0;
      status_.max_constraint_episode = status_.have_joint_state ? status_.max_constraint_current : -1e9;
      homing_start_ns_ = js_.stamp_ns;
      last_command_stamp_ = js_.stamp_ns - period_ns_;  // the first homing command at once
      break;
    case EpisodeCommand::clear_fault:
      if (status_.mode == Mode::fault) {
        status_.mode = Mode::idle;
        status_.fault_reason.clear();
      }
      break;
  }
  return {};
}

Command SafetyController::on_wall_clock(std::int64_t wall_ns) {
  if (!status_.have_joint_state || status_.mode == Mode::idle) return {};
  if (wall_ns - js_wall_ns_ <= js_timeout_wall_ns_) return {};
  // The joint states stopped: hold, once per control period of our own clock.
  if (wall_ns - stale_wall_command_ns_ < period_ns_) return {};
  stale_wall_command_ns_ = wall_ns;
  count(Guard::stale_joint_state);
  u_prev_.setZero();
  return hold_command();
}

atacom::StepStatus SafetyController::run_atacom(const Eigen::Ref<const Eigen::VectorXd>& a, JointArray& velocity) {
  const double lead = config_.state_prediction_s;
  for (int i = 0; i < kNumJoints; ++i)
    q_[i] = js_.position[static_cast<std::size_t>(i)] + lead * js_.velocity[static_cast<std::size_t>(i)];
  const std::int64_t t0 = now_ns();
  const atacom::StepResult r = atacom_->step(q_, a, u_safe_);
  status_.compute_ns = now_ns() - t0;
  status_.atacom_status = r.status;
  for (int i = 0; i < kNumJoints; ++i) velocity[static_cast<std::size_t>(i)] = u_safe_[i];
  // A rank loss also hides behind "saturated" (the status reports the last thing that happened).
  const int rows = atacom_->num_inequality() + atacom_->num_equality();
  if (r.rank < rows && (r.status == atacom::StepStatus::ok || r.status == atacom::StepStatus::saturated)) {
    status_.atacom_status = atacom::StepStatus::rank_deficient;
    return atacom::StepStatus::rank_deficient;
  }
  return r.status;
}

Command SafetyController::make_command(Fallback fallback) {
  Command c;
  c.publish = true;
  c.stamp_ns = js_.stamp_ns;
  c.episode_id = status_.episode_id;
  c.step = status_.step;
  c.period_s = config_.control_period_s;
  c.fallback = fallback;
  return c;
}

void SafetyController::finalize(Command& c) {
  // The change from the last command, scaled as a whole into the acceleration limit.
  const double acc = config_.nominal.acceleration_limit_scale;
  if (acc > 0.0 && c.fallback == Fallback::none) {
    double s = 1.0;
    for (int i = 0; i < kNumJoints; ++i) {
      const auto u = static_cast<std::size_t>(i);
      const double dv = std::abs(c.velocity[u] - last_velocity_[u]);
      const double room = acc * config_.nominal.acceleration_per_velocity * true_limit_[u] * config_.control_period_s;
      if (dv > room) s = std::min(s, room / dv);
    }
    for (int i = 0; i < kNumJoints; ++i) {
      const auto u = static_cast<std::size_t>(i);
      c.velocity[u] = last_velocity_[u] + s * (c.velocity[u] - last_velocity_[u]);
    }
  }
  // The last line: finite and within the true limits, whatever came before.
  for (int i = 0; i < kNumJoints; ++i) {
    const auto u = static_cast<std::size_t>(i);
    double v = c.velocity[u];
    if (!std::isfinite(v)) {
      c.velocity.fill(0.0);
      c.fallback = Fallback::hold;
      break;
    }
    c.velocity[u] = std::clamp(v, -true_limit_[u], true_limit_[u]);
  }
  last_velocity_ = c.velocity;
  last_command_stamp_ = c.stamp_ns;
  status_.fallback = c.fallback;
  ++status_.commands;
}

Command SafetyController::zero_tangent_command() {
  if (!status_.have_joint_state) return hold_command();
  Command c = make_command(Fallback::zero_tangent);
  const auto st = run_atacom(zero_action_, c.velocity);
  if (st == atacom::StepStatus::rank_deficient || st == atacom::StepStatus::infeasible) count(Guard::rank_deficient);
  if (st == atacom::StepStatus::invalid_input || st == atacom::StepStatus::dimension_mismatch) return hold_command();
  finalize(c);
  return c;
}

Command SafetyController::hold_command() {
  Command c = make_command(status_.mode == Mode::fault ? Fallback::stop : Fallback::hold);
  c.velocity.fill(0.0);
  finalize(c);
  return c;
}

Command SafetyController::stop_command() {
  // Controlled stop: every joint ramps to zero within stop_time_s.
  Command c = make_command(Fallback::stop);
  const double frac = config_.control_period_s / config_.guards.stop_time_s;
  for (int i = 0; i < kNumJoints; ++i) {
    const auto u = static_cast<std::size_t>(i);
    const double step = frac * true_limit_[u];
    const double v = last_velocity_[u];
    c.velocity[u] = std::abs(v) <= step ? 0.0 : v - std::copysign(step, v);
  }
  finalize(c);
  return c;
}

Command SafetyController::homing_command() {
  const auto& h = config_.homing;
  bool home = true;
  Eigen::Matrix<double, kNumJoints, 1> vd;
  for (int i = 0; i < kNumJoints; ++i) {
    const auto u = static_cast<std::size_t>(i);
    const double e = home_[u] - js_.position[u];
    if (std::abs(e) > h.position_tolerance || std::abs(js_.velocity[u]) > h.velocity_tolerance) home = false;
    const double cap = h.speed_scale * nominal_limit_[u];
    vd[i] = std::clamp(h.gain * e, -cap, cap);
  }
  if (home) {
    status_.mode = Mode::idle;
    return hold_command();
  }
  // The tangent-space action whose joint part B_top a comes closest to the desired velocity,
  // through the same ATACOM step as the learner's actions.
  JointArray v{};
  auto st = run_atacom(zero_action_, v);
  if (st == atacom::StepStatus::ok || st == atacom::StepStatus::saturated) {
    const Eigen::MatrixXd& b = atacom_->tangent_basis();
    const Eigen::Matrix<double, kNumJoints, kNumJoints> b_top = b.topRows(kNumJoints).leftCols(kNumJoints);
    const Eigen::Matrix<double, kNumJoints, 1> drift_part(u_safe_.data());
    Eigen::Matrix<double, kNumJoints, 1> act = b_top.colPivHouseholderQr().solve(vd - drift_part);
    for (int i = 0; i < kNumJoints; ++i) {
      const double lim = action_limit_[static_cast<std::size_t>(i)];
      a_[i] = std::isfinite(act[i]) ? std::clamp(act[i], -lim, lim) : 0.0;
    }
    st = run_atacom(a_, v);
  }
  if (st == atacom::StepStatus::rank_deficient || st == atacom::StepStatus::infeasible) {
    count(Guard::rank_deficient);
    return zero_tangent_command();
  }
  if (st == atacom::StepStatus::invalid_input || st == atacom::StepStatus::dimension_mismatch) return hold_command();
  Command c = make_command(Fallback::none);
  c.velocity = v;
  finalize(c);
  return c;
}

}  // namespace airhockey::safety
