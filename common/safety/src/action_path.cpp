#include "safety/action_path.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <stdexcept>
#include <string>

namespace airhockey::safety {

namespace {
std::int64_t now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now().time_since_epoch())
      .count();
}
bool lost_rank(atacom::StepStatus s) {
  return s == atacom::StepStatus::rank_deficient || s == atacom::StepStatus::infeasible;
}
// Damping of map_velocity's least-squares solve (B_top is dimensionless, O(1) entries): small,
// so that leaving an active bound (a weak direction of B_top) is still possible.
constexpr double kHomingDamping = 1e-3;
bool unusable(atacom::StepStatus s) {
  return s == atacom::StepStatus::invalid_input || s == atacom::StepStatus::dimension_mismatch;
}
}  // namespace

airhockey_constraints::AirHockeyConstraintConfig nominal_constraint_config(const SafetyConfig& c) {
  airhockey_constraints::AirHockeyConstraintConfig k = c.nominal.constraints;
  if (k.atacom.velocity_limit.size() != static_cast<std::size_t>(kNumJoints))
    throw std::invalid_argument("safety: nominal_model constraints need 7 velocity limits (atacom.velocity_limit)");
  for (std::size_t u = 0; u < static_cast<std::size_t>(kNumJoints); ++u)
    k.atacom.velocity_limit[u] *= c.nominal.velocity_limit_scale;
  k.atacom.period = c.control_period_s;
  return k;
}

std::unique_ptr<ActionPath> make_action_path(const SafetyConfig& c) {
  const auto& true_limit = c.nominal.constraints.atacom.velocity_limit;
  if (true_limit.size() != static_cast<std::size_t>(kNumJoints))
    throw std::invalid_argument("safety: nominal_model constraints need 7 velocity limits (atacom.velocity_limit)");
  ActionPathConfig pc;
  pc.filter_ratio = c.action_filter_ratio;
  pc.acceleration_aware = c.nominal.acceleration_aware;
  pc.drift_reach_factor = c.nominal.drift_reach_factor;
  pc.reach_rule = c.nominal.reach_rule;
  pc.braking_distance_fraction = c.nominal.braking_distance_fraction;
  pc.braking_lag_periods = c.nominal.braking_lag_periods;
  pc.braking_acceleration_scale = c.nominal.braking_acceleration_scale;
  pc.residual_margin_periods = c.nominal.residual_margin_periods;
  pc.residual_margin_scale = c.nominal.residual_margin_scale;
  pc.residual_margin_max = c.nominal.residual_margin_max;
  pc.escape_slack_rate = c.homing.escape_slack_rate;
  pc.command_latency_s = c.timing.latency_s;
  pc.tracking_lag_s = c.timing.tracking_lag_s;
  for (std::size_t u = 0; u < static_cast<std::size_t>(kNumJoints); ++u) {
    pc.velocity_limit[u] = true_limit[u];
    pc.reference_step[u] = c.nominal.acceleration_per_velocity * true_limit[u] * c.control_period_s;
    pc.reference_velocity_limit[u] = c.nominal.reference_velocity_scale * true_limit[u];
  }
  return std::make_unique<ActionPath>(airhockey_constraints::make_controller(nominal_constraint_config(c)), pc);
}

