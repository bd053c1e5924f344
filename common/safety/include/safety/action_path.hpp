#pragma once
// The action path: one learner action -> one safe joint velocity command. The one implementation
// that the safety service (SafetyController) and the in-process hitting environment
// (hitting_task::HittingEnv, pre-training) both run, so that pre-training sees exactly the
// mapping the robot gets:
//
//   1. filter       u = r_u a + (1 - r_u) u_prev              (observation::ActionFilter)
//   2. ATACOM       u_s = u_drift + B_u u, scaled into the nominal velocity limits (Eq. 12);
//                   u_drift = -J_u^+ (psi + lambda c) is the drift compensation + contraction
//   3. rank loss    J_u rank-deficient or the step infeasible: the zero-tangent command
//                   (u_drift alone, the minimum-norm contraction), the filter starts over;
//                   non-finite input: zero velocity (hold), the filter starts over
//   4. reachable    ("acceleration aware") the driver moves its reference velocity v_ref by at
//                   most a_max T per control period, while ATACOM's model (q' = u) assumes the
//                   command is reached at once. Two rules (ActionPathConfig::reach_rule):
//
//                   braking_distance (the default): the command is the fastest point
//                     u(s) = u_drift + s (u_s - u_drift),  s in [0, 1],
//                   on ATACOM's line (tangential part scaled, drift/contraction kept whole) that
//                   (R) the driver reaches this period, |u_i - v_ref,i| <= a_max,i T, and
//                       executes as sent, |u_i| <= its reference velocity limit (the driver
//                       clamps a faster joint alone, which turns the motion off the line), and
//                   (B) from which the arm can still brake to u_drift before any bound: for
//                       every constraint row j (value k_j <= 0, gradient J_j), the predicted
//                       rise of k_j, this period at u and then over the n periods of a full
//                       braking ramp from u to u_drift (n = max_i |u_i - u_drift,i| / (a_max,i T)),
//                         (1 + L) T J_j u + (n + 1) T / 2 J_j (u - u_drift) + (1 + (n + 1)^2 / 2) c_j(u)
//                       (c_j(u) = max(0, k_j(q + u T) - k_j(q) - T J_j u): the row's curvature
//                       over one period at u; L = braking_lag_periods, the plant's lag behind the
//                       reference) stays within braking_distance_fraction x the distance -k_j
//                       (0 once the row is violated). Defaults L = 1, fraction 0.5: measured
//                       side by side in docs/measurements/2026-12-24-safety-history.md
//                       (safety_experiments --study reach).
//                   Far from every bound (B) is slack and the arm accelerates along the line up
//                   to the full ATACOM command (a held action gives a steady ramp, no stutter);
//                   near a bound (B) caps the speed towards it at about sqrt(2 a d). When no
//                   point of the line satisfies both (the line moved beyond this period's reach,
//                   or the arm is too fast for the distance left), the command brakes along the
//                   straight line in velocity space towards the fastest point of the line that
//                   satisfies (B), u = v_ref + f (u_goal - v_ref), f in (0, 1] the largest
//                   reachable, and towards u_drift itself when that command fails (B):
//                   the driver's velocity stays a convex combination of commands that satisfy
//                   the linearised constraints.
//
//                   drift_cap (the 2026-12-12 rule, kept for comparison): the largest s with (R)
//                   and |u_i - u_drift,i| <= c a_max,i T (c = drift_reach_factor), i.e. the arm
//                   stays within one period of the contraction command. Safe but slow: away from
//                   the bounds u_drift = 0 and no joint exceeds ~0.19 of its velocity limit, and
//                   with c = 1 a held saturating action stutters (cap, brake, cap, ...). When
//                   u_drift itself is out of reach, the command brakes towards it as above.
//
//                   Without step 4 uniformly random actions ask for ~3 x the driver's
//                   acceleration and the mallet leaves its height band by up to 1.4 cm.
//   5. clamp        every joint to the TRUE velocity limit; a non-finite result -> zero velocity.
//
// v_ref: the path keeps its own estimate of the driver's reference velocity, a model of the
// driver fed with the commands actually sent (commanded()): v_ref <- clamp(clamp(v, +-v_ref_max),
// v_ref +- a_max T), the velocity at the end of the newest command's segment, i.e. where the next
// command's segment starts, whenever that is. Callers re-synchronise it to the measured joint
// velocity (sync_reference()) at episode starts, homing and after an interruption.
//
// When the command runs (safety/command_timing.hpp): a command computed at the joint state of
// stamp t starts at t + L (the command latency), and the plant lags the reference by tau. Steps
// 2-4 run at the state where the command will START, not at the measured one: the measured q plus
// what the reference already committed to (the newest commands' ramps, kept in a short history of
// v_ref) moves the arm between t - tau and t + L - tau. With L = tau = 0 (lock-step without
// delays) that is q itself, bit for bit. Without it, a command that runs a period late is computed
// for a state the arm has already left: the real-world profile's 4 ms command delay made its
// largest constraint value 3.5e-3 m (docs/safety.md, "Command timing").
//
// u_drift comes from the same ATACOM step (u_s - tangent_scale B_top u): no second solve.
// Real-time path: no exceptions, no allocation. Not thread-safe.

