#pragma once
// The ATACOM controller (Algorithm 2, Eq. (12)) for a control-affine system and a constraint set,
// with the separable dynamic-environment case (Section VI-A), equality constraints (VI-C),
// drift clipping (V-C), the smooth tangent basis (Algorithm 3), scaling into velocity limits and
// the Jacobian of the safe command with respect to the action.
//
// Dimensions: q_dim controllable states, z_dim uncontrollable states, nu controls, K inequality
// and L equality rows. Augmented control [u_s; u_mu] has N = nu + K entries; J_u is (K+L) x N;
// the action (tangent-space coordinate) has U = nu - L entries.
//
// Per step:  mu = max(-k, tol);  c = [k + mu; l];  A = diag(alpha(mu));
//            J_u = [J_q G, [A; 0]];  psi = J_q f + J_z z';  psi_i <- max(psi_i, 0) for the
//            inequality rows when clipping;  [u_s; u_mu] = -J_u^+ (psi + lambda c) + B_u u.
//
// Defined behaviour off the nominal path (never a throw on the real-time path):
//  - non-finite q, z, z', action or constraint values: status invalid_input, u_s = 0 (hold);
//  - wrong vector sizes passed to step(): status dimension_mismatch, u_s untouched;
//  - J_u loses rank (Assumption 4 violated: more active constraints than controls, or
//    dependent active constraint gradients): status rank_deficient; the drift/contraction part is
//    the minimum-norm least-squares solution and B_u spans U directions of the (larger) kernel;
//  - no exact solution of psi + lambda c + J_u x = 0 exists (inconsistent active constraints):
//    status infeasible, the least-squares solution is applied and the residual reported;
//  - the drift/contraction part alone exceeds the velocity limits: status saturated, it is
//    scaled into the limits (the tangential part is dropped).

#include <memory>
#include <optional>
#include <vector>

#include <Eigen/Core>

#include "atacom/constraint_set.hpp"
#include "atacom/system.hpp"
#include "atacom/tangent_space.hpp"

namespace airhockey::atacom {

/// How the velocity z' of the uncontrollable state enters the drift (Section VII-B).
enum class VelocityObservation {
  exact,              ///< the caller passes z'
  finite_difference,  ///< (z - z_prev) / period, zero on the first step after reset()
  none,               ///< z' = 0 (static-world assumption)
};

struct AtacomConfig {
  double lambda = 1.0;           ///< contraction gain [1/s], > 0
  SlackType slack = SlackType::exponential;
  double beta = 1.0;             ///< default slack rate [1/constraint unit]
  double slack_tolerance = 1e-6; ///< mu = max(-k, tol)
  bool drift_compensation = true;
  bool drift_clipping = true;    ///< psi_i <- max(psi_i, 0) on inequality rows
  BasisMethod basis = BasisMethod::qr;
  bool smooth_basis = true;      ///< Algorithm 3 with T = [I_U; 0]
  double rank_threshold = 1e-10; ///< relative pivot threshold for the rank of J_u
  /// Residual |psi + lambda c + J_u x| above feasibility_tolerance * (1 + |psi + lambda c|)
  /// marks the step infeasible.
  double feasibility_tolerance = 1e-8;
  VelocityObservation velocity_observation = VelocityObservation::exact;
  double period = 0.02;          ///< time between steps [s], for finite differences
  /// |u_s,i| <= velocity_limit[i] (control units); empty = no limit.
  std::vector<double> velocity_limit;
};

enum class StepStatus { ok, rank_deficient, infeasible, saturated, invalid_input, dimension_mismatch };
const char* to_string(StepStatus s);

struct StepResult {
  StepStatus status = StepStatus::ok;
  int rank = 0;                ///< numerical rank of J_u
  double residual = 0.0;       ///< |psi + lambda c + J_u x_0|
  double max_constraint = 0.0; ///< max_i k_i over the inequality rows (and |l| for equalities)
  double tangent_scale = 1.0;  ///< factor on the tangential term from the velocity limits
};

class AtacomController {
 public:
  /// Throws std::invalid_argument when the system and the constraint set disagree on q_dim, when
  /// L >= nu, or when the config is out of range (lambda <= 0, beta <= 0, tolerance <= 0,
  /// period <= 0, velocity limits of the wrong size or not positive).
  AtacomController(std::shared_ptr<const ControlAffineSystem> system, ConstraintSet constraints,
                   AtacomConfig config = {});

  int q_dim() const { return nq_; }
  int z_dim() const { return nz_; }
  int control_dim() const { return nu_; }
  int action_dim() const { return nu_ - nl_; }
  int num_inequality() const { return nk_; }
  int num_equality() const { return nl_; }
  const AtacomConfig& config() const { return config_; }
  const ConstraintSet& constraints() const { return constraints_; }