ActionPath::ActionPath(std::unique_ptr<atacom::AtacomController> atacom, const ActionPathConfig& config)
    : atacom_(std::move(atacom)), config_(config), filter_(config.filter_ratio) {
  if (!atacom_) throw std::invalid_argument("safety::ActionPath: no ATACOM controller");
  if (atacom_->action_dim() != static_cast<int>(observation::kActionSize) || atacom_->control_dim() != kNumJoints)
    throw std::invalid_argument("safety::ActionPath: the controller must have 7 controls and a 7-dimensional action, got " +
                                std::to_string(atacom_->control_dim()) + " and " + std::to_string(atacom_->action_dim()));
  for (int i = 0; i < kNumJoints; ++i) {
    const auto u = static_cast<std::size_t>(i);
    if (!(config_.velocity_limit[u] > 0.0) || !std::isfinite(config_.velocity_limit[u]))
      throw std::invalid_argument("safety::ActionPath: velocity_limit must be positive");
    if (config_.acceleration_aware &&
        (!(config_.reference_step[u] > 0.0) || !(config_.reference_velocity_limit[u] > 0.0)))
      throw std::invalid_argument("safety::ActionPath: reference_step and reference_velocity_limit must be positive");
  }
  if (!(config_.drift_reach_factor >= 1.0) || !std::isfinite(config_.drift_reach_factor))
    throw std::invalid_argument("safety::ActionPath: drift_reach_factor must be at least 1");
  if (!(config_.braking_distance_fraction > 0.0) || !(config_.braking_distance_fraction <= 1.0))
    throw std::invalid_argument("safety::ActionPath: braking_distance_fraction must be in (0, 1]");
  if (!(config_.braking_acceleration_scale > 0.0) || !(config_.braking_acceleration_scale <= 1.0))
    throw std::invalid_argument("safety::ActionPath: braking_acceleration_scale must be in (0, 1]");
  if (!set_timing(config_.command_latency_s, config_.tracking_lag_s))
    throw std::invalid_argument("safety::ActionPath: command_latency_s and tracking_lag_s must be >= 0 and "
                                "together at most 3 control periods");
  a_ = Eigen::VectorXd::Zero(kNumJoints);
  tangent_ = Eigen::VectorXd::Zero(kNumJoints);
  cmd_ = Eigen::VectorXd::Zero(kNumJoints);
  goal_ = Eigen::VectorXd::Zero(kNumJoints);
  q_ = Eigen::VectorXd::Zero(atacom_->q_dim());
  q_probe_ = q_;
  const int rows = atacom_->constraints().size();
  z_empty_ = Eigen::VectorXd::Zero(atacom_->z_dim());
  k_probe_ = Eigen::VectorXd::Zero(rows);
  jq_probe_ = Eigen::MatrixXd::Zero(rows, atacom_->q_dim());
  jz_probe_ = Eigen::MatrixXd::Zero(rows, atacom_->z_dim());
  if (!(config_.residual_margin_periods >= 0.0) || !std::isfinite(config_.residual_margin_periods))
    throw std::invalid_argument("safety::ActionPath: residual_margin_periods must be >= 0");
  margin_ = Eigen::VectorXd::Zero(atacom_->num_inequality());
  k_ahead_ = Eigen::VectorXd::Zero(rows);
  q_measured_ = q_;
  q_ahead_ = q_;
  if (config_.residual_margin_periods > 0.0) margin_decay_ = std::exp(-1.0 / config_.residual_margin_periods);
  if (!(config_.residual_margin_scale >= 0.0) || !std::isfinite(config_.residual_margin_scale) ||
      (config_.residual_margin_scale > 0.0 && !(config_.residual_margin_periods > 0.0)) ||
      !(config_.residual_margin_max > 0.0) || !std::isfinite(config_.residual_margin_max))
    throw std::invalid_argument("safety::ActionPath: residual_margin_scale must be >= 0, and > 0 only with "
                                "residual_margin_periods > 0; residual_margin_max > 0");
  tight_ = Eigen::VectorXd::Zero(atacom_->num_inequality());
  zero_rows_ = tight_;
  zero_ = Eigen::VectorXd::Zero(kNumJoints);
  u_safe_ = Eigen::VectorXd::Zero(kNumJoints);
  u_drift_ = Eigen::VectorXd::Zero(kNumJoints);
  if (!(config_.escape_slack_rate >= 0.0) || !std::isfinite(config_.escape_slack_rate))
    throw std::invalid_argument("safety::ActionPath: escape_slack_rate must be >= 0");
  if (config_.escape_slack_rate > 0.0) {
    // Each row's floor: the slack at which its rate alpha(mu) (increasing) reaches the value, by
    // bisection (whatever the row's slack type and beta), never below the slack tolerance.
    const double tol = atacom_->config().slack_tolerance;
    Eigen::VectorXd floor(atacom_->num_inequality());
    for (int r = 0; r < floor.size(); ++r) {
      double lo = tol, hi = std::max(1.0, 2.0 * tol);
      while (atacom_->slack_rate(r, hi) < config_.escape_slack_rate && hi < 1e6) hi *= 2.0;
      for (int it = 0; it < 60 && atacom_->slack_rate(r, lo) < config_.escape_slack_rate; ++it) {
        const double mid = 0.5 * (lo + hi);
        (atacom_->slack_rate(r, mid) < config_.escape_slack_rate ? lo : hi) = mid;
      }
      floor[r] = std::max(tol, hi);
    }
    atacom_->set_slack_floor(floor);
  }
}

