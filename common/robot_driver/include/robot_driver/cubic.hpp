#pragma once
// Cubic (Hermite) interpolation of one joint over one control period.

namespace airhockey::robot_driver {

/// q(t) = a0 + a1 t + a2 t^2 + a3 t^3 on [0, T], with q(0) = q0, q'(0) = v0, q(T) = q1,
/// q'(T) = v1. Units follow the inputs (rad, rad/s, s).
struct CubicSegment {
  double a0 = 0.0, a1 = 0.0, a2 = 0.0, a3 = 0.0;
  double duration = 0.0;

  /// Throws std::invalid_argument when T <= 0.
  static CubicSegment hermite(double q0, double v0, double q1, double v1, double T);

  /// Position, velocity and acceleration at t, clamped to [0, T].
  void evaluate(double t, double& q, double& v, double& a) const;
};

}  // namespace airhockey::robot_driver
