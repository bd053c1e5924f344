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
  a_ = Eigen::VectorXd::Zero(kNumJoints);
  zero_ = Eigen::VectorXd::Zero(kNumJoints);
  u_safe_ = Eigen::VectorXd::Zero(kNumJoints);
  u_drift_ = Eigen::VectorXd::Zero(kNumJoints);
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
  const PathResult r = run(q, a_, velocity);
  if (r.outcome != PathOutcome::mapped) filter_.reset();
  return r;
}

PathResult ActionPath::map_tangent(const Eigen::Ref<const Eigen::VectorXd>& q,
                                   const Eigen::Ref<const Eigen::VectorXd>& action, JointArray& velocity) {
  return run(q, action, velocity);
}

PathResult ActionPath::map_zero(const Eigen::Ref<const Eigen::VectorXd>& q, JointArray& velocity) {
  return run(q, zero_, velocity);
}

PathResult ActionPath::run(const Eigen::Ref<const Eigen::VectorXd>& q, const Eigen::Ref<const Eigen::VectorXd>& action,
                           JointArray& velocity) {
  PathResult out;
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

  double s = 1.0;
  if (config_.acceleration_aware) {
    if (has_tangent) {
      s = reachable_scale(out.drift_unreachable);
    } else {
      // The zero-tangent command is u_drift alone: the same braking rule when it is out of reach.
      for (int i = 0; i < kNumJoints; ++i) {
        const auto u = static_cast<std::size_t>(i);
        if (std::abs(u_drift_[i] - v_ref_[u]) >= config_.reference_step[u]) out.drift_unreachable = true;
      }
    }
  }
  out.acceleration_scale = s;
  // u_drift out of reach: brake along the straight line from v_ref towards it, by the largest
  // fraction every joint can reach this period. Sending u_drift itself would let the driver cut
  // each joint's change separately, which turns the braking velocity out of the tangent space
  // (a learned policy drove the mallet 5 mm past its bounds that way); v_ref and u_drift both
  // satisfy the linearised constraints, so every point between them does.
  double brake = 1.0;
  if (out.drift_unreachable) brake = brake_fraction();
  out.brake_fraction = brake;
  for (int i = 0; i < kNumJoints; ++i) {
    const auto u = static_cast<std::size_t>(i);
    const double v = out.drift_unreachable ? v_ref_[u] + brake * (u_drift_[i] - v_ref_[u])
                                           : u_drift_[i] + s * (u_safe_[i] - u_drift_[i]);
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

double ActionPath::brake_fraction() const {
  double f = 1.0;
  for (int i = 0; i < kNumJoints; ++i) {
    const auto u = static_cast<std::size_t>(i);
    const double d = std::abs(u_drift_[i] - v_ref_[u]);
    if (d > config_.reference_step[u]) f = std::min(f, config_.reference_step[u] / d);
  }
  return f;
}

PathResult ActionPath::map_velocity(const Eigen::Ref<const Eigen::VectorXd>& q, const JointArray& desired,
                                    const JointArray& action_limit, JointArray& velocity) {
  // The zero-action step gives u_drift and the tangent basis at q; the joint part of the basis
  // B_top (7 x 7) maps the action to the tangential command: B_top a = desired - u_drift.
  PathResult r = run(q, zero_, velocity);
  if (r.outcome != PathOutcome::mapped) return r;
  const auto b_top = atacom_->tangent_basis().topRows(kNumJoints).leftCols(kNumJoints);
  Eigen::Matrix<double, kNumJoints, 1> rhs;
  for (int i = 0; i < kNumJoints; ++i) rhs[i] = desired[static_cast<std::size_t>(i)] - u_drift_[i];
  // Damped least squares: near an active bound B_top loses a direction; the damping keeps the
  // solve finite there.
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
  const std::int64_t first_ns = r.atacom_ns;
  r = run(q, a_, velocity);
  r.atacom_ns += first_ns;
  return r;
}

void ActionPath::sync_reference(const JointArray& v) {
  for (int i = 0; i < kNumJoints; ++i) {
    const auto u = static_cast<std::size_t>(i);
    const double vmax = config_.reference_velocity_limit[u] > 0.0 ? config_.reference_velocity_limit[u]
                                                                  : config_.velocity_limit[u];
    v_ref_[u] = std::isfinite(v[u]) ? std::clamp(v[u], -vmax, vmax) : 0.0;
  }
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
}

}  // namespace airhockey::safety