PathResult ActionPath::map_action(const Eigen::Ref<const Eigen::VectorXd>& q, const observation::ActionVector& sample,
                                  JointArray& velocity) {
  for (double x : sample)
    if (!std::isfinite(x)) {
      // Never let a non-finite number into the filter state.
      filter_.reset();
      velocity.fill(0.0);
      return PathResult{};
    }
  const observation::ActionVector& u = filter_.apply(sample);
  for (int i = 0; i < kNumJoints; ++i) a_[i] = u[static_cast<std::size_t>(i)];
  const PathResult r = run(q, a_, velocity, config_.reach_rule);
  if (r.outcome != PathOutcome::mapped) filter_.reset();
  return r;
}

PathResult ActionPath::map_tangent(const Eigen::Ref<const Eigen::VectorXd>& q,
                                   const Eigen::Ref<const Eigen::VectorXd>& action, JointArray& velocity) {
  return run(q, action, velocity, config_.reach_rule);
}

PathResult ActionPath::map_zero(const Eigen::Ref<const Eigen::VectorXd>& q, JointArray& velocity) {
  return run(q, zero_, velocity, config_.reach_rule);
}

bool ActionPath::set_timing(double command_latency_s, double tracking_lag_s) {
  const double period = atacom_->config().period;
  if (!(command_latency_s >= 0.0) || !(tracking_lag_s >= 0.0) ||
      !(command_latency_s + tracking_lag_s <= (kHistory - 2) * period + 1e-12))
    return false;
  latency_s_ = command_latency_s;
  lag_s_ = tracking_lag_s;
  return true;
}

void ActionPath::predict_start(const Eigen::Ref<const Eigen::VectorXd>& q, Eigen::VectorXd& q_start) const {
  if (!(latency_s_ > 0.0)) {
    q_start = q;
    return;
  }
  // In periods before the end of the newest command's segment (knot m holds v_hist_[m]): the
  // window from t - tau to t + L - tau is s in [tau / T, (L + tau) / T].
  const double period = atacom_->config().period;
  integrate_reference(lag_s_ / period, (latency_s_ + lag_s_) / period, q, q_start);
}

void ActionPath::integrate_reference(double s0, double s1, const Eigen::Ref<const Eigen::VectorXd>& q,
                                     Eigen::VectorXd& q_out) const {
  const double period = atacom_->config().period;
  q_out = q;
  for (int i = 0; i < kNumJoints; ++i) {
    const auto u = static_cast<std::size_t>(i);
    double area = 0.0;  // integral over s of the piecewise-linear reference [rad/s x periods]
    for (int m = 0; m < kHistory - 1; ++m) {
      const double a = std::max(s0, static_cast<double>(m)), b = std::min(s1, static_cast<double>(m + 1));
      if (b <= a) continue;
      // Linear from v_hist_[m] at s = m to v_hist_[m + 1] at s = m + 1.
      const double va = v_hist_[static_cast<std::size_t>(m)][u], vb = v_hist_[static_cast<std::size_t>(m + 1)][u];
      auto at = [&](double x) { return va + (vb - va) * (x - m); };
      area += 0.5 * (b - a) * (at(a) + at(b));
    }
    // Beyond the oldest knot the reference held its velocity.
    if (s1 > kHistory - 1) area += (s1 - std::max(s0, static_cast<double>(kHistory - 1))) * v_hist_[kHistory - 1][u];
    q_out[i] += period * area;
  }
}

