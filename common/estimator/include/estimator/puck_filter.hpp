#pragma once
// Kalman filter of the puck on the air hockey table.
//
// State s = (x, y, yaw, vx, vy, w) in the TABLE frame (origin at the table centre, x towards the
// opponent, z up) [m, m, rad, m/s, m/s, rad/s]; yaw is unwrapped (continuous). Measurements are
// (x, y) and, when the mark was seen, yaw (wrapped; the innovation is wrapped to (-pi, pi]).
//
// Motion model:
//  - free sliding with viscous damping: dv/dt = -k v, dw/dt = -k_w w (k = damping / mass,
//    k_w = yaw damping / inertia), integrated exactly; white acceleration noise as process noise;
//  - rim impacts (Partridge and Spong style, the facts sheet's model): when the puck's edge meets
//    an inner rim face (|x| = half_length - r or |y| = half_width - r, except in a goal mouth),
//    with normal velocity vn, tangential vt (along n x z) and spin w:
//      no slip if |vt + r w| < 3 mu (1 + e) |vn|:  vt' = 2/3 vt - r/3 w,  w' = w/3 - 2 vt / (3 r)
//      otherwise sliding:  vt' = vt - s mu (1 + e) |vn|,  w' = w - 2 s mu (1 + e) |vn| / r,
//                          s = sign(vt + r w)
//      and always vn' = -e vn. A soft rim holds the puck for a moment: the rebound is delayed
//      by impact_delay_s (the puck restarts impact_delay_s * vn' behind the rim face).
//    The exact time of impact inside a prediction step is solved for; the covariance passes the
//    impact through the saltation matrix S = J + (f+ - J f-) n^T / (n^T f-) (J: Jacobian of the
//    impact map, f-/f+: the motion before/after, n: the rim's normal), plus extra velocity noise
//    for the uncertain restitution and friction.
// Outliers: a position innovation whose squared Mahalanobis distance exceeds gate_chi2 (2 degrees
// of freedom) is rejected; a yaw innovation beyond gate_chi2_yaw (1 dof) drops the yaw only.
// Mallet hits: when the mallet's state is given (set_mallet(), from forward kinematics), a
// measurement that is gated out while the puck touches the mallet (centre distance below
// puck + mallet radius + mallet_contact_margin) restarts the track at once, its velocity from the
// facts sheet's mallet impact model applied to the predicted puck:
//   vt' = 2/3 vt,puck + 1/3 vt,mallet,  vn' = -e_m vn,puck + (1 + e_m) vn,mallet.
// Re-initialisation: after reinit_after consecutive rejected measurements that agree with each
// other (a real change of motion the model missed), or when the track is lost (no accepted
// measurement for lost_after_s), the next measurements start a new track.
// The filter is a real-time object: update() and predict() never throw and never allocate.

#include <array>
#include <cstdint>

#include <Eigen/Core>

namespace airhockey::config {
class Node;
}

