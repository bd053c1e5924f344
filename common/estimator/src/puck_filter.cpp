#include "estimator/puck_filter.hpp"

#include <algorithm>
#include <cmath>

#include <Eigen/Dense>

#include "config/config.hpp"

namespace airhockey::estimator {

using config::Range;

void read_config(config::Node& n, TableModel& c) {
  n.optional("half_length", c.half_length, Range{0.1, 5.0});
  n.optional("half_width", c.half_width, Range{0.1, 5.0});
  n.optional("goal_half_width", c.goal_half_width, Range{0.0, 2.0});
  n.optional("puck_radius", c.puck_radius, Range{0.001, 0.2});
}

void read_config(config::Node& n, PuckFilterConfig& c) {
  n.optional("table", c.table);
  n.optional("linear_damping", c.linear_damping, Range{0.0, 100.0});
  n.optional("yaw_damping", c.yaw_damping, Range{0.0, 100.0});
  n.optional("rim_restitution", c.rim_restitution, Range{0.0, 1.0});
  n.optional("rim_friction", c.rim_friction, Range{0.0, 2.0});
  n.optional("impact_delay_s", c.impact_delay_s, Range{0.0, 0.1});
  n.optional("accel_noise", c.accel_noise, Range{1e-6, 1e3});
  n.optional("yaw_accel_noise", c.yaw_accel_noise, Range{1e-6, 1e5});
  n.optional("impact_velocity_std", c.impact_velocity_std, Range{0.0, 2.0});
  n.optional("impact_spin_std", c.impact_spin_std, Range{0.0, 1e3});
  n.optional("position_std", c.position_std, Range{1e-6, 1.0});
  n.optional("yaw_std", c.yaw_std, Range{1e-6, 10.0});
  n.optional("initial_velocity_std", c.initial_velocity_std, Range{1e-3, 100.0});
  n.optional("initial_spin_std", c.initial_spin_std, Range{1e-3, 1e4});
  n.optional("mallet_radius", c.mallet_radius, Range{0.0, 0.5});
  n.optional("mallet_restitution", c.mallet_restitution, Range{0.0, 1.0});
  n.optional("mallet_contact_margin", c.mallet_contact_margin, Range{0.0, 0.2});
  n.optional("mallet_velocity_std", c.mallet_velocity_std, Range{0.01, 10.0});
  n.optional("gate_chi2", c.gate_chi2, Range{0.1, 1e6});
  n.optional("gate_chi2_yaw", c.gate_chi2_yaw, Range{0.1, 1e6});
  n.optional("reinit_after", c.reinit_after, Range{1, 8});
  n.optional("reinit_max_speed", c.reinit_max_speed, Range{0.1, 100.0});
  n.optional("coast_after_s", c.coast_after_s, Range{1e-3, 100.0});
  n.optional("lost_after_s", c.lost_after_s, Range{1e-3, 1000.0});
  if (c.lost_after_s < c.coast_after_s) n.fail("lost_after_s", "must not be smaller than coast_after_s");
}

const char* to_string(TrackStatus s) {
  switch (s) {
    case TrackStatus::kInitializing: return "initializing";
    case TrackStatus::kTracking: return "tracking";
    case TrackStatus::kCoasting: return "coasting";
    case TrackStatus::kLost: return "lost";
  }
  return "?";
}

const char* to_string(UpdateResult r) {
  switch (r) {
    case UpdateResult::kInitialized: return "initialized";
    case UpdateResult::kAccepted: return "accepted";
    case UpdateResult::kYawRejected: return "yaw_rejected";
    case UpdateResult::kRejectedOutlier: return "rejected_outlier";
    case UpdateResult::kReinitialized: return "reinitialized";
    case UpdateResult::kMalletHit: return "mallet_hit";
    case UpdateResult::kOutOfOrder: return "out_of_order";
    case UpdateResult::kInvalid: return "invalid";
  }
  return "?";
}

PuckFilter::PuckFilter(const PuckFilterConfig& config) : config_(config) { reset(); }

void PuckFilter::set_mallet(std::int64_t stamp_ns, double x, double y, double vx, double vy) {
  if (!std::isfinite(x) || !std::isfinite(y) || !std::isfinite(vx) || !std::isfinite(vy)) return;
  mallet_history_[mallet_next_] = {stamp_ns, x, y, vx, vy};
  mallet_next_ = (mallet_next_ + 1) % kMalletHistory;
  mallet_count_ = std::min(mallet_count_ + 1, kMalletHistory);
}

PuckFilter::Mallet PuckFilter::mallet_at(std::int64_t stamp_ns) const {
  Mallet before, oldest;
  for (std::size_t i = 0; i < mallet_count_; ++i) {
    const Mallet& m = mallet_history_[i];
    if (m.stamp_ns <= stamp_ns && m.stamp_ns > before.stamp_ns) before = m;
    if (oldest.stamp_ns < 0 || m.stamp_ns < oldest.stamp_ns) oldest = m;
  }
  return before.stamp_ns >= 0 ? before : oldest;
}

void PuckFilter::reset() {
  estimate_ = PuckEstimate{};
  initializing_ = false;
  n_rejected_ = 0;
}

namespace {

constexpr double kNsToS = 1e-9;

// Velocity decay factor and displacement gain of dv/dt = -k v over tau.
inline void decay(double k, double tau, double& e, double& g) {
  if (k * tau < 1e-9) {
    e = 1.0 - k * tau;
    g = tau;
  } else {
    e = std::exp(-k * tau);
    g = (1.0 - e) / k;
  }
}

}  // namespace

int PuckFilter::propagate(StateVector& s, StateMatrix& P, double dt) const {
  const double k = config_.linear_damping, kw = config_.yaw_damping;
  const double r = config_.table.puck_radius;
  const double bx = config_.table.half_length - r, by = config_.table.half_width - r;
  const double qa = config_.accel_noise * config_.accel_noise;
  const double qw = config_.yaw_accel_noise * config_.yaw_accel_noise;
  int impacts = 0;
  double remaining = dt;
  for (int iteration = 0; iteration < 6 && remaining > 0.0; ++iteration) {
    // Earliest rim contact within the remaining time.
    double t_hit = remaining;
    int wall_axis = -1;
    for (int axis = 0; axis < 2; ++axis) {
      const double pos = s[axis], vel = s[3 + axis];
      if (std::abs(vel) < 1e-9) continue;
      const double bound = std::copysign(axis == 0 ? bx : by, vel);
      const double dist = bound - pos;
      double t = 0.0;
      if (dist * vel > 0.0) {
        const double a = k * dist / vel;
        if (k > 0.0) {
          if (a >= 1.0) continue;  // damping stops the puck first
          t = -std::log1p(-a) / k;
        } else {
          t = dist / vel;
        }
      }
      if (t >= t_hit) continue;
      if (axis == 0) {
        // A goal mouth: no rim there.
        double e = 0, g = 0;
        decay(k, t, e, g);
        if (std::abs(s[1] + g * s[4]) < config_.table.goal_half_width) continue;
      }
      t_hit = t;
      wall_axis = axis;
    }

    // Free sliding over t_hit, exactly; white acceleration noise.
    if (t_hit > 0.0) {
      double e = 0, g = 0, ew = 0, gw = 0;
      decay(k, t_hit, e, g);
      decay(kw, t_hit, ew, gw);
      s[0] += g * s[3];
      s[1] += g * s[4];
      s[2] += gw * s[5];
      s[3] *= e;
      s[4] *= e;
      s[5] *= ew;
      StateMatrix F = StateMatrix::Identity();
      F(0, 3) = g;
      F(1, 4) = g;
      F(2, 5) = gw;
      F(3, 3) = e;
      F(4, 4) = e;
      F(5, 5) = ew;
      const double t2 = t_hit * t_hit, t3 = t2 * t_hit;
      StateMatrix Q = StateMatrix::Zero();
      for (int i = 0; i < 2; ++i) {
        Q(i, i) = qa * t3 / 3.0;
        Q(i, 3 + i) = Q(3 + i, i) = qa * t2 / 2.0;
        Q(3 + i, 3 + i) = qa * t_hit;
      }
      Q(2, 2) = qw * t3 / 3.0;
      Q(2, 5) = Q(5, 2) = qw * t2 / 2.0;
      Q(5, 5) = qw * t_hit;
      P = F * P * F.transpose() + Q;
    }
    remaining -= t_hit;
    if (wall_axis < 0) break;

    // Rim impact. n: the rim's normal into the table; t = n x z.
    ++impacts;
    Eigen::Vector2d n = Eigen::Vector2d::Zero();
    n[wall_axis] = s[3 + wall_axis] > 0 ? -1.0 : 1.0;
    s[wall_axis] = wall_axis == 0 ? std::copysign(bx, -n[0]) : std::copysign(by, -n[1]);
    const Eigen::Vector2d tan(n[1], -n[0]);
    const Eigen::Vector2d v(s[3], s[4]);
    const double w = s[5];
    const double vn = v.dot(n), vt = v.dot(tan), abs_vn = std::abs(vn);
    const double e = config_.rim_restitution, mu = config_.rim_friction;
    const double slip = vt + r * w;
    double vt2 = 0, w2 = 0;
    Eigen::Matrix3d M = Eigen::Matrix3d::Zero();  // d(vn', vt', w') / d(vn, vt, w)
    M(0, 0) = -e;
    if (std::abs(slip) < 3.0 * mu * (1.0 + e) * abs_vn) {
      vt2 = 2.0 / 3.0 * vt - r / 3.0 * w;
      w2 = w / 3.0 - 2.0 * vt / (3.0 * r);
      M(1, 1) = 2.0 / 3.0;
      M(1, 2) = -r / 3.0;
      M(2, 1) = -2.0 / (3.0 * r);
      M(2, 2) = 1.0 / 3.0;
    } else {
      const double sg = slip > 0 ? 1.0 : -1.0, J = mu * (1.0 + e) * abs_vn;
      vt2 = vt - sg * J;
      w2 = w - 2.0 * sg * J / r;
      // |vn| = -vn while approaching.
      M(1, 0) = sg * mu * (1.0 + e);
      M(1, 1) = 1.0;
      M(2, 0) = 2.0 * sg * mu * (1.0 + e) / r;
      M(2, 2) = 1.0;
    }
    const Eigen::Vector2d v2 = -e * vn * n + vt2 * tan;
    StateVector before = s;
    s[3] = v2[0];
    s[4] = v2[1];
    s[5] = w2;
    // The soft contact's delay: the rebound starts behind the rim face.
    const double delay = config_.impact_delay_s;
    s[wall_axis] -= delay * (-e * vn) * n[wall_axis];
    // Jacobian of the impact map in state coordinates: B = [n t] maps (vn, vt) to (vx, vy).
    Eigen::Matrix2d B;
    B.col(0) = n;
    B.col(1) = tan;
    StateMatrix Jm = StateMatrix::Identity();
    Jm.block<2, 2>(3, 3) = B * M.block<2, 2>(0, 0) * B.transpose();
    Jm.block<2, 1>(3, 5) = B * M.block<2, 1>(0, 2);
    Jm.block<1, 2>(5, 3) = M.block<1, 2>(2, 0) * B.transpose();
    Jm(5, 5) = M(2, 2);
    // d p' / d v of p' = p - delay vn' n, vn' = -e n.v.
    Jm.block<2, 2>(0, 3) = delay * e * n * n.transpose();
    // Saltation matrix: accounts for the impact time moving with the state.
    StateMatrix S = Jm;
    if (abs_vn > 1e-3) {
      auto field = [&](const StateVector& x) {
        StateVector f;
        f << x[3], x[4], x[5], -k * x[3], -k * x[4], -kw * x[5];
        return f;
      };
      StateVector grad = StateVector::Zero();
      grad[0] = n[0];
      grad[1] = n[1];
      S += (field(s) - Jm * field(before)) * grad.transpose() / vn;
    }
    P = S * P * S.transpose();
    // The restitution and friction are uncertain: extra velocity and spin noise.
    const double sv = config_.impact_velocity_std * abs_vn;
    P(3, 3) += sv * sv;
    P(4, 4) += sv * sv;
    P(5, 5) += config_.impact_spin_std * config_.impact_spin_std;
  }
  P = 0.5 * (P + P.transpose());
  return impacts;
}

TrackStatus PuckFilter::status_at(std::int64_t stamp_ns) const {
  if (estimate_.status == TrackStatus::kLost) return TrackStatus::kLost;
  const double age = static_cast<double>(stamp_ns - estimate_.last_measurement_ns) * kNsToS;
  if (age > config_.lost_after_s) return TrackStatus::kLost;
  if (age > config_.coast_after_s) return TrackStatus::kCoasting;
  return initializing_ ? TrackStatus::kInitializing : TrackStatus::kTracking;
}

void PuckFilter::start_track(const PuckMeasurement& m, const StateVector* velocity) {
  estimate_ = PuckEstimate{};
  estimate_.stamp_ns = m.stamp_ns;
  estimate_.last_measurement_ns = m.stamp_ns;
  estimate_.state << m.x, m.y, m.yaw_valid ? m.yaw : 0.0, 0.0, 0.0, 0.0;
  StateMatrix& P = estimate_.covariance;
  P.setZero();
  P(0, 0) = P(1, 1) = config_.position_std * config_.position_std;
  P(2, 2) = m.yaw_valid ? config_.yaw_std * config_.yaw_std : M_PI * M_PI;
  const double sv = velocity ? std::min(config_.mallet_velocity_std, config_.initial_velocity_std)
                             : config_.initial_velocity_std;
  if (velocity) {
    estimate_.state[3] = (*velocity)[3];
    estimate_.state[4] = (*velocity)[4];
  }
  P(3, 3) = P(4, 4) = sv * sv;
  P(5, 5) = config_.initial_spin_std * config_.initial_spin_std;
  estimate_.status = velocity ? TrackStatus::kTracking : TrackStatus::kInitializing;
  initializing_ = velocity == nullptr;
  n_rejected_ = 0;
  ++counters_.track_starts;
}

UpdateResult PuckFilter::update(const PuckMeasurement& m) {
  if (!std::isfinite(m.x) || !std::isfinite(m.y) || (m.yaw_valid && !std::isfinite(m.yaw))) {
    ++counters_.invalid;
    return UpdateResult::kInvalid;
  }
  if (estimate_.status != TrackStatus::kLost && m.stamp_ns < estimate_.stamp_ns) {
    ++counters_.out_of_order;
    return UpdateResult::kOutOfOrder;
  }
  if (status_at(m.stamp_ns) == TrackStatus::kLost) {
    start_track(m, nullptr);
    return UpdateResult::kInitialized;
  }

  StateVector s = estimate_.state;
  StateMatrix P = estimate_.covariance;
  const double dt = static_cast<double>(m.stamp_ns - estimate_.stamp_ns) * kNsToS;
  const int impacts = dt > 0.0 ? propagate(s, P, dt) : 0;

  // Position gate (2 dof).
  const Eigen::Vector2d nu(m.x - s[0], m.y - s[1]);
  const double rp = config_.position_std * config_.position_std;
  Eigen::Matrix2d Spp = P.block<2, 2>(0, 0);
  Spp(0, 0) += rp;
  Spp(1, 1) += rp;
  const double d2 = nu.dot(Spp.inverse() * nu);
  if (!(d2 <= config_.gate_chi2)) {
    // At the mallet: a hit. Restart here with the mallet impact model's velocity.
    if (const Mallet mallet = mallet_at(m.stamp_ns); mallet.stamp_ns >= 0) {
      const double dtm = static_cast<double>(m.stamp_ns - mallet.stamp_ns) * kNsToS;
      const double mx = mallet.x + mallet.vx * std::clamp(dtm, -0.05, 0.05);
      const double my = mallet.y + mallet.vy * std::clamp(dtm, -0.05, 0.05);
      const double dist = std::hypot(m.x - mx, m.y - my);
      if (dist > 1e-6 &&
          dist < config_.table.puck_radius + config_.mallet_radius + config_.mallet_contact_margin) {
        const Eigen::Vector2d n((m.x - mx) / dist, (m.y - my) / dist);  // mallet -> puck
        const Eigen::Vector2d t(-n[1], n[0]);
        const Eigen::Vector2d vp(s[3], s[4]), vm(mallet.vx, mallet.vy);
        const double e = config_.mallet_restitution;
        // Only when the puck was closing in on the mallet (or the mallet on the puck).
        if ((vp - vm).dot(n) < 0.0) {
          const double vn = -e * vp.dot(n) + (1.0 + e) * vm.dot(n);
          const double vt = 2.0 / 3.0 * vp.dot(t) + 1.0 / 3.0 * vm.dot(t);
          StateVector vel = StateVector::Zero();
          vel[3] = vn * n[0] + vt * t[0];
          vel[4] = vn * n[1] + vt * t[1];
          start_track(m, &vel);
          ++counters_.mallet_hits;
          return UpdateResult::kMalletHit;
        }
      }
    }
    ++counters_.rejected_outliers;
    // Keep the latest consecutive rejections; if they agree with each other, the puck really
    // moved in a way the model missed: restart from them.
    if (n_rejected_ == static_cast<int>(rejected_.size())) {
      std::rotate(rejected_.begin(), rejected_.begin() + 1, rejected_.end());
      --n_rejected_;
    }
    rejected_[static_cast<std::size_t>(n_rejected_++)] = m;
    if (n_rejected_ >= config_.reinit_after) {
      bool agree = true;
      const int first = n_rejected_ - config_.reinit_after;
      for (int i = first + 1; i < n_rejected_ && agree; ++i) {
        const auto& a = rejected_[static_cast<std::size_t>(i - 1)];
        const auto& b = rejected_[static_cast<std::size_t>(i)];
        const double gap = static_cast<double>(b.stamp_ns - a.stamp_ns) * kNsToS;
        agree = gap > 0.0 && std::hypot(b.x - a.x, b.y - a.y) <= config_.reinit_max_speed * gap + 0.005;
      }
      if (agree) {
        const auto& a = rejected_[static_cast<std::size_t>(first)];
        const double span = static_cast<double>(m.stamp_ns - a.stamp_ns) * kNsToS;
        StateVector vel = StateVector::Zero();
        vel[3] = (m.x - a.x) / span;
        vel[4] = (m.y - a.y) / span;
        start_track(m, &vel);
        ++counters_.reinitializations;
        return UpdateResult::kReinitialized;
      }
    }
    return UpdateResult::kRejectedOutlier;
  }
  n_rejected_ = 0;

  // Yaw gate (1 dof); the innovation is wrapped.
  bool use_yaw = false;
  double nu_yaw = 0.0;
  if (m.yaw_valid) {
    nu_yaw = std::remainder(m.yaw - s[2], 2.0 * M_PI);
    const double syy = P(2, 2) + config_.yaw_std * config_.yaw_std;
    use_yaw = nu_yaw * nu_yaw / syy <= config_.gate_chi2_yaw;
  }

  auto apply = [&](const auto& H, const auto& R, const auto& innovation) {
    const auto S = (H * P * H.transpose() + R).eval();
    const auto K = (P * H.transpose() * S.inverse()).eval();
    s += K * innovation;
    const StateMatrix IKH = StateMatrix::Identity() - K * H;
    P = IKH * P * IKH.transpose() + K * R * K.transpose();  // Joseph form
  };
  if (use_yaw) {
    Eigen::Matrix<double, 3, 6> H = Eigen::Matrix<double, 3, 6>::Zero();
    H(0, 0) = H(1, 1) = H(2, 2) = 1.0;
    Eigen::Matrix3d R = Eigen::Matrix3d::Zero();
    R(0, 0) = R(1, 1) = rp;
    R(2, 2) = config_.yaw_std * config_.yaw_std;
    apply(H, R, Eigen::Vector3d(nu[0], nu[1], nu_yaw));
  } else {
    Eigen::Matrix<double, 2, 6> H = Eigen::Matrix<double, 2, 6>::Zero();
    H(0, 0) = H(1, 1) = 1.0;
    apply(H, Eigen::Matrix2d(Eigen::Matrix2d::Identity() * rp), nu);
  }
  estimate_.state = s;
  estimate_.covariance = 0.5 * (P + P.transpose());
  estimate_.stamp_ns = m.stamp_ns;
  estimate_.last_measurement_ns = m.stamp_ns;
  initializing_ = false;
  estimate_.status = TrackStatus::kTracking;
  counters_.impacts += static_cast<std::uint64_t>(impacts);
  ++counters_.accepted;
  if (m.yaw_valid && !use_yaw) {
    ++counters_.yaw_rejected;
    return UpdateResult::kYawRejected;
  }
  return UpdateResult::kAccepted;
}

PuckEstimate PuckFilter::predict(std::int64_t stamp_ns) const {
  PuckEstimate out = estimate_;
  out.impacts = 0;
  if (estimate_.status == TrackStatus::kLost) return out;
  if (stamp_ns > estimate_.stamp_ns) {
    out.impacts = propagate(out.state, out.covariance,
                            static_cast<double>(stamp_ns - estimate_.stamp_ns) * kNsToS);
    out.stamp_ns = stamp_ns;
  }
  out.status = status_at(std::max(stamp_ns, estimate_.stamp_ns));
  return out;
}

}  // namespace airhockey::estimator