PathResult ActionPath::run(const Eigen::Ref<const Eigen::VectorXd>& q_measured,
                           const Eigen::Ref<const Eigen::VectorXd>& action, JointArray& velocity, ReachRule rule) {
  PathResult out;
  if (config_.residual_margin_periods > 0.0) {
    // The error of the one-period prediction made when the last command was sent, per row: the
    // part by which the row came out larger than predicted.
    if (have_ahead_) {
      have_ahead_ = false;
      q_probe_ = q_measured;
      atacom_->constraints().evaluate(q_probe_, z_empty_, k_probe_, jq_probe_, jz_probe_);
      for (int r = 0; r < margin_.size(); ++r) {
        const double e = k_probe_[r] - k_ahead_[r];
        margin_[r] = margin_decay_ * margin_[r];
        if (e <= config_.residual_margin_max) margin_[r] = std::max(margin_[r], e);  // above it: a jump
      }
    }
    q_measured_ = q_measured;
    ran_ = true;
  }
  if (config_.residual_margin_scale > 0.0) {
    // ATACOM's rows tightened by the margin; homing's never.
    if (!homing_) tight_ = (config_.residual_margin_scale * margin_).cwiseMin(config_.residual_margin_max);
    atacom_->set_row_margin(homing_ ? zero_rows_ : tight_);
  }
  // Steps 2-4 at the state where this command will start.
  predict_start(q_measured, q_);
  const Eigen::VectorXd& q = q_;
  const std::int64_t t0 = now_ns();
  atacom::StepResult st = atacom_->step(q, action, u_safe_);
  out.rank = st.rank;
  out.status = st.status;
  // A rank loss also hides behind "saturated" (ATACOM reports the last thing that happened).
  const int rows = atacom_->num_inequality() + atacom_->num_equality();
  if (st.rank < rows && (st.status == atacom::StepStatus::ok || st.status == atacom::StepStatus::saturated))
    out.status = atacom::StepStatus::rank_deficient;
  double tangent_scale = st.tangent_scale;
  bool has_tangent = true;
  if (lost_rank(out.status)) {
    // The tangent basis is not unique: contraction alone (the minimum-norm solution).
    out.outcome = PathOutcome::zero_tangent;
    if (action.cwiseAbs().maxCoeff() > 0.0) {
      st = atacom_->step(q, zero_, u_safe_);
      if (unusable(st.status)) out.status = st.status;
    }
    has_tangent = false;
  } else {
    out.outcome = PathOutcome::mapped;
  }
  out.atacom_ns = now_ns() - t0;
  if (unusable(out.status)) {
    out.outcome = PathOutcome::invalid;
    velocity.fill(0.0);
    return out;
  }

  // u_drift from the same step: u_s = u_drift + tangent_scale B_top a.
  if (has_tangent && tangent_scale > 0.0)
    u_drift_.noalias() = u_safe_ - tangent_scale * (atacom_->tangent_basis().topRows(kNumJoints) * action);
  else
    u_drift_ = u_safe_;

  if (has_tangent)
    tangent_ = u_safe_ - u_drift_;
  else
    tangent_.setZero();
  if (!config_.acceleration_aware) {
    cmd_ = u_safe_;
  } else if (rule == ReachRule::braking_distance) {
    braking_distance_command(out);
  } else {
    double s = 1.0;
    if (has_tangent) {
      s = reachable_scale(out.drift_unreachable);
    } else {
      // The zero-tangent command is u_drift alone: the same braking rule when it is out of reach.
      for (int i = 0; i < kNumJoints; ++i) {
        const auto u = static_cast<std::size_t>(i);
        if (std::abs(u_drift_[i] - v_ref_[u]) >= config_.reference_step[u]) out.drift_unreachable = true;
      }
    }
    out.acceleration_scale = s;
    // u_drift out of reach: brake along the straight line from v_ref towards it, by the largest
    // fraction every joint can reach this period. Sending u_drift itself would let the driver cut
    // each joint's change separately, which turns the braking velocity out of the tangent space
    // (a learned policy drove the mallet 5 mm past its bounds that way); v_ref and u_drift both
    // satisfy the linearised constraints, so every point between them does.
    if (out.drift_unreachable) {
      out.braking = true;
      out.brake_fraction = brake_fraction(u_drift_);
      for (int i = 0; i < kNumJoints; ++i)
        cmd_[i] = v_ref_[static_cast<std::size_t>(i)] +
                  out.brake_fraction * (u_drift_[i] - v_ref_[static_cast<std::size_t>(i)]);
    } else {
      cmd_ = u_drift_ + s * tangent_;
    }
  }
  for (int i = 0; i < kNumJoints; ++i) {
    const auto u = static_cast<std::size_t>(i);
    const double v = cmd_[i];
    if (!std::isfinite(v)) {
      velocity.fill(0.0);
      out.outcome = PathOutcome::invalid;
      out.status = atacom::StepStatus::invalid_input;
      return out;
    }
    velocity[u] = std::clamp(v, -config_.velocity_limit[u], config_.velocity_limit[u]);
  }
  return out;
}