#include <array>
#include <cstdint>
#include <memory>
#include <string>

#include <Eigen/Core>
#include <Eigen/Cholesky>

#include "atacom/controller.hpp"
#include "observation/observation.hpp"
#include "safety/safety_config.hpp"

namespace airhockey::safety {

struct ActionPathConfig {
  double filter_ratio = 0.3;          ///< r_u of the action filter, in (0, 1]
  JointArray velocity_limit{};        ///< the final clamp: the TRUE velocity limits [rad/s]
  bool acceleration_aware = true;     ///< step 4 on / off
  JointArray reference_step{};        ///< a_max,i T: the driver reference's largest change per period [rad/s]
  JointArray reference_velocity_limit{};  ///< the driver clamps its reference to this [rad/s]
  /// Step 4's second condition: |u_i - u_drift,i| <= this x a_max,i T. 1: the contraction
  /// command is always one period away (the safe default); 2 and above: no cap beyond the reach
  /// of this period (faster arm, about 4 x the overshoot under persistent pushes,
  /// docs/measurements/2026-12-24-safety-history.md, "Step 4").
  double drift_reach_factor = 1.0;
  ReachRule reach_rule = ReachRule::braking_distance;
  /// braking_distance's (B): the predicted rise of a row while braking may use this fraction of
  /// its distance to the bound, in (0, 1]; smaller leaves room for the curvature of the
  /// Cartesian rows and the driver's tracking lag.
  double braking_distance_fraction = 0.5;
  /// braking_distance's (B): periods of the plant's lag behind the driver's reference, during
  /// which the arm goes on at u before the braking ramp takes hold (the PD's tracking error).
  double braking_lag_periods = 1.0;
  /// braking_distance's (B): the braking ramp is predicted with this fraction of the driver's
  /// acceleration (reference_step), in (0, 1]; the reach (R) uses the whole of it. Below 1 the
  /// arm accelerates as fast as the driver allows but starts braking earlier near a bound,
  /// leaving a margin for the plant's lag behind the reference (docs/safety.md).
  double braking_acceleration_scale = 1.0;
  /// L: from the stamp of the joint state a command is computed at to when the driver starts it
  /// [s], at most 3 periods together with tracking_lag_s (set_timing() changes both on line).
  double command_latency_s = 0.0;
  /// tau: the plant's lag behind the driver's reference [s].
  double tracking_lag_s = 0.0;
  /// (B)'s residual margin: each row's distance to its bound is reduced by the largest recent
  /// error of the path's own prediction of that row one period ahead (predicted when a command is
  /// sent, from the measured state and the committed reference; measured at the next command),
  /// forgotten by a factor e every this many periods. 0: no margin.
  double residual_margin_periods = 0.0;
  /// ATACOM's rows tightened by this multiple of the residual margin (AtacomController::
  /// set_row_margin): the learner's actions keep the state that far inside each bound, where
  /// (B) alone only brakes earlier. Needs residual_margin_periods > 0; 0: not tightened. Homing
  /// (map_velocity) is never tightened.
  double residual_margin_scale = 0.0;
  /// The residual margin's bound, in each row's unit (m or rad): a prediction error above it is a
  /// jump of the state (a collision, a pose set from outside), not a residual, and is left out; the
  /// tightening never exceeds it, so that two opposite rows (the mallet's 4 cm height band) stay
  /// feasible.
  double residual_margin_max = 0.005;
  /// map_velocity() (homing) floors each row's slack where its slack rate reaches this value, so
  /// that an arm resting on a bound can leave it (atacom::AtacomController::set_slack_floor).
  /// 0: the slack tolerance, as for the learner's actions.
  double escape_slack_rate = 0.0;
};

enum class PathOutcome {
  mapped,        ///< the action went through ATACOM at full rank
  zero_tangent,  ///< rank loss or infeasible: drift compensation + contraction only
  invalid,       ///< non-finite input or result: zero velocity
};

struct PathResult {
  PathOutcome outcome = PathOutcome::invalid;
  /// ATACOM's status; a rank loss that ATACOM reports as ok / saturated is reported as
  /// rank_deficient here.
  atacom::StepStatus status = atacom::StepStatus::ok;
  int rank = 0;
  double acceleration_scale = 1.0;  ///< s of step 4 (1: the tangential part was reachable)
  bool drift_unreachable = false;   ///< u_drift alone was beyond a_max T of v_ref for some joint
  /// The command left ATACOM's line: it brakes (or turns) from v_ref towards a point of the line
  /// (braking_distance), or towards u_drift (either rule).
  bool braking = false;
  /// With braking: the fraction f of the way from v_ref to the braking goal that was commanded
  /// (v_ref + f (u_goal - v_ref), every joint within a_max T); 1 otherwise.
  double brake_fraction = 1.0;
  std::int64_t atacom_ns = 0;       ///< monotonic time of the ATACOM step(s)
};

/// The one way to build the action path from the safety file (configs/safety/safety.yaml): the
/// safety service and the in-process hitting task both call it, so pre-training runs exactly the
/// service's path. The nominal model's constraints with its velocity limits scaled by
/// velocity_limit_scale, the TRUE limits for the final clamp, the driver's reference figures from
/// acceleration_per_velocity and reference_velocity_scale, the command timing's assumption.
/// Throws std::invalid_argument for an unusable config.
std::unique_ptr<class ActionPath> make_action_path(const SafetyConfig& config);
/// The nominal model's constraint config (velocity limits scaled, period = the control period).
airhockey_constraints::AirHockeyConstraintConfig nominal_constraint_config(const SafetyConfig& config);

class ActionPath {
 public:
  /// Throws std::invalid_argument for a controller whose action or control dimension is not 7,
  /// or a config out of range (filter ratio, non-positive limits or steps).
  ActionPath(std::unique_ptr<atacom::AtacomController> atacom, const ActionPathConfig& config);

