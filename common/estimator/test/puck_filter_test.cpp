// The puck filter against MuJoCo ground truth (physics::Simulation, nominal profile): random
// launches bouncing off the rims, measured at 120 Hz with Gaussian noise; position and velocity
// errors with and without injected outliers (gating rejects them; without gating the errors
// grow), re-initialisation after a track loss and after an unmodelled change of motion,
// prediction to the present, covariance consistency, and the impact model's saltation matrix
// against finite differences.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>

#include <Eigen/Dense>

#include "estimator/puck_filter.hpp"
#include "physics/simulation.hpp"

namespace airhockey::estimator {
namespace {

// Bounds (stated in docs/vision.md).
constexpr double kMaxPositionRmsM = 0.0010;   // noise 0.8 mm per axis
constexpr double kMaxVelocityRmsMs = 0.03;    // away from impacts (10 ms before to 50 ms after)
constexpr double kMaxPositionErrM = 0.006;    // anywhere, impacts included
constexpr double kMeasurementStd = 0.0008;

struct Sample {
  std::int64_t stamp_ns;
  physics::PuckState truth;
  bool near_impact;  // from 10 ms before a rim contact to 50 ms after it
};

// Ground-truth runs: the puck launched from random places at 1..3 m/s, 3 s each, sampled at
// 120 Hz. Runs that touch the mallet or end in a goal are drawn again (the filter models rims).
std::vector<std::vector<Sample>> ground_truth_runs(int runs, std::uint32_t seed) {
  auto cfg = physics::load_default_simulation_config("nominal");
  cfg.camera_enabled = false;
  physics::Simulation sim(cfg);
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  std::vector<std::vector<Sample>> out;
  while (static_cast<int>(out.size()) < runs) {
    sim.reset(0.0, 0.0);
    physics::PuckState p;
    p.x = -0.2 + 0.9 * u01(rng);
    p.y = -0.35 + 0.7 * u01(rng);
    const double speed = 1.0 + 2.0 * u01(rng), dir = 2 * M_PI * u01(rng);
    p.vx = speed * std::cos(dir);
    p.vy = speed * std::sin(dir);
    p.yaw_rate = -10.0 + 20.0 * u01(rng);
    sim.set_puck_state(p);
    std::vector<Sample> run;
    int impacts = 0;
    std::int64_t last_hit = -1'000'000'000;
    std::vector<std::int64_t> hits;
    bool bad = false;
    physics::PuckState prev = p;
    for (int ms = 1; ms <= 3000 && !bad; ++ms) {
      sim.step();
      const auto gt = sim.ground_truth();
      if (gt.events.mallet_hits > 0 || gt.events.outcome != physics::Outcome::kNone) bad = true;
      // A contact shows as a velocity change far beyond the damping's (0.5 1/s x 3 m/s x 1 ms).
      if (std::hypot(gt.puck.vx - prev.vx, gt.puck.vy - prev.vy) > 0.01) {
        if (gt.stamp_ns - last_hit > 20'000'000) ++impacts;
        last_hit = gt.stamp_ns;
        hits.push_back(gt.stamp_ns);
      }
      prev = gt.puck;
      if (gt.stamp_ns % 8'333'333 < 1'000'000)  // one sample per 120 Hz period
        run.push_back({gt.stamp_ns, gt.puck, false});
    }
    // Near an impact: from 10 ms before a contact to 50 ms after it.
    for (auto& smp : run)
      for (const auto h : hits)
        if (smp.stamp_ns > h - 10'000'000 && smp.stamp_ns < h + 50'000'000) smp.near_impact = true;
    if (!bad && impacts > 0) out.push_back(std::move(run));
  }
  return out;
}

struct Errors {
  double pos_sq = 0, vel_sq = 0, max_pos = 0;
  int n = 0, n_vel = 0;
  std::uint64_t outliers = 0, outliers_rejected = 0, good = 0, good_rejected = 0;
  double nees_sum = 0;
  double pos_rms() const { return std::sqrt(pos_sq / n); }
  double vel_rms() const { return std::sqrt(vel_sq / n_vel); }
};

Errors run_filter(const std::vector<std::vector<Sample>>& runs, const PuckFilterConfig& cfg, double outlier_rate,
                  std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, kMeasurementStd);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  Errors e;
  std::int64_t offset = 0;
  for (const auto& run : runs) {
    PuckFilter f(cfg);
    for (std::size_t k = 0; k < run.size(); ++k) {
      const auto& s = run[k];
      PuckMeasurement m{offset + s.stamp_ns, s.truth.x + noise(rng), s.truth.y + noise(rng),
                        std::remainder(s.truth.yaw + 0.05 * noise(rng) / kMeasurementStd, 2 * M_PI), true};
      const bool outlier = k > 2 && u01(rng) < outlier_rate;
      if (outlier) {
        // A false detection somewhere else on the table (a reflection, the mallet's edge, ...).
        const double a = 2 * M_PI * u01(rng), d = 0.05 + 0.4 * u01(rng);
        m.x = std::clamp(s.truth.x + d * std::cos(a), -0.95, 0.95);
        m.y = std::clamp(s.truth.y + d * std::sin(a), -0.5, 0.5);
      }
      const auto r = f.update(m);
      const bool rejected = r == UpdateResult::kRejectedOutlier;
      if (outlier) {
        ++e.outliers;
        if (rejected) ++e.outliers_rejected;
      } else {
        ++e.good;
        if (rejected) ++e.good_rejected;
      }
      if (k < 12) continue;  // the first 0.1 s: the track settles
      const auto est = f.predict(m.stamp_ns);
      const double ex = est.state[0] - s.truth.x, ey = est.state[1] - s.truth.y;
      const double ep = std::hypot(ex, ey);
      e.pos_sq += ep * ep;
      e.max_pos = std::max(e.max_pos, ep);
      ++e.n;
      const Eigen::Vector2d err(ex, ey);
      e.nees_sum += err.dot(est.covariance.block<2, 2>(0, 0).inverse() * err);
      if (!s.near_impact) {
        const double ev = std::hypot(est.state[3] - s.truth.vx, est.state[4] - s.truth.vy);
        e.vel_sq += ev * ev;
        ++e.n_vel;
      }
    }
    offset += 10'000'000'000;
  }
  return e;
}

class PuckFilterOnPhysics : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { runs_ = new std::vector<std::vector<Sample>>(ground_truth_runs(12, 42)); }
  static void TearDownTestSuite() { delete runs_; }
  static std::vector<std::vector<Sample>>* runs_;
  PuckFilterConfig cfg() const {
    PuckFilterConfig c;
    c.position_std = kMeasurementStd;
    c.yaw_std = 0.05;
    return c;
  }
};
std::vector<std::vector<Sample>>* PuckFilterOnPhysics::runs_ = nullptr;

