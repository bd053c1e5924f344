#include "robot_driver/cubic.hpp"

#include <algorithm>
#include <stdexcept>

namespace airhockey::robot_driver {

CubicSegment CubicSegment::hermite(double q0, double v0, double q1, double v1, double T) {
  if (!(T > 0.0)) throw std::invalid_argument("CubicSegment::hermite: duration must be > 0");
  CubicSegment s;
  s.duration = T;
  s.a0 = q0;
  s.a1 = v0;
  s.a2 = (3.0 * (q1 - q0) - (2.0 * v0 + v1) * T) / (T * T);
  s.a3 = (2.0 * (q0 - q1) + (v0 + v1) * T) / (T * T * T);
  return s;
}

void CubicSegment::evaluate(double t, double& q, double& v, double& a) const {
  t = std::clamp(t, 0.0, duration);
  q = a0 + t * (a1 + t * (a2 + t * a3));
  v = a1 + t * (2.0 * a2 + 3.0 * a3 * t);
  a = 2.0 * a2 + 6.0 * a3 * t;
}

}  // namespace airhockey::robot_driver
