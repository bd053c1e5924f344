#pragma once
// Forward kinematics and analytic position Jacobians of the KUKA LBR iiwa 14 R820 with the air
// hockey striker (flange 0.07 m, striker link 0.515 m, passive universal joint, mallet).
//
// Frames and units: everything is in metres and radians, expressed in the ROBOT BASE frame
// (the table frame shifted by +1.51 m in x and +0.1 m in z: the playing surface is at z = 0.1).
// Link frame i (i = 1..7) is the frame that rotates with joint i; its z axis is joint i's axis and
// its origin lies on that axis. Link frame 0 is the base. At q = 0 the arm points straight up.
// The chain (offsets of each joint frame from its parent, then the fixed rotation, then Rz(q_i)):
//   joint 1: z 0.1575, no rotation          joint 5: y 0.1845, rotation Rz(pi) Rx(pi/2)
//   joint 2: z 0.2025, rotation Rz(pi) Rx(pi/2)   joint 6: z 0.2155, rotation Rx(pi/2)
//   joint 3: y 0.2045, rotation Rz(pi) Rx(pi/2)   joint 7: y 0.081,  rotation Rz(pi) Rx(pi/2)
//   joint 4: z 0.2155, rotation Rx(pi/2)
// (the iiwa description's convention: a positive joint 2 angle leans the arm towards +x).
// The flange sits flange_length along joint 7's z axis, the universal joint of the mallet another
// striker_length further. The "mallet position" is the universal joint's centre; the mallet hangs
// below it, its tip mallet_tip_offset lower (in base z) when the mallet is vertical.

#include <array>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace airhockey::kinematics {

constexpr int kNumJoints = 7;
using JointVector = Eigen::Matrix<double, kNumJoints, 1>;
using PositionJacobian = Eigen::Matrix<double, 3, kNumJoints>;

/// Geometry of the striker mounted on the flange [m]. Defaults: the lab's robot description
/// (air_hockey_stack's iiwa_striker: flange frame 0.07 m from joint 7, universal joint 0.515 m
/// beyond it; 0.585 m in all, as in the air hockey challenge's MuJoCo model).
struct StrikerGeometry {
  double flange_length = 0.07;       ///< joint 7 frame origin to the flange frame, along z7 [m]
  double striker_length = 0.515;     ///< flange frame to the universal joint centre, along z7 [m]
  double mallet_tip_offset = 0.0645; ///< universal joint centre to the mallet tip, along -z base [m]
  /// joint 7 frame origin to the universal joint centre [m]
  double universal_joint_distance() const { return flange_length + striker_length; }
};

/// Hard joint limits of the iiwa 14 (from the data sheet).
struct JointLimits {
  JointVector position_upper;  ///< [rad]; the lower limit is -position_upper
  JointVector velocity;        ///< [rad/s]
  JointVector torque;          ///< [N m]
};
/// The iiwa 14 R820 hard limits (position +-170/120/170/120/170/120/175 deg, velocity 85 to 135 deg/s).
JointLimits iiwa14_limits();

/// All link frames of one configuration, in the base frame.
struct LinkFrames {
  /// link[0] = base (identity), link[i] = frame of joint i (i = 1..7).
  std::array<Eigen::Isometry3d, kNumJoints + 1> link;
  Eigen::Isometry3d flange;       ///< the flange frame (link 7 moved along z7)
  Eigen::Vector3d mallet;         ///< universal joint centre = the "mallet position" [m]
  Eigen::Vector3d mallet_tip;     ///< mallet tip, assuming the mallet hangs vertically [m]
};

class IiwaKinematics {
 public:
  explicit IiwaKinematics(StrikerGeometry geometry = {});

  const StrikerGeometry& geometry() const { return geometry_; }

  /// Every link frame, the flange and the mallet for joint angles q [rad].
  void forward(const JointVector& q, LinkFrames& frames) const;
  LinkFrames forward(const JointVector& q) const;

  /// Origin of link frame `link` (0..7) [m]; throws std::out_of_range for another index.
  Eigen::Vector3d link_position(const JointVector& q, int link) const;
  /// Mallet position (universal joint centre) [m].
  Eigen::Vector3d mallet_position(const JointVector& q) const;

  /// Position Jacobian d p / d q [m/rad] of the origin of link frame `link` (0..7); columns of
  /// joints after `link` are zero. Analytic: column j is z_j x (p - o_j).
  PositionJacobian link_jacobian(const JointVector& q, int link) const;
  /// Position Jacobian of the mallet position [m/rad].
  PositionJacobian mallet_jacobian(const JointVector& q) const;

  /// Positions and Jacobians of the points the air hockey constraints use, in one pass
  /// (no allocation): the mallet, the wrist (link 7 origin) and the elbow (link 4 origin).
  struct Points {
    Eigen::Vector3d mallet, wrist, elbow;
    PositionJacobian mallet_jacobian, wrist_jacobian, elbow_jacobian;
  };
  void constraint_points(const JointVector& q, Points& out, int wrist_link = 7,
                         int elbow_link = 4) const;

  /// Position of `point` (given in link frame `link`) and its Jacobian, from precomputed frames.
  static PositionJacobian point_jacobian(const LinkFrames& frames, int link,
                                         const Eigen::Vector3d& point_in_base);

  /// Damped least-squares inverse kinematics of the mallet position (base frame) from seed q0,
  /// pulled towards q0 in the null space. Returns true when |p(q) - target| < tolerance.
  bool solve_mallet_ik(const Eigen::Vector3d& target, const JointVector& q0, JointVector& q,
                       double tolerance = 1e-6, int max_iterations = 200) const;

 private:
  StrikerGeometry geometry_;
  std::array<Eigen::Matrix3d, kNumJoints> fixed_rotation_;
  std::array<Eigen::Vector3d, kNumJoints> fixed_offset_;
};

/// Robot base frame <-> table frame (base at (-1.51, 0, -0.1) in the table frame).
inline Eigen::Vector3d robot_to_table(const Eigen::Vector3d& p) {
  return p - Eigen::Vector3d(1.51, 0.0, 0.1);
}
inline Eigen::Vector3d table_to_robot(const Eigen::Vector3d& p) {
  return p + Eigen::Vector3d(1.51, 0.0, 0.1);
}

}  // namespace airhockey::kinematics
