#pragma once
// Plain state structs of the air hockey physics, shared by the physics core and the simulation.
//
// Units: metres, seconds, radians, newtons, newton-metres. Stamps are int64 nanoseconds of the
// simulation clock (0 at reset). Unless named otherwise every position is in the TABLE frame:
// origin at the table centre, x along the long axis towards the opponent, z up, playing surface
// at z = 0; the robot base stands at (-1.51, 0, -0.1).

#include <array>
#include <cstdint>

namespace airhockey::physics {

/// Number of actuated iiwa joints.
constexpr int kNumJoints = 7;
using JointArray = std::array<double, kNumJoints>;
using Vec3 = std::array<double, 3>;

/// Table geometry used by the referee (matches the MJCF model).
struct TableGeometry {
  double half_length = 0.974;  ///< inner rim face at |x| = half_length [m]
  double half_width = 0.519;   ///< inner rim face at |y| = half_width [m]
  double goal_half_width = 0.125;  ///< goal mouth |y| < goal_half_width on each short rim [m]
  double puck_radius = 0.03165;    ///< [m]
  double puck_height = 0.01;       ///< [m]; the puck's frame sits at mid-height z = 0.005
  double mallet_radius = 0.04815;  ///< [m]
};

/// Planar state of the puck in the table frame.
struct PuckState {
  double x = 0.0, y = 0.0;     ///< centre [m]
  double yaw = 0.0;            ///< rotation about z [rad], unwrapped
  double vx = 0.0, vy = 0.0;   ///< [m/s]
  double yaw_rate = 0.0;       ///< [rad/s]
};

/// Joint state of the iiwa (actuated joints) plus the passive universal joint of the mallet.
struct RobotState {
  JointArray q{};       ///< joint positions [rad]
  JointArray qd{};      ///< joint velocities [rad/s]
  JointArray tau{};     ///< torque applied by the motors during the last tick [N m]
  std::array<double, 2> universal_q{};   ///< passive universal joint angles (about x, then y) [rad]
  std::array<double, 2> universal_qd{};  ///< [rad/s]
};

/// Pose of the mallet. `position` is the universal joint's centre (the "mallet position" of the
/// constraints and of iiwa_kinematics); `tip` is the centre of the mallet's bottom face.
struct MalletPose {
  Vec3 position{};   ///< universal joint centre, table frame [m]
  Vec3 velocity{};   ///< its linear velocity, table frame [m/s]
  Vec3 tip{};        ///< mallet tip (bottom face centre), table frame [m]
  Vec3 tip_velocity{};  ///< [m/s]
  std::array<double, 4> quat{1.0, 0.0, 0.0, 0.0};  ///< mallet body orientation (w, x, y, z)
  Vec3 wrist{};      ///< link 7 frame origin, table frame [m]
  Vec3 elbow{};      ///< link 4 frame origin, table frame [m]
};

/// One active contact of the puck.
struct Contact {
  enum class Kind { kPuckRim, kPuckMallet };
  Kind kind = Kind::kPuckRim;
  Vec3 position{};      ///< contact point, table frame [m]
  Vec3 normal{};        ///< unit normal pointing from the other body to the puck
  double penetration = 0.0;   ///< [m], >= 0
  double normal_force = 0.0;  ///< [N]
};

/// How an episode's puck ended, as the referee sees it.
enum class Outcome {
  kNone,       ///< still in play
  kGoalAway,   ///< crossed x > +half_length inside the goal mouth (the robot scored)
  kGoalHome,   ///< crossed x < -half_length inside the goal mouth (own goal)
  kOffTable,   ///< left the playing area anywhere else (over or through a rim)
};
const char* to_string(Outcome outcome);

/// Referee facts, latched from the first event until reset() or clear_events().
struct RefereeEvents {
  Outcome outcome = Outcome::kNone;
  std::int64_t outcome_stamp_ns = -1;  ///< when the outcome happened; -1 while kNone
  int rim_hits = 0;      ///< puck-rim contact onsets since the last clear
  int mallet_hits = 0;   ///< puck-mallet contact onsets since the last clear
  std::int64_t last_mallet_hit_ns = -1;
};

}  // namespace airhockey::physics
