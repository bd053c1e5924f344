#include "atacom/controller.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace airhockey::atacom {

const char* to_string(StepStatus s) {
  switch (s) {
    case StepStatus::ok: return "ok";
    case StepStatus::rank_deficient: return "rank_deficient";
    case StepStatus::infeasible: return "infeasible";
    case StepStatus::saturated: return "saturated";
    case StepStatus::invalid_input: return "invalid_input";
    case StepStatus::dimension_mismatch: return "dimension_mismatch";
  }
  return "unknown";
}

namespace {

void check_positive(double v, const char* name) {
  if (!(v > 0.0) || !std::isfinite(v))
    throw std::invalid_argument(std::string("AtacomConfig: ") + name + " must be positive and finite");
}

int checked_controls(const std::shared_ptr<const ControlAffineSystem>& s) {
  if (!s) throw std::invalid_argument("AtacomController: no system");
  return s->control_dim();
}

}  // namespace

AtacomController::AtacomController(std::shared_ptr<const ControlAffineSystem> system,
                                   ConstraintSet constraints, AtacomConfig config)
    : system_(std::move(system)),
      constraints_(std::move(constraints)),
      config_(std::move(config)),
      nq_(constraints_.q_dim()),
      nz_(constraints_.z_dim()),
      nu_(checked_controls(system_)),
      nk_(constraints_.num_inequality()),
      nl_(constraints_.num_equality()),
      n_aug_(nu_ + nk_),
      np_(nu_ - nl_),
      solver_(nk_ + nl_, nu_ + nk_, std::max(1, nu_ - nl_)) {
  if (system_->state_dim() != nq_)
    throw std::invalid_argument("AtacomController: system state_dim " + std::to_string(system_->state_dim()) +
                                " != constraint q_dim " + std::to_string(nq_));
  if (nl_ >= nu_)
    throw std::invalid_argument("AtacomController: need fewer equality rows than controls (Assumption 5)");
  check_positive(config_.lambda, "lambda");
  check_positive(config_.beta, "beta");
  check_positive(config_.slack_tolerance, "slack_tolerance");
  check_positive(config_.rank_threshold, "rank_threshold");
  check_positive(config_.feasibility_tolerance, "feasibility_tolerance");
  check_positive(config_.period, "period");
  if (!config_.velocity_limit.empty()) {
    if (static_cast<int>(config_.velocity_limit.size()) != nu_)
      throw std::invalid_argument("AtacomConfig: velocity_limit has " +
                                  std::to_string(config_.velocity_limit.size()) + " entries, expected " +
                                  std::to_string(nu_));
    for (double v : config_.velocity_limit) check_positive(v, "velocity_limit");
    velocity_limit_ = Eigen::Map<const Eigen::VectorXd>(config_.velocity_limit.data(), nu_);
  }
  solver_.set_rank_threshold(config_.rank_threshold);

  // Per-row slack rate and type: block settings override the defaults.
  beta_.assign(static_cast<std::size_t>(nk_), config_.beta);
  slack_type_.assign(static_cast<std::size_t>(nk_), config_.slack);
  int row = 0;
  for (const auto& b : constraints_.blocks()) {
    if (b.type != ConstraintType::inequality) continue;
    for (int i = 0; i < b.rows; ++i, ++row) {
      if (!b.beta.empty()) beta_[static_cast<std::size_t>(row)] = b.beta[static_cast<std::size_t>(i)];
      if (b.slack) slack_type_[static_cast<std::size_t>(row)] = *b.slack;
    }
  }

  // Reference frame of Algorithm 3: aligned with the original control axes.
  reference_frame_ = Eigen::MatrixXd::Zero(n_aug_, np_);
  reference_frame_.topRows(np_).setIdentity();

  const int m = nk_ + nl_;
  value_.resize(m);
  mu_.resize(nk_);
  c_.resize(m);
  psi_.resize(m);
  f_.resize(nq_);
  zdot_ = Eigen::VectorXd::Zero(nz_);
  z_prev_ = Eigen::VectorXd::Zero(nz_);
  b_.resize(m);
  x0_.resize(n_aug_);
  u_full_.resize(n_aug_);
  tangent_.resize(n_aug_);
  jq_.resize(m, nq_);
  jz_.resize(m, nz_);
  g_.resize(nq_, nu_);
  jg_.resize(m, nu_);
  ju_ = Eigen::MatrixXd::Zero(m, n_aug_);
  ju_scaled_ = Eigen::MatrixXd::Zero(m, n_aug_);
  row_scale_ = Eigen::VectorXd::Ones(m);
  b_scaled_.resize(m);
  du_da_ = Eigen::MatrixXd::Zero(nu_, np_);
}

void AtacomController::set_slack_floor(const Eigen::Ref<const Eigen::VectorXd>& floor) {
  if (floor.size() != nk_)
    throw std::invalid_argument("atacom: slack floor needs " + std::to_string(nk_) + " entries, got " +
                                std::to_string(floor.size()));
  for (int i = 0; i < nk_; ++i)
    if (!std::isfinite(floor[i]) || !(floor[i] >= config_.slack_tolerance))
      throw std::invalid_argument("atacom: slack floor of row " + std::to_string(i) +
                                  " must be finite and at least slack_tolerance");
  slack_floor_ = floor;
}

