#pragma once
// The paper's 33-number observation of the air hockey hitting task (ATACOM paper, Appendix A),
// defined once for everyone who builds it: the in-process environment (hitting_env.hpp) and the
// estimator service (from DDS). Header-only, no dependencies beyond the standard library.
//
// Layout (table frame, SI units, float order as below):
//   [0..2]   puck x, y [m], yaw [rad, wrapped to (-pi, pi]]
//   [3..5]   puck vx, vy [m/s], yaw rate [rad/s]
//   [6..12]  joint positions q1..q7 [rad]
//   [13..19] joint velocities qd1..qd7 [rad/s]
//   [20..22] puck - mallet position (x, y, z) [m]; the puck point is at z = kPuckPointZ (mid-height
//            of the puck), the mallet point is the universal joint centre from forward kinematics
//   [23..25] puck - mallet velocity (x, y, z) [m/s]; the mallet's is J(q) qd, the puck's vz = 0
//   [26..32] previous action: the FILTERED action u = r_u u_sample + (1 - r_u) u_prev that went
//            into ATACOM at the previous step, in ATACOM's tangent-space coordinates (the units
//            of the AgentAction topic, about rad/s); zeros at the start of an episode.
//            (The filtered one, not the raw sample: it is the filter's state, so the observation
//            stays Markov.)

#include <array>
#include <cmath>
#include <cstddef>

namespace airhockey::hitting_task {

constexpr std::size_t kObservationSize = 33;
constexpr std::size_t kActionSize = 7;

/// Offsets of the blocks in the observation.
namespace obs {
constexpr std::size_t kPuckPose = 0;          ///< x, y, yaw
constexpr std::size_t kPuckVelocity = 3;      ///< vx, vy, yaw rate
constexpr std::size_t kJointPosition = 6;     ///< q1..q7
constexpr std::size_t kJointVelocity = 13;    ///< qd1..qd7
constexpr std::size_t kRelativePosition = 20; ///< puck - mallet, x y z
constexpr std::size_t kRelativeVelocity = 23; ///< puck - mallet, x y z
constexpr std::size_t kPreviousAction = 26;   ///< u_prev (7)
static_assert(kPreviousAction + kActionSize == kObservationSize, "observation layout");
}  // namespace obs

/// Height of the puck point in the relative position (the puck frame's mid-height) [m].
constexpr double kPuckPointZ = 0.005;

using Observation = std::array<double, kObservationSize>;

/// Wraps an angle to (-pi, pi].
inline double wrap_angle(double a) {
  constexpr double kPi = 3.14159265358979323846;
  a = std::remainder(a, 2.0 * kPi);
  return a <= -kPi ? a + 2.0 * kPi : a;
}

/// What the observation is made of. Positions and velocities in the table frame.
struct ObservationInputs {
  std::array<double, 3> puck_pose{};      ///< x, y, yaw (yaw may be unwrapped; it is wrapped here)
  std::array<double, 3> puck_velocity{};  ///< vx, vy, yaw rate
  std::array<double, 7> q{}, qd{};        ///< measured joint state
  std::array<double, 3> mallet_position{};  ///< universal joint centre, table frame
  std::array<double, 3> mallet_velocity{};  ///< J(q) qd
  std::array<double, 7> previous_action{};  ///< filtered action of the previous step
};

/// Fills the 33 numbers in the layout above.
inline Observation assemble_observation(const ObservationInputs& in) {
  Observation o{};
  o[obs::kPuckPose + 0] = in.puck_pose[0];
  o[obs::kPuckPose + 1] = in.puck_pose[1];
  o[obs::kPuckPose + 2] = wrap_angle(in.puck_pose[2]);
  for (std::size_t i = 0; i < 3; ++i) o[obs::kPuckVelocity + i] = in.puck_velocity[i];
  for (std::size_t i = 0; i < 7; ++i) {
    o[obs::kJointPosition + i] = in.q[i];
    o[obs::kJointVelocity + i] = in.qd[i];
    o[obs::kPreviousAction + i] = in.previous_action[i];
  }
  o[obs::kRelativePosition + 0] = in.puck_pose[0] - in.mallet_position[0];
  o[obs::kRelativePosition + 1] = in.puck_pose[1] - in.mallet_position[1];
  o[obs::kRelativePosition + 2] = kPuckPointZ - in.mallet_position[2];
  o[obs::kRelativeVelocity + 0] = in.puck_velocity[0] - in.mallet_velocity[0];
  o[obs::kRelativeVelocity + 1] = in.puck_velocity[1] - in.mallet_velocity[1];
  o[obs::kRelativeVelocity + 2] = -in.mallet_velocity[2];
  return o;
}

}  // namespace airhockey::hitting_task