bool ActionPath::stops_in_time(const Eigen::Ref<const Eigen::VectorXd>& u) const {
  const double period = atacom_->config().period;
  // Periods of a full braking ramp from u to u_drift, at braking_acceleration_scale of the
  // driver's acceleration.
  double n = 0.0;
  for (int i = 0; i < kNumJoints; ++i)
    n = std::max(n, std::abs(u[i] - u_drift_[i]) /
                        (config_.braking_acceleration_scale * config_.reference_step[static_cast<std::size_t>(i)]));
  const double ramp = 0.5 * (n + 1.0) * period;
  const Eigen::VectorXd& k = atacom_->constraint_values();
  const auto j = atacom_->jacobian_u().leftCols(kNumJoints);
  const int rows = atacom_->num_inequality();
  // The second-order change of every row over one period at u, from the rows at q + u T: the
  // Cartesian rows curve (a fast sweep of joint 1 bends the mallet's path towards a side rim by
  // ~0.4 mm per period at 1.5 rad/s), which the linear prediction misses. Over the braking ramp it
  // adds up to about (n + 1)^2 / 2 periods' worth.
  q_probe_ = q_ + period * u;
  atacom_->constraints().evaluate(q_probe_, z_empty_, k_probe_, jq_probe_, jz_probe_);
  const double bend = 1.0 + 0.5 * (n + 1.0) * (n + 1.0);
  // ATACOM's values are tightened by tight_ (residual_margin_scale): the row itself is k - tight_.
  const bool tightened = config_.residual_margin_scale > 0.0 && !homing_;
  // Homing leaves a bound: no residual margin there, in (B) either.
  for (int r = 0; r < rows; ++r) {
    double ju = 0.0, jt = 0.0;
    for (int i = 0; i < kNumJoints; ++i) {
      ju += j(r, i) * u[i];
      jt += j(r, i) * (u[i] - u_drift_[i]);
    }
    const double kr = tightened ? k[r] - tight_[r] : k[r];
    const double curvature = std::max(0.0, k_probe_[r] - kr - period * ju);
    const double rise = (1.0 + config_.braking_lag_periods) * period * ju + ramp * jt + bend * curvature;
    if (rise > config_.braking_distance_fraction * std::max(0.0, -(kr + (homing_ ? 0.0 : margin_[r])))) return false;
  }
  return true;
}

