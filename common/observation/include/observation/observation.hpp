#pragma once
// The paper's 33-number observation of the air hockey hitting task (ATACOM paper, Appendix A) and
// the action low-pass filter whose state is part of it, defined once for everyone who builds it:
// the in-process environment (hitting_task), the estimator service (from DDS) and the safety
// layer (the filter). No dependencies beyond the standard library.
//
// Layout (table frame, SI units, in this order):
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
#include <cstddef>

namespace airhockey::observation {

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
using ActionVector = std::array<double, kActionSize>;

/// Wraps an angle to (-pi, pi].
double wrap_angle(double a);

/// What the observation is made of. Positions and velocities in the table frame.
struct ObservationInputs {
  std::array<double, 3> puck_pose{};      ///< x, y, yaw (yaw may be unwrapped; it is wrapped here)
  std::array<double, 3> puck_velocity{};  ///< vx, vy, yaw rate
  std::array<double, 7> q{}, qd{};        ///< measured joint state
  std::array<double, 3> mallet_position{};  ///< universal joint centre, table frame
  std::array<double, 3> mallet_velocity{};  ///< J(q) qd
  ActionVector previous_action{};           ///< filtered action of the previous step
};

/// Fills the 33 numbers in the layout above.
Observation assemble_observation(const ObservationInputs& in);

/// The action low-pass filter of the paper (Sec. VII): u = r_u u_sample + (1 - r_u) u_prev, in
/// tangent-space units. Its state is the observation's previous action. reset() at the start of an
/// episode and whenever the safety layer drops the action (a guard fired).
class ActionFilter {
 public:
  /// ratio r_u in (0, 1]; 1 means no filtering. Throws std::invalid_argument outside.
  explicit ActionFilter(double ratio = 0.3);
  double ratio() const { return ratio_; }
  /// Filters one sample and keeps the result as the new state; returns it.
  const ActionVector& apply(const ActionVector& sample);
  /// The filtered action of the last apply() (zeros after reset()).
  const ActionVector& state() const { return state_; }
  void reset() { state_.fill(0.0); }

 private:
  double ratio_;
  ActionVector state_{};
};

}  // namespace airhockey::observation