  /// Steps 1-5 for the learner's sample (tangent-space coordinates) at joint position q.
  /// The filter keeps the result unless the outcome is not `mapped` (then it is reset).
  PathResult map_action(const Eigen::Ref<const Eigen::VectorXd>& q, const observation::ActionVector& sample,
                        JointArray& velocity);
  /// Steps 2-5 for an explicit tangent action (no filter; homing).
  PathResult map_tangent(const Eigen::Ref<const Eigen::VectorXd>& q, const Eigen::Ref<const Eigen::VectorXd>& action,
                         JointArray& velocity);
  /// Steps 2-5 with the zero action: the zero-tangent command (the filter is left alone).
  PathResult map_zero(const Eigen::Ref<const Eigen::VectorXd>& q, JointArray& velocity);
  /// Steps 2-5 for the tangent action whose joint part comes closest to a desired joint velocity
  /// (B_top a = desired - u_drift in damped least squares, each |a_i| clamped to
  /// action_limit_i): homing. With escape_slack_rate > 0 ATACOM runs with the slack floor, which
  /// moves a row resting on its bound inwards, to where its slack rate is that value.
  PathResult map_velocity(const Eigen::Ref<const Eigen::VectorXd>& q, const JointArray& desired,
                          const JointArray& action_limit, JointArray& velocity);
  /// The tangent action that map_velocity() would send for `desired` at q (no filter, no step 4;
  /// the reference model and the filter are left alone): what a scripted agent asks for to move
  /// the joints at `desired`. False (action zero) when ATACOM loses rank or the input is unusable.
  bool tangent_action_for(const Eigen::Ref<const Eigen::VectorXd>& q, const JointArray& desired,
                          const JointArray& action_limit, observation::ActionVector& action);
  /// The driver received command v (whatever produced it): advance the reference model.
  void commanded(const JointArray& v);
  /// Sets the reference model to a measured joint velocity, clamped to the driver's reference
  /// limits (a non-finite component reads as 0): the driver never holds a faster reference, and
  /// the braking command of step 4 starts from the model.
  void sync_reference(const JointArray& v);
  const JointArray& reference() const { return v_ref_; }
  /// The command timing the path predicts with (see the top comment); both >= 0 and together at
  /// most 3 control periods, else ignored (returns false).
  bool set_timing(double command_latency_s, double tracking_lag_s);
  double command_latency_s() const { return latency_s_; }
  double tracking_lag_s() const { return lag_s_; }
  /// Where the command computed at the measured joint position q will start (q itself with no
  /// latency): q plus the committed reference's motion between t - tau and t + L - tau.
  void predict_start(const Eigen::Ref<const Eigen::VectorXd>& q, Eigen::VectorXd& q_start) const;
  /// (B)'s residual margin per inequality row [rad or m] (zeros when off).
  const Eigen::VectorXd& residual_margin() const { return margin_; }
  /// Forgets the residual margin (every row back to 0, no prediction pending): what a fresh path
  /// knows. For evaluations that must not depend on what ran before them (pre-training's).
  void reset_residual_margin();
  /// ATACOM's row tightening of the last learner step: min(residual_margin_scale x margin, max).
  const Eigen::VectorXd& row_tightening() const { return tight_; }