  /// One step for a system without uncontrollable state: action (U) -> safe control u_s (nu).
  StepResult step(const Eigen::Ref<const Eigen::VectorXd>& q,
                  const Eigen::Ref<const Eigen::VectorXd>& action, Eigen::Ref<Eigen::VectorXd> u_safe);
  /// One step with uncontrollable state z and (for VelocityObservation::exact) its velocity.
  StepResult step(const Eigen::Ref<const Eigen::VectorXd>& q, const Eigen::Ref<const Eigen::VectorXd>& z,
                  const Eigen::Ref<const Eigen::VectorXd>& z_velocity,
                  const Eigen::Ref<const Eigen::VectorXd>& action, Eigen::Ref<Eigen::VectorXd> u_safe);
  /// The controller of Eq. (12) at an explicit augmented state (q, z, mu) (mu has K entries, >= 0):
  /// writes the whole augmented control [u_s; u_mu] (N). For studying the continuous augmented
  /// system (Examples 3 and 4); Algorithm 2 uses step(), which sets mu = max(-k, tol).
  StepResult augmented_step(const Eigen::Ref<const Eigen::VectorXd>& q,
                            const Eigen::Ref<const Eigen::VectorXd>& z,
                            const Eigen::Ref<const Eigen::VectorXd>& z_velocity,
                            const Eigen::Ref<const Eigen::VectorXd>& mu,
                            const Eigen::Ref<const Eigen::VectorXd>& action,
                            Eigen::Ref<Eigen::VectorXd> u_augmented);

  /// Forgets the finite-difference history.
  void reset() { have_previous_z_ = false; }

  /// A per-row floor on the slack above slack_tolerance, for step(): mu = max(-k, floor) while
  /// enabled. At mu = slack_tolerance a row's slack rate alpha(mu) is ~beta tol, so the tangent
  /// space barely lets the state leave its bound (the bound is "sticky"); with a larger floor a
  /// row within `floor` of its bound gets c = k + floor > 0, which the contraction drives to zero,
  /// moving the state inwards to k = -floor (stricter than the bound, so still safe), and its
  /// slack rate alpha(floor) leaves the tangent space room to move away. For recovery motions
  /// (homing). K entries, each finite and >= slack_tolerance; throws std::invalid_argument.
  void set_slack_floor(const Eigen::Ref<const Eigen::VectorXd>& floor);
  /// Uses the floor set by set_slack_floor() (true) or slack_tolerance (false, the default).
  /// Enabling without a floor set throws std::logic_error.
  void enable_slack_floor(bool on);
  bool slack_floor_enabled() const { return slack_floor_on_; }

  /// A per-row margin m >= 0 (unit of each row) by which step() tightens the inequalities: it
  /// works with k(q) + m <= 0, so the contraction and the tangent space keep the state at least m
  /// inside each bound. StepResult::max_constraint stays the value of k itself. K entries, finite
  /// and >= 0 (throws std::invalid_argument); all zero: the plain constraints, bit for bit.
  /// Does not allocate after the first call.
  void set_row_margin(const Eigen::Ref<const Eigen::VectorXd>& margin);
  const Eigen::VectorXd& row_margin() const { return row_margin_; }

  // Quantities of the last step (valid until the next call).
  const Eigen::VectorXd& constraint_values() const { return value_; }  ///< [k; l]
  const Eigen::VectorXd& slack() const { return mu_; }
  const Eigen::VectorXd& manifold_error() const { return c_; }           ///< c
  const Eigen::VectorXd& drift() const { return psi_; }                 ///< psi after clipping
  const Eigen::MatrixXd& jacobian_u() const { return ju_; }              ///< J_u
  const Eigen::MatrixXd& tangent_basis() const { return *basis_; }       ///< B_u (N x U)
  const Eigen::VectorXd& augmented_control() const { return u_full_; }  ///< [u_s; u_mu]
  /// d u_s / d action (nu x U): the direct, explicit mapping (no implicit QP differentiation).
  const Eigen::MatrixXd& action_jacobian() const { return du_da_; }

  /// alpha(mu) of one inequality row.
  double slack_rate(int row, double mu) const;

 private:
  StepResult run(const Eigen::Ref<const Eigen::VectorXd>& q, const Eigen::Ref<const Eigen::VectorXd>& z,
                 const Eigen::Ref<const Eigen::VectorXd>* z_velocity,
                 const Eigen::Ref<const Eigen::VectorXd>* mu_given,
                 const Eigen::Ref<const Eigen::VectorXd>& action);

  std::shared_ptr<const ControlAffineSystem> system_;
  ConstraintSet constraints_;
  AtacomConfig config_;
  int nq_, nz_, nu_, nk_, nl_, n_aug_, np_;
  std::vector<double> beta_;
  std::vector<SlackType> slack_type_;
  Eigen::VectorXd velocity_limit_;
  TangentSpaceSolver solver_;
  Eigen::MatrixXd reference_frame_;  // T = [I_U; 0]
  // Workspaces.
  Eigen::VectorXd value_, mu_, c_, psi_, f_, zdot_, z_prev_, b_, x0_, u_full_, tangent_;
  Eigen::MatrixXd jq_, jz_, g_, jg_, ju_, ju_scaled_, du_da_;
  Eigen::VectorXd row_scale_, b_scaled_;
  const Eigen::MatrixXd* basis_ = nullptr;
  bool have_previous_z_ = false;
  Eigen::VectorXd slack_floor_;
  bool slack_floor_on_ = false;
  Eigen::VectorXd row_margin_;
  bool row_margin_on_ = false;  // some entry > 0
};

}  // namespace airhockey::atacom