void ActionPath::braking_distance_command(PathResult& out) {
  // The largest s in [0, 1] whose command the driver executes as sent: every |u_i(s)| within
  // the driver's reference velocity limit (beyond it the driver clamps that joint alone, which
  // turns the velocity off ATACOM's line: a held push took the mallet 11 mm over its height band
  // that way).
  double s_max = 1.0;
  for (int i = 0; i < kNumJoints; ++i) {
    const auto u = static_cast<std::size_t>(i);
    const double t = tangent_[i], vmax = config_.reference_velocity_limit[u];
    if (std::abs(u_drift_[i] + t) > vmax && std::abs(t) > 1e-12)
      s_max = std::min(s_max, std::max(0.0, ((t > 0.0 ? vmax : -vmax) - u_drift_[i]) / t));
  }
  // (R): the interval [lo, hi] of s in [0, s_max] whose command u(s) = u_drift + s t the driver
  // reaches this period.
  double lo = 0.0, hi = s_max;
  for (int i = 0; i < kNumJoints; ++i) {
    const auto u = static_cast<std::size_t>(i);
    const double d0 = u_drift_[i] - v_ref_[u], t = tangent_[i], lim = config_.reference_step[u];
    if (std::abs(d0) > lim) out.drift_unreachable = true;
    if (std::abs(t) < 1e-12) {
      if (std::abs(d0) > lim) hi = -1.0;  // no s reaches this joint
      continue;
    }
    double a = (-lim - d0) / t, b = (lim - d0) / t;
    if (a > b) std::swap(a, b);
    lo = std::max(lo, a);
    hi = std::min(hi, b);
  }
  auto on_line = [this](double s, Eigen::VectorXd& u) { u = u_drift_ + s * tangent_; };
  // The largest s in [a, b] with (B), given (B) at a and not at b (10 halvings: 1e-3 of the line).
  auto largest_safe = [&](double a, double b) {
    for (int it = 0; it < 10; ++it) {
      const double m = 0.5 * (a + b);
      on_line(m, goal_);
      (stops_in_time(goal_) ? a : b) = m;
    }
    return a;
  };
  if (lo <= hi) {
    on_line(hi, cmd_);
    if (stops_in_time(cmd_)) {
      out.acceleration_scale = hi;
      return;
    }
    on_line(lo, cmd_);
    if (stops_in_time(cmd_)) {
      const double s = largest_safe(lo, hi);
      out.acceleration_scale = s;
      on_line(s, cmd_);
      return;
    }
  }
  // No point of the line is both reachable and safe: brake (or turn) from v_ref towards the
  // fastest safe point of the line, or towards u_drift when even that fails (B).
  out.braking = true;
  double s_goal = 0.0;
  on_line(s_max, goal_);
  if (stops_in_time(goal_)) {
    s_goal = s_max;
  } else if (stops_in_time(u_drift_)) {
    s_goal = largest_safe(0.0, s_max);
  }
  out.acceleration_scale = s_goal;
  on_line(s_goal, goal_);
  out.brake_fraction = brake_fraction(goal_);
  for (int i = 0; i < kNumJoints; ++i)
    cmd_[i] = v_ref_[static_cast<std::size_t>(i)] + out.brake_fraction * (goal_[i] - v_ref_[static_cast<std::size_t>(i)]);
  if (s_goal > 0.0 && !stops_in_time(cmd_)) {
    out.acceleration_scale = 0.0;
    out.brake_fraction = brake_fraction(u_drift_);
    for (int i = 0; i < kNumJoints; ++i)
      cmd_[i] = v_ref_[static_cast<std::size_t>(i)] +
                out.brake_fraction * (u_drift_[i] - v_ref_[static_cast<std::size_t>(i)]);
  }
}