TEST_F(PuckFilterOnPhysics, TracksRimBouncesWithinBounds) {
  const Errors e = run_filter(*runs_, cfg(), 0.0, 1);
  std::printf("no outliers: %d samples, position RMS %.3f mm (max %.2f mm), velocity RMS %.4f m/s away from "
              "impacts (%d), NEES %.2f (2 dof), good measurements rejected %llu of %llu\n",
              e.n, 1e3 * e.pos_rms(), 1e3 * e.max_pos, e.vel_rms(), e.n_vel, e.nees_sum / e.n,
              static_cast<unsigned long long>(e.good_rejected), static_cast<unsigned long long>(e.good));
  EXPECT_LE(e.pos_rms(), kMaxPositionRmsM);
  EXPECT_LE(e.vel_rms(), kMaxVelocityRmsMs);
  EXPECT_LE(e.max_pos, kMaxPositionErrM);
  EXPECT_LE(e.good_rejected, e.good / 100) << "at most 1 % of true measurements gated out";
  // The covariance is roughly consistent (mean NEES of a 2-dof error: 2).
  EXPECT_GT(e.nees_sum / e.n, 0.5);
  EXPECT_LT(e.nees_sum / e.n, 6.0);
}

TEST_F(PuckFilterOnPhysics, GatingRejectsInjectedOutliers) {
  const Errors e = run_filter(*runs_, cfg(), 0.05, 2);
  std::printf("5 %% outliers: position RMS %.3f mm (max %.2f mm), velocity RMS %.4f m/s; outliers rejected %llu "
              "of %llu, good rejected %llu of %llu\n",
              1e3 * e.pos_rms(), 1e3 * e.max_pos, e.vel_rms(), static_cast<unsigned long long>(e.outliers_rejected),
              static_cast<unsigned long long>(e.outliers), static_cast<unsigned long long>(e.good_rejected),
              static_cast<unsigned long long>(e.good));
  EXPECT_GT(e.outliers, 50u);
  EXPECT_GE(e.outliers_rejected, e.outliers * 99 / 100) << "gating rejects the outliers";
  EXPECT_LE(e.good_rejected, e.good / 50);
  EXPECT_LE(e.pos_rms(), kMaxPositionRmsM);
  EXPECT_LE(e.vel_rms(), kMaxVelocityRmsMs);
  EXPECT_LE(e.max_pos, kMaxPositionErrM);

  // The same data without the gate: the outliers pull the estimate away.
  PuckFilterConfig open = cfg();
  open.gate_chi2 = 1e9;
  const Errors u = run_filter(*runs_, open, 0.05, 2);
  std::printf("5 %% outliers, no gate: position RMS %.3f mm, velocity RMS %.4f m/s\n", 1e3 * u.pos_rms(), u.vel_rms());
  EXPECT_GT(u.pos_rms(), 3.0 * e.pos_rms());
  EXPECT_GT(u.vel_rms(), 3.0 * e.vel_rms());
}

