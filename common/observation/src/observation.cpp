#include "observation/observation.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

namespace airhockey::observation {

double wrap_angle(double a) {
  constexpr double kPi = 3.14159265358979323846;
  a = std::remainder(a, 2.0 * kPi);
  return a <= -kPi ? a + 2.0 * kPi : a;
}

Observation assemble_observation(const ObservationInputs& in) {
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

ActionFilter::ActionFilter(double ratio) : ratio_(ratio) {
  if (!(ratio > 0.0 && ratio <= 1.0))
    throw std::invalid_argument("observation::ActionFilter: ratio r_u must be in (0, 1], got " + std::to_string(ratio));
}

const ActionVector& ActionFilter::apply(const ActionVector& sample) {
  for (std::size_t i = 0; i < kActionSize; ++i) state_[i] = ratio_ * sample[i] + (1.0 - ratio_) * state_[i];
  return state_;
}

}  // namespace airhockey::observation