double ActionPath::reachable_scale(bool& drift_unreachable) const {
  double s = 1.0;
  drift_unreachable = false;
  for (int i = 0; i < kNumJoints; ++i) {
    const auto u = static_cast<std::size_t>(i);
    const double d0 = u_drift_[i] - v_ref_[u];
    const double t = u_safe_[i] - u_drift_[i];
    const double lim = config_.reference_step[u];
    if (std::abs(d0) >= lim) {
      // The drift/contraction part alone is out of reach: no tangential part at all (run()
      // brakes towards u_drift).
      s = 0.0;
      drift_unreachable = true;
      continue;
    }
    // Within reach of the driver this period: |d0 + s t| <= lim.
    if (std::abs(d0 + t) > lim) {
      const double bound = t > 0.0 ? (lim - d0) / t : (-lim - d0) / t;
      s = std::min(s, std::clamp(bound, 0.0, 1.0));
    }
    // And u_drift within reach of the command next period: |s t| <= c lim. The arm can then always
    // switch to the drift/contraction command in one period, so its stopping distance, and the
    // overshoot of a bound, stay small; and a command at the edge of its reach is not followed by
    // a period in which u_drift is out of reach (which made the command alternate between full
    // reach and braking, period after period).
    const double cap = config_.drift_reach_factor * lim;
    if (std::abs(t) > cap) s = std::min(s, cap / std::abs(t));
  }
  return s;
}

double ActionPath::brake_fraction(const Eigen::Ref<const Eigen::VectorXd>& goal) const {
  double f = 1.0;
  for (int i = 0; i < kNumJoints; ++i) {
    const auto u = static_cast<std::size_t>(i);
    const double d = std::abs(goal[i] - v_ref_[u]);
    if (d > config_.reference_step[u]) f = std::min(f, config_.reference_step[u] / d);
  }
  return f;
}

void ActionPath::solve_tangent(const JointArray& desired, const JointArray& action_limit) {
  // B_top (the joint part of the tangent basis, 7 x 7) maps the action to the tangential command:
  // B_top a = desired - u_drift, in damped least squares (near an active bound B_top loses a
  // direction; the damping keeps the solve finite there).
  const auto b_top = atacom_->tangent_basis().topRows(kNumJoints).leftCols(kNumJoints);
  Eigen::Matrix<double, kNumJoints, 1> rhs;
  for (int i = 0; i < kNumJoints; ++i) rhs[i] = desired[static_cast<std::size_t>(i)] - u_drift_[i];
  const Eigen::Matrix<double, kNumJoints, kNumJoints> normal =
      b_top.transpose() * b_top +
      kHomingDamping * kHomingDamping * Eigen::Matrix<double, kNumJoints, kNumJoints>::Identity();
  ldlt_.compute(normal);
  const Eigen::Matrix<double, kNumJoints, 1> act = ldlt_.solve(b_top.transpose() * rhs);
  // Scaled as a whole into the action limits, so that B_top a keeps the desired direction
  // (clamping each component separately turns it).
  double over = 1.0;
  for (int i = 0; i < kNumJoints; ++i)
    if (std::isfinite(act[i])) over = std::max(over, std::abs(act[i]) / action_limit[static_cast<std::size_t>(i)]);
  for (int i = 0; i < kNumJoints; ++i) a_[i] = std::isfinite(act[i]) ? act[i] / over : 0.0;
}