TEST_F(PuckFilterOnPhysics, PredictionToThePresent) {
  // Predict 30 ms past each measurement (the latency the estimator compensates).
  const auto c = cfg();
  double sq = 0;
  int n = 0;
  std::mt19937 rng(9);
  std::normal_distribution<double> noise(0.0, kMeasurementStd);
  for (const auto& run : *runs_) {
    PuckFilter f(c);
    for (std::size_t k = 0; k + 4 < run.size(); ++k) {
      f.update({run[k].stamp_ns, run[k].truth.x + noise(rng), run[k].truth.y + noise(rng), 0.0, false});
      if (k < 12) continue;
      // 30 ms ahead is the sample 3.6 periods later; compare with the one 4 periods later.
      const auto& later = run[k + 4];
      const auto p = f.predict(later.stamp_ns);
      if (later.near_impact || run[k].near_impact) continue;
      sq += std::pow(p.state[0] - later.truth.x, 2) + std::pow(p.state[1] - later.truth.y, 2);
      ++n;
    }
  }
  const double rms = std::sqrt(sq / n);
  std::printf("prediction 33 ms ahead: position RMS %.3f mm over %d samples\n", 1e3 * rms, n);
  EXPECT_LT(rms, 0.0015);
}

TEST(PuckFilter, ImpactSaltationMatchesFiniteDifferences) {
  PuckFilterConfig c;
  PuckFilter f(c);
  const double bx = c.table.half_length - c.table.puck_radius;
  // Heading for the +x rim (off the goal mouth) with spin, both friction regimes.
  for (const double spin : {0.0, 80.0}) {
    StateVector s0;
    s0 << bx - 0.02, 0.3, 0.1, 2.0, 0.4, spin;
    StateMatrix P0 = StateMatrix::Identity();
    StateVector s = s0;
    StateMatrix P = P0;
    ASSERT_EQ(f.propagate(s, P, 0.03), 1);
    EXPECT_LT(s[3], 0.0) << "bounced back";
    EXPECT_NEAR(s[3], -c.rim_restitution * 2.0 * std::exp(-c.linear_damping * 0.03), 1e-3);
    EXPECT_LT(s[0], bx);
    // Numerical Jacobian of the whole step (small perturbations do not change the event).
    StateMatrix Jn;
    for (int i = 0; i < 6; ++i) {
      StateVector a = s0, b = s0;
      const double h = 1e-6;
      a[i] += h;
      b[i] -= h;
      StateMatrix dummy = StateMatrix::Identity();
      f.propagate(a, dummy, 0.03);
      f.propagate(b, dummy, 0.03);
      Jn.col(i) = (a - b) / (2 * h);
    }
    // Propagate a covariance with no process noise to compare J P J^T.
    PuckFilterConfig quiet = c;
    quiet.accel_noise = 1e-6;
    quiet.yaw_accel_noise = 1e-6;
    quiet.impact_velocity_std = 0;
    quiet.impact_spin_std = 0;
    PuckFilter q(quiet);
    StateVector s1 = s0;
    StateMatrix P1 = StateMatrix::Identity();
    q.propagate(s1, P1, 0.03);
    const StateMatrix expected = Jn * Jn.transpose();
    const double err = (P1 - expected).cwiseAbs().maxCoeff();
    std::printf("spin %.0f: saltation covariance vs finite differences: max |diff| %.2e (scale %.2e)\n", spin, err,
                expected.cwiseAbs().maxCoeff());
    EXPECT_LT(err, 1e-5 * expected.cwiseAbs().maxCoeff());
  }
}

