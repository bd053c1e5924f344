#include "iiwa_kinematics/iiwa_kinematics.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

#include <Eigen/Cholesky>

namespace airhockey::kinematics {
namespace {

constexpr double kDeg = M_PI / 180.0;

// Rz(pi) Rx(pi/2) and Rx(pi/2), the two fixed rotations of the chain.
Eigen::Matrix3d rz_pi_rx_half_pi() {
  Eigen::Matrix3d r;
  r << -1, 0, 0, 0, 0, 1, 0, 1, 0;
  return r;
}
Eigen::Matrix3d rx_half_pi() {
  Eigen::Matrix3d r;
  r << 1, 0, 0, 0, 0, -1, 0, 1, 0;
  return r;
}

// R * Rz(angle), written out: only the first two columns mix.
Eigen::Matrix3d times_rz(const Eigen::Matrix3d& r, double angle) {
  const double c = std::cos(angle), s = std::sin(angle);
  Eigen::Matrix3d out;
  out.col(0) = c * r.col(0) + s * r.col(1);
  out.col(1) = -s * r.col(0) + c * r.col(1);
  out.col(2) = r.col(2);
  return out;
}

}  // namespace

JointLimits iiwa14_limits() {
  JointLimits l;
  l.position_upper << 2.96706, 2.0944, 2.96706, 2.0944, 2.96706, 2.0944, 3.05433;
  l.velocity << 85 * kDeg, 85 * kDeg, 100 * kDeg, 75 * kDeg, 130 * kDeg, 135 * kDeg, 135 * kDeg;
  l.torque << 320, 320, 176, 176, 110, 40, 40;
  return l;
}

IiwaKinematics::IiwaKinematics(StrikerGeometry geometry) : geometry_(geometry) {
  if (!std::isfinite(geometry.flange_length) || !std::isfinite(geometry.striker_length) ||
      !std::isfinite(geometry.mallet_tip_offset) || geometry.striker_length <= 0.0)
    throw std::invalid_argument("IiwaKinematics: striker geometry must be finite, length > 0");
  const Eigen::Matrix3d a = rz_pi_rx_half_pi();
  const Eigen::Matrix3d b = rx_half_pi();
  fixed_rotation_ = {Eigen::Matrix3d::Identity(), a, a, b, a, b, a};
  fixed_offset_ = {Eigen::Vector3d(0, 0, 0.1575), Eigen::Vector3d(0, 0, 0.2025),
                   Eigen::Vector3d(0, 0.2045, 0), Eigen::Vector3d(0, 0, 0.2155),
                   Eigen::Vector3d(0, 0.1845, 0), Eigen::Vector3d(0, 0, 0.2155),
                   Eigen::Vector3d(0, 0.081, 0)};
}

void IiwaKinematics::forward(const JointVector& q, LinkFrames& frames) const {
  frames.link[0].setIdentity();
  Eigen::Matrix3d r = Eigen::Matrix3d::Identity();
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
  for (int i = 0; i < kNumJoints; ++i) {
    // Parent frame -> fixed offset and rotation -> joint rotation about the new z.
    p += r * fixed_offset_[static_cast<std::size_t>(i)];
    r = times_rz(r * fixed_rotation_[static_cast<std::size_t>(i)], q[i]);
    auto& t = frames.link[static_cast<std::size_t>(i) + 1];
    t.linear() = r;
    t.translation() = p;
    t.makeAffine();
  }
  frames.flange = frames.link[kNumJoints];
  frames.flange.translation() += geometry_.flange_length * r.col(2);
  frames.mallet = frames.flange.translation() + geometry_.striker_length * r.col(2);
  frames.mallet_tip = frames.mallet - Eigen::Vector3d(0, 0, geometry_.mallet_tip_offset);
}

LinkFrames IiwaKinematics::forward(const JointVector& q) const {
  LinkFrames f;
  forward(q, f);
  return f;
}

Eigen::Vector3d IiwaKinematics::link_position(const JointVector& q, int link) const {
  if (link < 0 || link > kNumJoints)
    throw std::out_of_range("IiwaKinematics: link index " + std::to_string(link) +
                            " outside 0..7");
  return forward(q).link[static_cast<std::size_t>(link)].translation();
}

Eigen::Vector3d IiwaKinematics::mallet_position(const JointVector& q) const {
  return forward(q).mallet;
}

PositionJacobian IiwaKinematics::point_jacobian(const LinkFrames& frames, int link,
                                                const Eigen::Vector3d& point) {
  PositionJacobian j = PositionJacobian::Zero();
  // Joint i (1-based) turns about z of link frame i, through its origin.
  for (int i = 1; i <= link; ++i) {
    const auto& t = frames.link[static_cast<std::size_t>(i)];
    j.col(i - 1) = t.linear().col(2).cross(point - t.translation());
  }
  return j;
}

PositionJacobian IiwaKinematics::link_jacobian(const JointVector& q, int link) const {
  if (link < 0 || link > kNumJoints)
    throw std::out_of_range("IiwaKinematics: link index " + std::to_string(link) +
                            " outside 0..7");
  const LinkFrames f = forward(q);
  return point_jacobian(f, link, f.link[static_cast<std::size_t>(link)].translation());
}

PositionJacobian IiwaKinematics::mallet_jacobian(const JointVector& q) const {
  const LinkFrames f = forward(q);
  return point_jacobian(f, kNumJoints, f.mallet);
}

void IiwaKinematics::constraint_points(const JointVector& q, Points& out, int wrist_link,
                                       int elbow_link) const {
  if (wrist_link < 0 || wrist_link > kNumJoints || elbow_link < 0 || elbow_link > kNumJoints)
    throw std::out_of_range("IiwaKinematics: wrist/elbow link index outside 0..7");
  LinkFrames f;
  forward(q, f);
  out.mallet = f.mallet;
  out.wrist = f.link[static_cast<std::size_t>(wrist_link)].translation();
  out.elbow = f.link[static_cast<std::size_t>(elbow_link)].translation();
  out.mallet_jacobian = point_jacobian(f, kNumJoints, out.mallet);
  out.wrist_jacobian = point_jacobian(f, wrist_link, out.wrist);
  out.elbow_jacobian = point_jacobian(f, elbow_link, out.elbow);
}

bool IiwaKinematics::solve_mallet_ik(const Eigen::Vector3d& target, const JointVector& q0,
                                     JointVector& q, double tolerance, int max_iterations) const {
  if (!target.allFinite() || !q0.allFinite())
    throw std::invalid_argument("solve_mallet_ik: non-finite target or seed");
  const JointLimits limits = iiwa14_limits();
  q = q0;
  constexpr double kDamping = 1e-4;   // [m^2], keeps the step bounded near singularities
  constexpr double kPosture = 0.1;    // null-space pull towards the seed
  for (int it = 0; it < max_iterations; ++it) {
    LinkFrames f;
    forward(q, f);
    const Eigen::Vector3d e = target - f.mallet;
    if (e.norm() < tolerance) return true;
    const PositionJacobian j = point_jacobian(f, kNumJoints, f.mallet);
    const Eigen::Matrix3d jjt = j * j.transpose() + kDamping * Eigen::Matrix3d::Identity();
    const Eigen::Matrix<double, kNumJoints, 3> jpinv = j.transpose() * jjt.ldlt().solve(Eigen::Matrix3d::Identity());
    const JointVector null_step = (Eigen::Matrix<double, kNumJoints, kNumJoints>::Identity() - jpinv * j) * (q0 - q);
    // The damped pseudo-inverse leaks the posture pull into the task: drop it near the target.
    const double posture = e.norm() > 1e-3 ? kPosture : 0.0;
    q += jpinv * e + posture * null_step;
    q = q.cwiseMax(-limits.position_upper).cwiseMin(limits.position_upper);
  }
  return (target - mallet_position(q)).norm() < tolerance;
}

}  // namespace airhockey::kinematics