void AtacomController::set_row_margin(const Eigen::Ref<const Eigen::VectorXd>& margin) {
  if (margin.size() != nk_)
    throw std::invalid_argument("atacom: row margin needs " + std::to_string(nk_) + " entries, got " +
                                std::to_string(margin.size()));
  bool any = false;
  for (int i = 0; i < nk_; ++i) {
    if (!std::isfinite(margin[i]) || !(margin[i] >= 0.0))
      throw std::invalid_argument("atacom: row margin of row " + std::to_string(i) + " must be finite and >= 0");
    any = any || margin[i] > 0.0;
  }
  row_margin_ = margin;
  row_margin_on_ = any;
}

void AtacomController::enable_slack_floor(bool on) {
  if (on && slack_floor_.size() != nk_) throw std::logic_error("atacom: enable_slack_floor without a floor set");
  slack_floor_on_ = on;
}

double AtacomController::slack_rate(int row, double mu) const {
  const double beta = beta_[static_cast<std::size_t>(row)];
  return slack_type_[static_cast<std::size_t>(row)] == SlackType::linear ? beta * mu
                                                                         : std::expm1(beta * mu);
}

StepResult AtacomController::step(const Eigen::Ref<const Eigen::VectorXd>& q,
                                  const Eigen::Ref<const Eigen::VectorXd>& action,
                                  Eigen::Ref<Eigen::VectorXd> u_safe) {
  static const Eigen::VectorXd kEmpty;
  return step(q, kEmpty, kEmpty, action, u_safe);
}

StepResult AtacomController::step(const Eigen::Ref<const Eigen::VectorXd>& q,
                                  const Eigen::Ref<const Eigen::VectorXd>& z,
                                  const Eigen::Ref<const Eigen::VectorXd>& z_velocity,
                                  const Eigen::Ref<const Eigen::VectorXd>& action,
                                  Eigen::Ref<Eigen::VectorXd> u_safe) {
  StepResult r;
  const bool need_zdot = nz_ > 0 && config_.velocity_observation == VelocityObservation::exact;
  if (q.size() != nq_ || z.size() != nz_ || action.size() != np_ || u_safe.size() != nu_ ||
      (need_zdot && z_velocity.size() != nz_)) {
    r.status = StepStatus::dimension_mismatch;
    return r;
  }
  r = run(q, z, need_zdot ? &z_velocity : nullptr, nullptr, action);
  if (r.status == StepStatus::invalid_input) u_safe.setZero();
  else u_safe = u_full_.head(nu_);
  return r;
}

StepResult AtacomController::augmented_step(const Eigen::Ref<const Eigen::VectorXd>& q,
                                            const Eigen::Ref<const Eigen::VectorXd>& z,
                                            const Eigen::Ref<const Eigen::VectorXd>& z_velocity,
                                            const Eigen::Ref<const Eigen::VectorXd>& mu,
                                            const Eigen::Ref<const Eigen::VectorXd>& action,
                                            Eigen::Ref<Eigen::VectorXd> u_augmented) {
  StepResult r;
  const bool need_zdot = nz_ > 0 && config_.velocity_observation == VelocityObservation::exact;
  if (q.size() != nq_ || z.size() != nz_ || action.size() != np_ || mu.size() != nk_ ||
      u_augmented.size() != n_aug_ || (need_zdot && z_velocity.size() != nz_)) {
    r.status = StepStatus::dimension_mismatch;
    return r;
  }
  if (!mu.allFinite() || (mu.array() < 0.0).any()) {
    r.status = StepStatus::invalid_input;
    u_augmented.setZero();
    return r;
  }
  r = run(q, z, need_zdot ? &z_velocity : nullptr, &mu, action);
  if (r.status == StepStatus::invalid_input) u_augmented.setZero();
  else u_augmented = u_full_;
  return r;
}