namespace airhockey::estimator {

using StateVector = Eigen::Matrix<double, 6, 1>;
using StateMatrix = Eigen::Matrix<double, 6, 6>;

struct TableModel {
  double half_length = 0.974;      ///< inner rim faces at |x| = half_length [m]
  double half_width = 0.519;       ///< inner rim faces at |y| = half_width [m]
  double goal_half_width = 0.125;  ///< goal mouths |y| < goal_half_width on the short rims [m]
  double puck_radius = 0.03165;    ///< [m]
};

struct PuckFilterConfig {
  TableModel table;
  double linear_damping = 0.5;    ///< k = damping / mass [1/s] (0.005 N s/m / 0.01 kg)
  double yaw_damping = 0.4;       ///< k_w = yaw damping / inertia [1/s] (2e-6 / 5.0e-6)
  double rim_restitution = 0.7424;
  double rim_friction = 0.1418;
  /// The rebound leaves the rim this much later than an instantaneous impact would (a soft
  /// contact's duration: the simulator's rim contact, natural frequency 400 rad/s, measures
  /// 6.8 ms at 1..4 m/s; 0 for an ideally rigid rim) [s].
  double impact_delay_s = 0.0068;
  double accel_noise = 0.1;       ///< white acceleration noise density [m/s^2 / sqrt(Hz)]
  double yaw_accel_noise = 20.0;  ///< [rad/s^2 / sqrt(Hz)]
  double impact_velocity_std = 0.08;  ///< extra velocity noise per impact, relative to |vn|
  double impact_spin_std = 5.0;       ///< extra spin noise per impact [rad/s]
  double position_std = 0.0008;   ///< measurement noise [m]
  double yaw_std = 0.08;          ///< [rad]
  double initial_velocity_std = 3.0;  ///< new tracks [m/s]
  double initial_spin_std = 30.0;     ///< [rad/s]
  double mallet_radius = 0.04815;      ///< [m]
  double mallet_restitution = 0.8;     ///< e_m of the mallet impact model
  double mallet_contact_margin = 0.01; ///< [m]
  double mallet_velocity_std = 0.4;    ///< velocity std of a track restarted at a mallet hit [m/s]
  double gate_chi2 = 13.82;       ///< 2 dof, p = 0.999 (the facts sheet's 4.605 is p = 0.9)
  double gate_chi2_yaw = 10.83;   ///< 1 dof, p = 0.999
  int reinit_after = 3;           ///< consecutive rejections that restart the track
  double reinit_max_speed = 6.0;  ///< rejected measurements agree if this speed joins them [m/s]
  double coast_after_s = 0.05;    ///< no accepted measurement for this long: coasting
  double lost_after_s = 0.5;      ///< ... and for this long: lost (the next measurement restarts)
};
void read_config(config::Node& n, TableModel& c);
void read_config(config::Node& n, PuckFilterConfig& c);

enum class TrackStatus { kInitializing, kTracking, kCoasting, kLost };
const char* to_string(TrackStatus s);

struct PuckMeasurement {
  std::int64_t stamp_ns = 0;  ///< the frame's exposure stamp
  double x = 0.0, y = 0.0;    ///< table frame [m]
  double yaw = 0.0;           ///< [rad]
  bool yaw_valid = false;
};

enum class UpdateResult {
  kInitialized,    ///< started a new track
  kAccepted,
  kYawRejected,    ///< position accepted, yaw gated out
  kRejectedOutlier,
  kReinitialized,  ///< restarted after consistent rejections
  kMalletHit,      ///< gated out at the mallet: restarted with the mallet impact model
  kOutOfOrder,     ///< older than the filter's time: ignored
  kInvalid,        ///< non-finite: ignored
};
const char* to_string(UpdateResult r);

struct PuckEstimate {
  std::int64_t stamp_ns = 0;  ///< the time the state refers to
  StateVector state = StateVector::Zero();
  StateMatrix covariance = StateMatrix::Identity();
  TrackStatus status = TrackStatus::kLost;
  std::int64_t last_measurement_ns = -1;
  int impacts = 0;  ///< rim impacts predicted since the filter's time (predict() only)
};

struct FilterCounters {
  std::uint64_t accepted = 0, rejected_outliers = 0, yaw_rejected = 0, reinitializations = 0,
                track_starts = 0, out_of_order = 0, invalid = 0, impacts = 0, mallet_hits = 0;
};

class PuckFilter {
 public:
  explicit PuckFilter(const PuckFilterConfig& config = {});

  const PuckFilterConfig& config() const { return config_; }
  UpdateResult update(const PuckMeasurement& m);
  /// The state predicted to `stamp_ns` (>= the filter's time; earlier stamps return the current
  /// state), with the status as it will be then. The filter itself is not changed.
  PuckEstimate predict(std::int64_t stamp_ns) const;
  /// The filter's own state, at the time of the last accepted measurement.
  const PuckEstimate& current() const { return estimate_; }
  bool has_track() const { return estimate_.status != TrackStatus::kLost; }
  const FilterCounters& counters() const { return counters_; }
  void reset();

  /// The mallet's centre and velocity in the table frame at stamp_ns [m, m/s] (the newest known;
  /// extrapolated to each measurement's stamp). Without it mallet hits are handled as any
  /// unmodelled change of motion.
  void set_mallet(std::int64_t stamp_ns, double x, double y, double vx, double vy);

  /// One prediction step of mean and covariance over dt seconds (rim impacts included);
  /// returns the number of impacts. Public for tests and the benchmark.
  int propagate(StateVector& s, StateMatrix& P, double dt) const;

 private:
  void start_track(const PuckMeasurement& m, const StateVector* velocity);
  TrackStatus status_at(std::int64_t stamp_ns) const;

  PuckFilterConfig config_;
  PuckEstimate estimate_;
  FilterCounters counters_;
  bool initializing_ = false;
  // Consecutive rejected measurements (for re-initialisation).
  std::array<PuckMeasurement, 8> rejected_{};
  int n_rejected_ = 0;
  struct Mallet {
    std::int64_t stamp_ns = -1;
    double x = 0, y = 0, vx = 0, vy = 0;
  };
  // The mallet's recent states (the last 256 given: 256 ms of 1 kHz joint states), so that a
  // measurement meets the mallet where it was at the measurement's stamp, not wherever the newest
  // joint state had it when the measurement arrived: the filter's output then does not depend on
  // the arrival order of joint states and detections (a replayed run gives the same states).
  static constexpr std::size_t kMalletHistory = 256;
  std::array<Mallet, kMalletHistory> mallet_history_{};
  std::size_t mallet_next_ = 0, mallet_count_ = 0;
  /// The newest mallet state at or before `stamp_ns`; the oldest kept if all are later; stamp -1
  /// if none was given.
  Mallet mallet_at(std::int64_t stamp_ns) const;
};

}  // namespace airhockey::estimator