// A puck at 1 m/s meets a mallet coming at 1 m/s: with the mallet's state the first detection
// after the hit restarts the track with the impact model's velocity; without it the filter needs
// reinit_after detections and starts from a difference of positions.
TEST(PuckFilter, MalletHitRestartsWithTheImpactModel) {
  const std::int64_t T = 8'333'333;
  for (const bool with_mallet : {true, false}) {
    PuckFilter f;
    double x = -0.4, vx = 1.0;  // the puck
    double mx = 0.0;             // the mallet centre, moving at -1 m/s along x
    const double contact = 0.03165 + 0.04815, e = 0.8;
    std::int64_t t = 0;
    int hit_frame = -1, first_after = -1;
    UpdateResult first_result = UpdateResult::kAccepted;
    double v_after_first = 0.0;
    for (int k = 0; k < 60; ++k) {
      t += T;
      const double dt = T * 1e-9;
      x += vx * dt;
      mx -= 1.0 * dt;
      if (hit_frame < 0 && mx - x < contact) {
        hit_frame = k;
        vx = -e * vx + (1 + e) * -1.0;  // vn' = -e vn,puck + (1 + e) vn,mallet
        x = mx - contact - 0.001;
      }
      if (with_mallet) f.set_mallet(t, mx, 0.1, -1.0, 0.0);
      const auto r = f.update({t, x, 0.1, 0.0, false});
      if (hit_frame >= 0 && first_after < 0) {
        first_after = k;
        first_result = r;
        v_after_first = f.current().state[3];
      }
      if (hit_frame >= 0 && k == hit_frame + 8)
        std::printf("%s the mallet's state: first result after the hit %s (v %.2f m/s); 8 frames later v %.3f "
                    "m/s (truth %.3f)\n",
                    with_mallet ? "with" : "without", to_string(first_result), v_after_first, f.current().state[3], vx);
    }
    ASSERT_GE(hit_frame, 0);
    if (with_mallet) {
      EXPECT_EQ(first_result, UpdateResult::kMalletHit);
      EXPECT_NEAR(v_after_first, vx, 0.05) << "the impact model's velocity";
      EXPECT_EQ(f.counters().mallet_hits, 1u);
    } else {
      EXPECT_EQ(first_result, UpdateResult::kRejectedOutlier);
      EXPECT_EQ(f.counters().reinitializations, 1u);
    }
    EXPECT_NEAR(f.current().state[3], vx * std::exp(-0.5 * 0.0), 0.1);
  }
}

// The same hit with the mallet's states at 1 kHz, each detection arriving 12 ms after its stamp:
// joint states up to 12 ms newer than the detection are in when it is processed. The mallet pulls
// back 2 ms after the hit (-1 m/s, then +1 m/s): its newest state when the hit's detection
// arrives is moving away from the puck, its state at the detection's stamp is not. The filter
// meets the mallet at the detection's stamp, so it sees the hit, and its track equals the one of
// the other arrival order (each detection before the joint states of its time: the mallet's last
// state before the stamp, extrapolated), up to rounding.
TEST(PuckFilter, MalletIsTakenAtTheMeasurementsStampWhateverTheArrivalOrder) {
  const std::int64_t T = 8'333'333, ms = 1'000'000, lag = 12 * ms;
  const double contact = 0.03165 + 0.04815, e = 0.8;
  std::int64_t t_back = -1;  // when the mallet pulls back
  const auto mallet_v = [&](std::int64_t t) { return t_back >= 0 && t >= t_back ? 1.0 : -1.0; };
  const auto mallet_x = [&](std::int64_t t) {
    if (t_back < 0 || t < t_back) return -static_cast<double>(t) * 1e-9;
    return -static_cast<double>(t_back) * 1e-9 + static_cast<double>(t - t_back) * 1e-9;
  };
  // Detections of the puck (truth with the hit), every T.
  std::vector<PuckMeasurement> detections;
  double x = -0.4, vx = 1.0;
  for (int k = 1; k <= 60; ++k) {
    const std::int64_t t = k * T;
    x += vx * T * 1e-9;
    if (t_back < 0 && mallet_x(t) - x < contact) {
      vx = -e * vx + (1 + e) * -1.0;
      x = mallet_x(t) - contact - 0.001;
      t_back = t + 2 * ms;
    }
    detections.push_back({t, x, 0.1, 0.0, false});
  }
  ASSERT_GE(t_back, 0);
  // Order A: joint states run `lag` ahead of the detections. Order B: each detection first, then
  // the joint states up to its stamp.
  PuckFilter a, b;
  std::int64_t js_a = 0, js_b = 0;
  int hits_a = 0, hits_b = 0;
  for (const auto& d : detections) {
    for (; js_a <= d.stamp_ns + lag; js_a += ms) a.set_mallet(js_a, mallet_x(js_a), 0.1, mallet_v(js_a), 0.0);
    if (a.update(d) == UpdateResult::kMalletHit) ++hits_a;
    if (b.update(d) == UpdateResult::kMalletHit) ++hits_b;
    for (; js_b <= d.stamp_ns; js_b += ms) b.set_mallet(js_b, mallet_x(js_b), 0.1, mallet_v(js_b), 0.0);
    ASSERT_LT((a.current().state - b.current().state).cwiseAbs().maxCoeff(), 1e-9) << "at " << d.stamp_ns;
  }
  EXPECT_EQ(hits_a, 1);
  EXPECT_EQ(hits_b, 1);
  EXPECT_NEAR(a.current().state[3], vx, 0.1);
}