  observation::ActionFilter& filter() { return filter_; }
  const observation::ActionFilter& filter() const { return filter_; }
  atacom::AtacomController& atacom() { return *atacom_; }
  const atacom::AtacomController& atacom() const { return *atacom_; }
  const ActionPathConfig& config() const { return config_; }
  /// u_drift of the last step [rad/s] (valid until the next call).
  const Eigen::VectorXd& drift_command() const { return u_drift_; }

 private:
  PathResult run(const Eigen::Ref<const Eigen::VectorXd>& q, const Eigen::Ref<const Eigen::VectorXd>& action,
                 JointArray& velocity, ReachRule rule);
  /// a_ = the damped least-squares tangent action for `desired`, from the last zero-action step.
  void solve_tangent(const JointArray& desired, const JointArray& action_limit);
  /// drift_cap's s from u_safe_, u_drift_ and v_ref_.
  double reachable_scale(bool& drift_unreachable) const;
  /// The largest f in [0, 1] with |f (goal - v_ref)_i| <= a_max,i T for every joint.
  double brake_fraction(const Eigen::Ref<const Eigen::VectorXd>& goal) const;
  /// braking_distance: writes the step-4 command into cmd_ (tangent_ = u_s - u_drift).
  void braking_distance_command(PathResult& out);
  /// (B) for the command u, with the constraint values and gradients of the last ATACOM step.
  bool stops_in_time(const Eigen::Ref<const Eigen::VectorXd>& u) const;

  std::unique_ptr<atacom::AtacomController> atacom_;
  ActionPathConfig config_;
  observation::ActionFilter filter_;
  JointArray v_ref_{};
  // v_hist_[m]: the reference velocity m segments before the newest command's segment ended
  // (v_hist_[0] = v_ref_); the knots of the committed piecewise-linear reference.
  static constexpr int kHistory = 5;
  std::array<JointArray, kHistory> v_hist_{};
  double latency_s_ = 0.0, lag_s_ = 0.0;
  /// q_out = q + T x the integral of the reference history over s in [s0, s1] (s in periods before
  /// the end of the newest command's segment).
  void integrate_reference(double s0, double s1, const Eigen::Ref<const Eigen::VectorXd>& q,
                           Eigen::VectorXd& q_out) const;
  // The residual margin: the rows predicted one period ahead when a command was sent (from the
  // measured state of the run that computed it), compared at the next run.
  Eigen::VectorXd q_measured_, q_ahead_, k_ahead_, margin_;
  Eigen::VectorXd tight_;  // the learner's steps' row margin: min(residual_margin_scale x margin_, max)
  Eigen::VectorXd zero_rows_;  // homing's row margin
  bool homing_ = false;    // inside map_velocity()
  bool ran_ = false;          // a run since the last commanded()
  bool have_ahead_ = false;   // k_ahead_ awaits its measurement
  double margin_decay_ = 1.0;
  Eigen::VectorXd a_, zero_, u_safe_, u_drift_, tangent_, cmd_, goal_, q_;
  // stops_in_time()'s evaluation of the rows one period ahead (preallocated: real-time path).
  mutable Eigen::VectorXd q_probe_, z_empty_, k_probe_;
  mutable Eigen::MatrixXd jq_probe_, jz_probe_;
  Eigen::LDLT<Eigen::Matrix<double, kNumJoints, kNumJoints>> ldlt_{kNumJoints};
};

}  // namespace airhockey::safety
