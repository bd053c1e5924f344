#include "hitting_task/scripted_striker.hpp"

#include <algorithm>
#include <cmath>

#include <Eigen/Dense>

#include "iiwa_kinematics/iiwa_kinematics.hpp"

namespace airhockey::hitting_task {

namespace {
// Puck and mallet radii (facts sheet): the contact distance of their centres.
constexpr double kContactDistance = 0.03165 + 0.04815;
}  // namespace

void ScriptedStriker::reset(const HittingEnv& env) {
  const Observation& o = env.observation();
  puck0_ = {o[observation::obs::kPuckPose], o[observation::obs::kPuckPose + 1]};
  const double dx = config_.goal_x_m - puck0_[0], dy = config_.goal_y_m - puck0_[1];
  const double n = std::hypot(dx, dy);
  direction_ = {dx / n, dy / n};
  const double back = kContactDistance + config_.setup_distance_m;
  // Along the line as far back as the bounds allow (the line points away from the own end).
  double b = back;
  const double x_lo = config_.mallet_x_min_m + config_.setup_margin_m;
  const double y_hi = config_.mallet_y_max_m - config_.setup_margin_m;
  if (puck0_[0] - b * direction_[0] < x_lo) b = (puck0_[0] - x_lo) / direction_[0];
  if (std::abs(puck0_[1] - b * direction_[1]) > y_hi && std::abs(direction_[1]) > 1e-9)
    b = std::min(b, (puck0_[1] - std::copysign(y_hi, -direction_[1])) / direction_[1]);
  setup_ = {puck0_[0] - b * direction_[0], puck0_[1] - b * direction_[1]};
  phase_ = Phase::kApproach;
}

Action ScriptedStriker::act(HittingEnv& env) {
  const physics::JointStateSample& js = env.simulation().joint_state();
  kinematics::JointVector q;
  for (int i = 0; i < 7; ++i) q[i] = js.q[static_cast<std::size_t>(i)];
  const kinematics::IiwaKinematics& kin = env.kinematics();
  const Eigen::Vector3d m = kinematics::robot_to_table(kin.mallet_position(q));

  // Planar velocity of the phase.
  Eigen::Vector2d v = Eigen::Vector2d::Zero();
  const Eigen::Vector2d d(direction_[0], direction_[1]);
  const Eigen::Vector2d p(m.x(), m.y());
  if (phase_ == Phase::kApproach) {
    const Eigen::Vector2d e = Eigen::Vector2d(setup_[0], setup_[1]) - p;
    const double along = e.dot(d);
    const double across = (e - along * d).norm();
    kinematics::JointVector qd;
    for (int i = 0; i < 7; ++i) qd[i] = js.qd[static_cast<std::size_t>(i)];
    const double speed = (kin.mallet_jacobian(q) * qd).head<2>().norm();
    if (across < config_.align_tolerance_m && std::abs(along) < config_.align_along_tolerance_m &&
        speed < config_.align_speed_m_s) {
      phase_ = Phase::kStrike;
    } else {
      v = config_.approach_gain_1_s * e;
      if (v.norm() > config_.approach_speed_m_s) v *= config_.approach_speed_m_s / v.norm();
    }
  }
  if (phase_ == Phase::kStrike) {
    const double along = (p - Eigen::Vector2d(puck0_[0], puck0_[1])).dot(d);
    if (env.episode_stats().mallet_hits > 0 || along > config_.follow_through_m) {
      phase_ = Phase::kRecover;
    } else {
      // Along the line, with a pull back onto it.
      const Eigen::Vector2d off = p - Eigen::Vector2d(puck0_[0], puck0_[1]);
      const Eigen::Vector2d lateral = off - off.dot(d) * d;
      v = config_.strike_speed_m_s * d - config_.lateral_gain_1_s * lateral;
    }
  }
  // Recover: v = 0 (the mallet stops where it is).

  // Cartesian -> joints: damped least squares on the mallet Jacobian weighted by the velocity
  // limits (W^-1 = diag(v_max^2): the fastest joints take the most of the motion, so the strike
  // reaches the limits later), the height held, a null-space pull towards the home pose (not
  // during the strike: it would spend the velocity budget).
  const Eigen::Vector3d vel(v.x(), v.y(), config_.height_gain_1_s * (config_.mallet_z_table_m - m.z()));
  const kinematics::PositionJacobian j = kin.mallet_jacobian(q);
  const Action& limit = env.action_gain();
  Eigen::Matrix<double, 7, 7> w_inv = Eigen::Matrix<double, 7, 7>::Zero();
  for (int i = 0; i < 7; ++i)
    w_inv(i, i) = config_.limit_weighted ? limit[static_cast<std::size_t>(i)] * limit[static_cast<std::size_t>(i)] : 1.0;
  const Eigen::Matrix3d jwj = j * w_inv * j.transpose() + config_.damping * config_.damping * Eigen::Matrix3d::Identity();
  const Eigen::Matrix<double, 7, 3> pinv = w_inv * j.transpose() * jwj.ldlt().solve(Eigen::Matrix3d::Identity());
  const physics::JointArray& home = env.simulation().home_pose();
  const double posture = phase_ == Phase::kStrike ? 0.0 : config_.posture_gain_1_s;
  kinematics::JointVector pull;
  for (int i = 0; i < 7; ++i) pull[i] = posture * (home[static_cast<std::size_t>(i)] - q[i]);
  const kinematics::JointVector qd = pinv * vel + (pull - pinv * (j * pull));
  physics::JointArray desired{};
  for (int i = 0; i < 7; ++i) desired[static_cast<std::size_t>(i)] = qd[i];
  return env.agent_action_for(desired);
}

}  // namespace airhockey::hitting_task