StepResult AtacomController::run(const Eigen::Ref<const Eigen::VectorXd>& q,
                                 const Eigen::Ref<const Eigen::VectorXd>& z,
                                 const Eigen::Ref<const Eigen::VectorXd>* z_velocity,
                                 const Eigen::Ref<const Eigen::VectorXd>* mu_given,
                                 const Eigen::Ref<const Eigen::VectorXd>& action) {
  StepResult r;
  if (!q.allFinite() || !z.allFinite() || !action.allFinite() ||
      (z_velocity && !z_velocity->allFinite())) {
    r.status = StepStatus::invalid_input;
    return r;
  }

  // 1. Constraint values and Jacobians; the slack variables.
  constraints_.evaluate(q, z, value_, jq_, jz_);
  if (!value_.allFinite() || !jq_.allFinite() || !jz_.allFinite()) {
    r.status = StepStatus::invalid_input;
    return r;
  }
  r.max_constraint = nk_ > 0 ? value_.head(nk_).maxCoeff() : -std::numeric_limits<double>::infinity();
  if (nl_ > 0) r.max_constraint = std::max(r.max_constraint, value_.tail(nl_).cwiseAbs().maxCoeff());
  // The tightened rows k + m (set_row_margin); the Jacobians are those of k.
  if (row_margin_on_) value_.head(nk_) += row_margin_;
  if (mu_given) mu_ = *mu_given;
  else if (slack_floor_on_) mu_ = (-value_.head(nk_)).cwiseMax(slack_floor_);
  else mu_ = (-value_.head(nk_)).cwiseMax(config_.slack_tolerance);
  c_.head(nk_) = value_.head(nk_) + mu_;
  c_.tail(nl_) = value_.tail(nl_);

  // 2. J_u = [J_q G, [A; 0]] and the drift psi = J_q f + J_z z'.
  if (system_->is_velocity_controlled()) {
    jg_ = jq_;
    psi_.setZero();
  } else {
    system_->drift(q, f_);
    system_->input_matrix(q, g_);
    jg_.noalias() = jq_ * g_;
    psi_.noalias() = jq_ * f_;
  }
  if (nz_ > 0) {
    switch (config_.velocity_observation) {
      case VelocityObservation::exact: zdot_ = *z_velocity; break;
      case VelocityObservation::finite_difference:
        if (have_previous_z_) zdot_ = (z - z_prev_) / config_.period;
        else zdot_.setZero();
        z_prev_ = z;
        have_previous_z_ = true;
        break;
      case VelocityObservation::none: zdot_.setZero(); break;
    }
    psi_.noalias() += jz_ * zdot_;
  }
  if (config_.drift_clipping) psi_.head(nk_) = psi_.head(nk_).cwiseMax(0.0);
  if (!config_.drift_compensation) psi_.setZero();
  ju_.leftCols(nu_) = jg_;
  for (int i = 0; i < nk_; ++i) ju_(i, nu_ + i) = slack_rate(i, mu_[i]);

  // 3. Factorise J_u; drift compensation and contraction: x0 = -J_u^+ (psi + lambda c).
  //    Rows are equilibrated first (each scaled to unit norm): the kernel and the exact
  //    solutions do not change, but exp(beta mu) - 1 can reach 1e9 and would otherwise dominate
  //    the rounding of every other row.
  b_ = psi_ + config_.lambda * c_;
  for (int i = 0; i < ju_.rows(); ++i) {
    const double n = ju_.row(i).norm();
    row_scale_[i] = n > 0.0 ? 1.0 / n : 1.0;
  }
  ju_scaled_ = row_scale_.asDiagonal() * ju_;
  b_scaled_ = row_scale_.asDiagonal() * b_;
  r.rank = solver_.compute(ju_scaled_, config_.basis);
  solver_.solve(b_scaled_, x0_);
  x0_ = -x0_;
  b_scaled_.noalias() = ju_ * x0_;
  b_scaled_ += b_;
  r.residual = b_scaled_.norm();
  if (!solver_.full_rank()) {
    r.status = r.residual > config_.feasibility_tolerance * (1.0 + b_.norm()) ? StepStatus::infeasible
                                                                              : StepStatus::rank_deficient;
  }

  // 4. Tangent basis, plain or smooth (Algorithm 3).
  basis_ = config_.smooth_basis ? &solver_.smooth_basis(reference_frame_) : &solver_.plain_basis();
  tangent_.noalias() = *basis_ * action;

  // 5. Velocity limits: the largest scale in [0, 1] on the tangential term that keeps every
  //    |u_s,i| within its limit; the drift/contraction part is kept whole when it fits.
  double scale = 1.0;
  int binding = -1;
  if (velocity_limit_.size() > 0) {
    double over = 0.0;
    for (int i = 0; i < nu_; ++i) over = std::max(over, std::abs(x0_[i]) / velocity_limit_[i]);
    if (over > 1.0) {
      x0_ /= over;
      scale = 0.0;
      r.status = StepStatus::saturated;
    } else {
      for (int i = 0; i < nu_; ++i) {
        const double t = tangent_[i];
        if (t == 0.0) continue;
        const double room = (t > 0.0 ? velocity_limit_[i] : -velocity_limit_[i]) - x0_[i];
        const double s = room / t;
        if (s < scale) {
          scale = std::max(0.0, s);
          binding = i;
        }
      }
    }
  }
  r.tangent_scale = scale;
  u_full_ = x0_ + scale * tangent_;

  // 6. d u_s / d action = scale B_top + (B_top a) (d scale / d a)^T, where a binding limit i
  //    gives scale = room_i / (b_i . a) and d scale / d a = -scale / (b_i . a) b_i.
  const auto b_top = basis_->topRows(nu_);
  du_da_ = scale * b_top;
  if (binding >= 0 && scale > 0.0 && scale < 1.0) {
    const double ti = tangent_[binding];
    du_da_.noalias() -= (scale / ti) * tangent_.head(nu_) * b_top.row(binding);
  }
  return r;
}

}  // namespace airhockey::atacom
