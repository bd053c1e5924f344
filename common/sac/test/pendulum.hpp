#pragma once
// A torque-limited pendulum swing-up (the classic control benchmark, written here): angle th from
// upright, th' clipped to +-8 rad/s, torque = 2 * action (action in [-1, 1]), dt = 0.05 s,
// 200 steps per episode. Reward -(th^2 + 0.1 th'^2 + 0.001 torque^2) with th wrapped to
// [-pi, pi); observation (cos th, sin th, th' / 8). No terminal state (time limit only).
#include <array>
#include <random>

namespace sac_test {

class Pendulum {
 public:
  static constexpr int kObs = 3, kAct = 1, kHorizon = 200;
  /// Starts uniformly in th in [-pi, pi), th' in [-1, 1].
  std::array<float, kObs> reset(std::mt19937_64& rng);
  /// Applies action u (clipped to [-1, 1]); returns the reward of the transition.
  float step(float u);
  std::array<float, kObs> observe() const;

 private:
  double th_ = 0, thdot_ = 0;
};

}  // namespace sac_test