PathResult ActionPath::map_velocity(const Eigen::Ref<const Eigen::VectorXd>& q, const JointArray& desired,
                                    const JointArray& action_limit, JointArray& velocity) {
  // The zero-action step gives u_drift and the tangent basis at q.
  struct Homing {  // the slack floor, and no residual margin, only for this call
    ActionPath& p;
    Homing(ActionPath& path, bool floor) : p(path) {
      p.atacom_->enable_slack_floor(floor);
      p.homing_ = true;
    }
    ~Homing() {
      p.atacom_->enable_slack_floor(false);
      p.homing_ = false;
    }
  } homing(*this, config_.escape_slack_rate > 0.0);
  PathResult r = run(q, zero_, velocity, config_.reach_rule);
  if (r.outcome != PathOutcome::mapped) return r;
  solve_tangent(desired, action_limit);
  const std::int64_t first_ns = r.atacom_ns;
  r = run(q, a_, velocity, config_.reach_rule);
  r.atacom_ns += first_ns;
  return r;
}

bool ActionPath::tangent_action_for(const Eigen::Ref<const Eigen::VectorXd>& q, const JointArray& desired,
                                    const JointArray& action_limit, observation::ActionVector& action) {
  action.fill(0.0);
  // The tangent space of the learner's step: its rows tightened as there.
  if (config_.residual_margin_scale > 0.0) atacom_->set_row_margin(tight_);
  predict_start(q, q_);
  const atacom::StepResult st = atacom_->step(q_, zero_, u_safe_);
  const int rows = atacom_->num_inequality() + atacom_->num_equality();
  if (unusable(st.status) || lost_rank(st.status) || st.rank < rows) return false;
  u_drift_ = u_safe_;
  solve_tangent(desired, action_limit);
  for (int i = 0; i < kNumJoints; ++i) action[static_cast<std::size_t>(i)] = a_[i];
  return true;
}

void ActionPath::sync_reference(const JointArray& v) {
  for (int i = 0; i < kNumJoints; ++i) {
    const auto u = static_cast<std::size_t>(i);
    const double vmax = config_.reference_velocity_limit[u] > 0.0 ? config_.reference_velocity_limit[u]
                                                                  : config_.velocity_limit[u];
    v_ref_[u] = std::isfinite(v[u]) ? std::clamp(v[u], -vmax, vmax) : 0.0;
  }
  // Moving steadily at v, as far back as the history goes.
  v_hist_.fill(v_ref_);
  have_ahead_ = false;  // the model jumped: its last prediction means nothing
}

void ActionPath::reset_residual_margin() {
  margin_.setZero();
  tight_.setZero();
  have_ahead_ = false;
  ran_ = false;
}

void ActionPath::commanded(const JointArray& v) {
  for (int i = 0; i < kNumJoints; ++i) {
    const auto u = static_cast<std::size_t>(i);
    const double vmax = config_.reference_velocity_limit[u] > 0.0 ? config_.reference_velocity_limit[u]
                                                                  : config_.velocity_limit[u];
    const double target = std::isfinite(v[u]) ? std::clamp(v[u], -vmax, vmax) : 0.0;
    const double step = config_.reference_step[u];
    v_ref_[u] = step > 0.0 ? std::clamp(target, v_ref_[u] - step, v_ref_[u] + step) : target;
  }
  for (int m = kHistory - 1; m > 0; --m) v_hist_[static_cast<std::size_t>(m)] = v_hist_[static_cast<std::size_t>(m - 1)];
  v_hist_[0] = v_ref_;
  if (config_.residual_margin_periods > 0.0) {
    // Where the plant will be one period after the measured state of the run that computed this
    // command: the newest segment now ends at t + L + T, so t - tau .. t + T - tau is
    // s in [(L + tau) / T, 1 + (L + tau) / T]. A command no run computed (a hold) predicts nothing.
    have_ahead_ = ran_;
    if (ran_) {
      const double period = atacom_->config().period;
      const double s0 = (latency_s_ + lag_s_) / period;
      integrate_reference(s0, s0 + 1.0, q_measured_, q_ahead_);
      atacom_->constraints().evaluate(q_ahead_, z_empty_, k_ahead_, jq_probe_, jz_probe_);
    }
    ran_ = false;
  }
}

}  // namespace airhockey::safety