TEST(PuckFilter, NoRimInTheGoalMouth) {
  PuckFilter f;
  StateVector s;
  s << 0.9, 0.0, 0.0, 2.0, 0.0, 0.0;
  StateMatrix P = StateMatrix::Identity() * 1e-6;
  EXPECT_EQ(f.propagate(s, P, 0.1), 0);
  EXPECT_GT(s[0], 1.0) << "the puck leaves through the goal";
}

TEST(PuckFilter, StatusReinitialisationAndBadInput) {
  PuckFilterConfig c;
  PuckFilter f(c);
  const std::int64_t T = 8'333'333;
  EXPECT_EQ(f.update({0, 0.0, 0.0, 0.0, false}), UpdateResult::kInitialized);
  EXPECT_EQ(f.predict(0).status, TrackStatus::kInitializing);
  // Moving at +1 m/s in x.
  std::int64_t t = 0;
  double x = 0.0;
  for (int k = 1; k <= 30; ++k) {
    t += T;
    x += 1.0 * T * 1e-9 * std::exp(-0.5 * t * 1e-9);
    const auto r = f.update({t, x, 0.0, 0.0, false});
    EXPECT_TRUE(r == UpdateResult::kAccepted) << k << " " << to_string(r);
  }
  EXPECT_EQ(f.predict(t).status, TrackStatus::kTracking);
  EXPECT_NEAR(f.current().state[3], std::exp(-0.5 * t * 1e-9), 0.05);
  EXPECT_EQ(f.predict(t + 100'000'000).status, TrackStatus::kCoasting);
  EXPECT_EQ(f.predict(t + 600'000'000).status, TrackStatus::kLost);
  EXPECT_EQ(f.update({t - T, x, 0.0, 0.0, false}), UpdateResult::kOutOfOrder);
  EXPECT_EQ(f.update({t + T, std::nan(""), 0.0, 0.0, false}), UpdateResult::kInvalid);

  // An unmodelled change of motion (a mallet hit): the puck suddenly goes back at 2 m/s.
  // The first measurements are gated out, then the track restarts from them.
  double xb = x;
  int rejected = 0;
  UpdateResult r = UpdateResult::kAccepted;
  for (int k = 1; k <= 6; ++k) {
    t += T;
    xb -= 2.0 * T * 1e-9;
    r = f.update({t, xb, 0.0, 0.0, false});
    if (r == UpdateResult::kRejectedOutlier) ++rejected;
    if (r == UpdateResult::kReinitialized) break;
  }
  EXPECT_EQ(r, UpdateResult::kReinitialized);
  EXPECT_EQ(rejected, c.reinit_after - 1);
  EXPECT_NEAR(f.current().state[3], -2.0, 0.3);
  EXPECT_EQ(f.counters().reinitializations, 1u);

  // Lost, and found elsewhere: a new track without gating.
  t += 1'000'000'000;
  EXPECT_EQ(f.update({t, -0.5, 0.3, 1.0, true}), UpdateResult::kInitialized);
  EXPECT_NEAR(f.current().state[0], -0.5, 1e-12);
  EXPECT_NEAR(f.current().state[2], 1.0, 1e-12);
  // A wrapped yaw measurement is not an outlier: 1.0 + 2 pi is the same angle.
  t += T;
  EXPECT_EQ(f.update({t, -0.5, 0.3, 1.0 - 2 * M_PI + 0.01, true}), UpdateResult::kAccepted);
  EXPECT_NEAR(f.current().state[2], 1.0, 0.02);
}

}  // namespace
}  // namespace airhockey::estimator
