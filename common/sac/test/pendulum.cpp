#include "pendulum.hpp"

#include <algorithm>
#include <cmath>

namespace sac_test {
namespace {
constexpr double kG = 10.0, kM = 1.0, kL = 1.0, kDt = 0.05, kMaxSpeed = 8.0, kMaxTorque = 2.0;
double wrap(double x) { return std::fmod(std::fmod(x + M_PI, 2 * M_PI) + 2 * M_PI, 2 * M_PI) - M_PI; }
}  // namespace

std::array<float, Pendulum::kObs> Pendulum::reset(std::mt19937_64& rng) {
  th_ = std::uniform_real_distribution<double>(-M_PI, M_PI)(rng);
  thdot_ = std::uniform_real_distribution<double>(-1.0, 1.0)(rng);
  return observe();
}

float Pendulum::step(float u) {
  const double torque = kMaxTorque * std::clamp(static_cast<double>(u), -1.0, 1.0);
  const double th = wrap(th_);
  const double cost = th * th + 0.1 * thdot_ * thdot_ + 0.001 * torque * torque;
  thdot_ += (3 * kG / (2 * kL) * std::sin(th_) + 3.0 / (kM * kL * kL) * torque) * kDt;
  thdot_ = std::clamp(thdot_, -kMaxSpeed, kMaxSpeed);
  th_ += thdot_ * kDt;
  return static_cast<float>(-cost);
}

std::array<float, Pendulum::kObs> Pendulum::observe() const {
  return {static_cast<float>(std::cos(th_)), static_cast<float>(std::sin(th_)),
          static_cast<float>(thdot_ / kMaxSpeed)};
}

}  // namespace sac_test
