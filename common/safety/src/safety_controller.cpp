#include "safety/safety_controller.hpp"

#include <algorithm>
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

std::int64_t to_ns(double s) { return static_cast<std::int64_t>(std::llround(s * 1e9)); }

}  // namespace

SafetyController::SafetyController(const SafetyConfig& config)
    : config_(config), constraints_(kNumJoints) {
  validate(config_);
  const auto k = nominal_constraint_config(config_);
  for (int i = 0; i < kNumJoints; ++i) {
    const auto u = static_cast<std::size_t>(i);
    true_limit_[u] = config_.nominal.constraints.atacom.velocity_limit[u];
    nominal_limit_[u] = k.atacom.velocity_limit[u];
  }
  path_ = make_action_path(config_);
  timing_ = std::make_unique<CommandTimingEstimator>(config_.timing, config_.control_period_s);
  status_.command_latency_s = config_.timing.latency_s;
  status_.tracking_lag_s = config_.timing.tracking_lag_s;
  constraints_ = ahc::make_constraint_set(k);
  for (int i = 0; i < kNumJoints; ++i) {
    const auto u = static_cast<std::size_t>(i);
    action_limit_[u] = config_.guards.action_limit_scale * nominal_limit_[u];
    joint_bound_[u] = k.joint_limit_scale * k.joint_position_limit[u];
  }

  // Home pose: IK of the configured mallet point from the seed.
  kin_ = std::make_unique<kinematics::IiwaKinematics>(k.striker);
  const kinematics::IiwaKinematics& kin = *kin_;
  kinematics::JointVector seed, q;
  for (int i = 0; i < kNumJoints; ++i) seed[i] = config_.homing.seed[static_cast<std::size_t>(i)];
  const Eigen::Vector3d target(config_.homing.mallet_position[0], config_.homing.mallet_position[1],
                               config_.homing.mallet_position[2]);
  if (!kin.solve_mallet_ik(target, seed, q, 1e-7, 500))
    throw std::runtime_error("safety: no inverse kinematics solution for the home mallet position");
  for (int i = 0; i < kNumJoints; ++i) home_[static_cast<std::size_t>(i)] = q[i];
  home_mallet_ = kin.mallet_position(q);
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

  q_ = Eigen::VectorXd::Zero(kNumJoints);
  q_atacom_ = Eigen::VectorXd::Zero(kNumJoints);
  a_ = Eigen::VectorXd::Zero(kNumJoints);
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
    // Beyond the hard limits by more than 0.1 rad, or faster than 1.5 x the velocity limit, is
    // physically impossible: a broken sample (the action path's driver model is synchronised to
    // measured velocities).
    if (!std::isfinite(js.position[u]) || !std::isfinite(js.velocity[u]) ||
        std::abs(js.position[u]) > hard[u] + 0.1 || std::abs(js.velocity[u]) > 1.5 * true_limit_[u]) {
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
  if (config_.timing.identify) {
    timing_->on_joint_state(js.stamp_ns, js.position);
    // Ten times a second of joint states (1 kHz): the estimate costs O(hypotheses).
    if (status_.joint_states - timing_checked_at_ >= 100) {
      timing_checked_at_ = status_.joint_states;
      update_timing();
    }
  }
  if (!status_.have_joint_state) {
    status_.have_joint_state = true;
    last_command_stamp_ = js.stamp_ns - period_ns_;  // idle: a hold at once
  }
  measure_constraints();

  // The joint state a waiting action was decided on.
  if (pending_ && js_.stamp_ns >= pending_action_.stamp_ns) {
    pending_ = false;
    if (status_.mode == Mode::episode && pending_action_.episode_id == status_.episode_id)
      return act(pending_action_, false, wall_ns);
  }

  const std::int64_t since = js_.stamp_ns - last_command_stamp_;
  // Periodic commands (idle hold, homing, fault stop, repeated late fallbacks) fall on the control
  // grid of the joint clock (whole multiples of the period), as the agent's and the estimator's
  // ticks do, so that a command sent off the grid (at an action or an episode control) does not
  // shift the later ones. A lock-step simulator waits at a grid boundary for its command: one
  // due later than the boundary would come only after its timeout, and then a period late.
  std::int64_t grid = last_command_stamp_ / period_ns_;
  if (last_command_stamp_ % period_ns_ < 0) --grid;  // floor for negative stamps
  const bool tick = js_.stamp_ns >= (grid + 1) * period_ns_;
  switch (status_.mode) {
    case Mode::idle:
      // Idle holds the arm; an arm still moving (a STOP mid-motion) first brakes through the
      // action path, along the straight line in velocity space towards the drift/contraction
      // command: a zero command would let the driver brake each joint on its own, off the
      // tangent space (at the new speeds the mallet overshot its band by up to 1.6 mm that way).
      if (tick) return reference_moving() ? braking_hold_command() : hold_command();
      break;
    case Mode::homing:
      if (status_.pa10_in_workspace) homing_start_ns_ = js_.stamp_ns;  // held: the timeout waits
      if (js_.stamp_ns - homing_start_ns_ > to_ns(config_.homing.timeout_s)) {
        std::string q;
        for (double x : js_.position) q += " " + std::to_string(x).substr(0, 6);
        latch_fault("homing did not reach the home pose within " + std::to_string(config_.homing.timeout_s) +
                    " s; q =" + q);
        return stop_command();
      }
      if (tick) return homing_command();
      break;
    case Mode::fault:
      if (tick) return stop_command();
      break;
    case Mode::episode:
      if (late_ ? tick : since >= action_timeout_ns_) {
        // No action in time: this period runs on drift compensation and contraction alone.
        count(Guard::late_action);
        late_ = true;
        ++late_since_action_;
        path_->filter().reset();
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
  // Decided on a world state whose control period is over: the newest joint state is at or past
  // the next boundary, so that period ran on another command (idle's hold before the START reached
  // us, the late guard's fallback, a lock-step simulator's timeout). Applied now it would stand
  // for the current period, whose own action is on its way: in lock-step every later action then
  // runs a period after its world state, for the rest of the episode. Dropped, the current period
  // waits for its own action (in real time the late guard holds the arm meanwhile).
  if (status_.have_joint_state && a.stamp_ns + period_ns_ <= js_.stamp_ns) {
    ++status_.actions_expired;
    have_step_ = true;
    last_step_ = a.step;
    last_action_stamp_ = a.stamp_ns;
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

  bool malformed = a.data == nullptr || static_cast<int>(a.size) != action_dim();
  for (std::size_t i = 0; !malformed && i < a.size; ++i)
    if (!std::isfinite(a.data[i]) || std::abs(a.data[i]) > action_limit_[std::min<std::size_t>(i, kNumJoints - 1)])
      malformed = true;
  // Decided on a joint state that has not reached us yet (the learner's reader heard it first:
  // in lock-step the simulator publishes a period's joint states at once): wait for it, so that
  // ATACOM runs at the state the action was chosen for. A newer action replaces a waiting one.
  if (!malformed && status_.have_joint_state && a.stamp_ns > js_.stamp_ns &&
      a.stamp_ns - js_.stamp_ns <= js_max_age_ns_ && wall_ns - js_wall_ns_ <= js_timeout_wall_ns_) {
    pending_ = true;
    pending_action_ = a;
    for (std::size_t i = 0; i < pending_data_.size(); ++i) pending_data_[i] = a.data[i];
    pending_action_.data = pending_data_.data();
    pending_wall_ns_ = wall_ns;
    ++status_.actions_deferred;
    return {};
  }
  pending_ = false;
  return act(a, malformed, wall_ns);
}

Command SafetyController::act(const ActionInput& a, bool malformed, std::int64_t wall_ns) {
  Command c;
  const bool stale = !status_.have_joint_state || a.stamp_ns - js_.stamp_ns > js_max_age_ns_ ||
                     wall_ns - js_wall_ns_ > js_timeout_wall_ns_;
  if (malformed) {
    count(Guard::malformed_action);
    path_->filter().reset();
    c = stale ? hold_command() : zero_tangent_command();
  } else if (stale) {
    count(Guard::stale_joint_state);
    path_->filter().reset();
    c = hold_command();
  } else if (violating()) {
    // Beyond a bound: contraction only until the constraint is back within its tolerance.
    path_->filter().reset();
    c = zero_tangent_command();
  } else {
    ++status_.actions_accepted;
    observation::ActionVector sample{};
    for (std::size_t i = 0; i < sample.size(); ++i) sample[i] = a.data[i];
    JointArray v{};
    check_reference();
    const PathResult r = path_->map_action(atacom_position(), sample, v);
    note(r);
    switch (r.outcome) {
      case PathOutcome::mapped:
        c = make_command(Fallback::none);
        break;
      case PathOutcome::zero_tangent:  // the path already fell back to contraction only
        count(Guard::rank_deficient);
        c = make_command(Fallback::zero_tangent);
        break;
      case PathOutcome::invalid:
        break;
    }
    if (r.outcome == PathOutcome::invalid) {
      c = hold_command();
    } else {
      c.velocity = v;
      finalize(c);
    }
  }
  // The command is for the period the action was decided for: when the action's observation is
  // newer than the joint state it was computed at (a waiting action that timed out), the command
  // carries the action's stamp. A lock-step simulator then never takes it for a period that
  // already ran.
  if (c.publish && a.stamp_ns > c.stamp_ns) {
    c.stamp_ns = a.stamp_ns;
    last_command_stamp_ = c.stamp_ns;
  }
  c.step = a.step;
  status_.step = a.step;
  return c;
}

Command SafetyController::on_episode_control(EpisodeCommand command, std::uint64_t episode_id) {
  pending_ = false;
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
      path_->filter().reset();
      path_->sync_reference(js_.velocity);
      break;
    case EpisodeCommand::stop:
    case EpisodeCommand::abort:
      if (status_.mode == Mode::episode && episode_id == status_.episode_id) {
        status_.mode = Mode::idle;
        // The STOP came before the action on the newest world state (the coordinator decided on
        // it first): that control period has no command yet. Idle's command goes now; waiting
        // for the next grid boundary would leave a lock-step simulator waiting out its timeout.
        if (status_.have_joint_state && period_ns_ > 0) {
          std::int64_t period_start = js_.stamp_ns / period_ns_;
          if (js_.stamp_ns % period_ns_ < 0) --period_start;
          if (period_start * period_ns_ > last_command_stamp_) {
            ++status_.stop_commands_at_once;
            return reference_moving() ? braking_hold_command() : hold_command();
          }
        }
      } else if (status_.mode == Mode::homing) {
        status_.mode = Mode::idle;
      } else if (status_.mode != Mode::fault) {
        count(Guard::unknown_episode);
      }
      break;
    case EpisodeCommand::home:
      if (status_.mode == Mode::fault) break;
      status_.mode = Mode::homing;
      status_.episode_id = episode_id;
      status_.step = 0;  // the homing's commands are no action's (not the last episode's step)
      status_.violations_episode = 0;
      status_.max_constraint_episode = status_.have_joint_state ? status_.max_constraint_current : -1e9;
      homing_start_ns_ = js_.stamp_ns;
      path_->filter().reset();
      path_->sync_reference(js_.velocity);
      // The first homing command comes on the next boundary of the control grid (on_joint_state),
      // a whole period after the last hold: never two commands closer than the driver's reach.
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
  if (pending_ && wall_ns - pending_wall_ns_ > js_max_age_ns_) {
    // The joint state a waiting action was decided on did not come: act on the newest one.
    pending_ = false;
    if (status_.mode == Mode::episode && pending_action_.episode_id == status_.episode_id)
      return act(pending_action_, false, wall_ns);
  }
  if (!status_.have_joint_state || status_.mode == Mode::idle) return {};
  if (wall_ns - js_wall_ns_ <= js_timeout_wall_ns_) return {};
  // The joint states stopped: hold, once per control period of our own clock.
  if (wall_ns - stale_wall_command_ns_ < period_ns_) return {};
  stale_wall_command_ns_ = wall_ns;
  count(Guard::stale_joint_state);
  path_->filter().reset();
  return hold_command();
}

const Eigen::VectorXd& SafetyController::atacom_position() {
  for (int i = 0; i < kNumJoints; ++i) q_atacom_[i] = js_.position[static_cast<std::size_t>(i)];
  return q_atacom_;
}

void SafetyController::update_timing() {
  const TimingEstimate e = timing_->estimate();
  status_.timing = e;
  if (!e.identified) return;
  const auto& t = config_.timing;
  if (e.latency_s > t.max_latency_s || e.tracking_lag_s > t.max_tracking_lag_s) {
    // The robot takes commands later than the path can protect: refuse to run.
    if (status_.mode != Mode::fault)
      latch_fault("command timing beyond its bounds: latency " + std::to_string(e.latency_s * 1e3).substr(0, 5) +
                  " ms (command_timing.max_latency_s " + std::to_string(t.max_latency_s * 1e3).substr(0, 5) +
                  " ms), tracking lag " + std::to_string(e.tracking_lag_s * 1e3).substr(0, 5) +
                  " ms (max_tracking_lag_s " + std::to_string(t.max_tracking_lag_s * 1e3).substr(0, 5) + " ms)");
    return;
  }
  if (path_->set_timing(e.latency_s, e.tracking_lag_s)) {
    status_.command_latency_s = e.latency_s;
    status_.tracking_lag_s = e.tracking_lag_s;
    status_.timing_identified = true;
  }
}

void SafetyController::note(const PathResult& r) {
  status_.compute_ns = r.atacom_ns;
  status_.atacom_status = r.status;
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

void SafetyController::on_pa10_state(bool in_shared_workspace) { status_.pa10_in_workspace = in_shared_workspace; }

bool SafetyController::homed_and_holding() const {
  if (status_.mode != Mode::idle || !status_.have_joint_state) return false;
  const auto& h = config_.homing;
  for (std::size_t i = 0; i < static_cast<std::size_t>(kNumJoints); ++i)
    if (!(std::abs(js_.position[i] - home_[i]) <= h.position_tolerance) ||
        !(std::abs(js_.velocity[i]) <= h.velocity_tolerance))
      return false;
  return true;
}

void SafetyController::apply_pa10_interlock(Command& c) {
  if (!status_.pa10_in_workspace) return;
  bool moves = false;
  for (double v : c.velocity) moves = moves || v != 0.0;
  if (!moves) return;
  // Never faster than the last command, ramping to zero within stop_time_s: from rest, a hold.
  const double frac = config_.control_period_s / config_.guards.stop_time_s;
  bool at_rest = true;
  for (int i = 0; i < kNumJoints; ++i) {
    const auto u = static_cast<std::size_t>(i);
    const double step = frac * true_limit_[u];
    const double v = last_velocity_[u];
    c.velocity[u] = std::abs(v) <= step ? 0.0 : v - std::copysign(step, v);
    at_rest = at_rest && c.velocity[u] == 0.0;
  }
  c.fallback = at_rest ? Fallback::hold : Fallback::stop;
  ++status_.pa10_interlock_holds;
}

void SafetyController::finalize(Command& c) {
  apply_pa10_interlock(c);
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
  const JointArray before = path_->reference();
  path_->commanded(c.velocity);  // the driver's reference model follows what is sent
  if (config_.timing.identify) timing_->on_command(c.stamp_ns, before, path_->reference());
  last_command_stamp_ = c.stamp_ns;
  status_.fallback = c.fallback;
  ++status_.commands;
}

Command SafetyController::zero_tangent_command() {
  if (!status_.have_joint_state) return hold_command();
  Command c = make_command(Fallback::zero_tangent);
  const PathResult r = path_->map_zero(atacom_position(), c.velocity);
  note(r);
  if (r.outcome == PathOutcome::zero_tangent) count(Guard::rank_deficient);
  if (r.outcome == PathOutcome::invalid) return hold_command();
  finalize(c);
  return c;
}

Command SafetyController::braking_hold_command() {
  // The zero-tangent command (step 4 brakes it towards u_drift), reported as the hold it leads to.
  Command c = make_command(Fallback::hold);
  const PathResult r = path_->map_zero(atacom_position(), c.velocity);
  note(r);
  if (r.outcome == PathOutcome::invalid) return hold_command();
  finalize(c);
  return c;
}

bool SafetyController::reference_moving() const {
  // The driver's reference faster than a hundredth of a period's reach on some joint.
  const JointArray& ref = path_->reference();
  for (int i = 0; i < kNumJoints; ++i) {
    const auto u = static_cast<std::size_t>(i);
    if (std::abs(ref[u]) > 0.01 * path_->config().reference_step[u]) return true;
  }
  return false;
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

void SafetyController::check_reference() {
  // The driver model feeds the acceleration-aware step (and its braking command starts from it):
  // a model that disagrees with the measured velocity by more than three periods' reach on some
  // joint (a bad sample at START, a driver that re-synchronised itself, commands lost on the way)
  // is set to the measurement. Tracking alone keeps the two within about one period's reach.
  const JointArray& ref = path_->reference();
  for (int i = 0; i < kNumJoints; ++i) {
    const auto u = static_cast<std::size_t>(i);
    if (std::abs(ref[u] - js_.velocity[u]) > 3.0 * path_->config().reference_step[u]) {
      path_->sync_reference(js_.velocity);
      ++status_.reference_resyncs;
      return;
    }
  }
}

Command SafetyController::homing_command() {
  const auto& h = config_.homing;
  bool home = true;
  kinematics::JointVector q, e;
  for (int i = 0; i < kNumJoints; ++i) {
    const auto u = static_cast<std::size_t>(i);
    q[i] = js_.position[u];
    e[i] = home_[u] - js_.position[u];
    if (std::abs(e[i]) > h.position_tolerance || std::abs(js_.velocity[u]) > h.velocity_tolerance) home = false;
  }
  if (home) {
    status_.mode = Mode::idle;
    return hold_command();
  }
  // The desired velocity: the mallet along the straight line to its home point (which stays in
  // the mallet's box and height band, both convex), and the joints towards the home pose in the
  // null space of the mallet Jacobian (damped pseudo-inverse). A joint-space straight line
  // instead leaves the band wherever the arm's redundancy (elbow, wrist) differs from home, and
  // its projection on the constraints can stall there.
  const kinematics::PositionJacobian j = kin_->mallet_jacobian(q);
  const Eigen::Vector3d dp = h.gain * (home_mallet_ - kin_->mallet_position(q));
  const Eigen::Matrix3d jjt = j * j.transpose() + h.damping * h.damping * Eigen::Matrix3d::Identity();
  const Eigen::Matrix<double, kNumJoints, 3> pinv = j.transpose() * jjt.ldlt().solve(Eigen::Matrix3d::Identity());
  const Eigen::Matrix<double, kNumJoints, kNumJoints> null =
      Eigen::Matrix<double, kNumJoints, kNumJoints>::Identity() - pinv * j;
  const kinematics::JointVector vq = pinv * dp + null * (h.gain * e);
  // Scaled as a whole into the homing speed, leaving out a joint within kHomingBoundMargin of its
  // limit whose desired velocity points further out: the action path removes that component, and
  // scaling by it would leave the rest of the arm crawling (a wound-up wrist with the elbow on its
  // limit took longer than the homing timeout).
  double over = 1.0;
  for (int i = 0; i < kNumJoints; ++i) {
    const auto u = static_cast<std::size_t>(i);
    if (joint_bound_[u] - std::abs(q[i]) < kHomingBoundMargin && vq[i] * q[i] > 0.0) continue;
    over = std::max(over, std::abs(vq[i]) / (h.speed_scale * nominal_limit_[u]));
  }
  JointArray vd{};
  for (int i = 0; i < kNumJoints; ++i) {
    const auto u = static_cast<std::size_t>(i);
    const double cap = h.speed_scale * nominal_limit_[u];
    vd[u] = std::isfinite(vq[i]) ? std::clamp(vq[i] / over, -cap, cap) : 0.0;
  }

  // Through the same action path as the learner's actions: the tangent action closest to vd.
  check_reference();
  JointArray v{};
  const PathResult r = path_->map_velocity(atacom_position(), vd, action_limit_, v);
  note(r);
  if (r.outcome == PathOutcome::invalid) return hold_command();
  Command c = make_command(Fallback::none);
  if (r.outcome == PathOutcome::zero_tangent) {
    count(Guard::rank_deficient);
    c.fallback = Fallback::zero_tangent;
  }
  c.velocity = v;
  finalize(c);
  return c;
}

}  // namespace airhockey::safety
