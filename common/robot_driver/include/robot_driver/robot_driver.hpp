#pragma once
// The iiwa's low-level driver: a 50 Hz desired joint velocity in, a 1 kHz torque out.
//
// Every control period (default 20 ticks of 1 ms) the driver plans one segment of the reference
// trajectory from its start state (q0, v0) to (q1, v1): v1 is the latest desired velocity,
// clamped to the velocity limit, to the acceleration limit (|v1 - v0| <= a T) and to what still
// allows a stop before the soft position limits; q1 = q0 + (v0 + v1) T / 2. The segment is a
// cubic in q and qd; with that q1 its velocity is linear in time (constant acceleration).
// When a new command starts to run (DriverConfig::command_start):
//   next_segment: at the next segment boundary; a segment starts where the previous one ends,
//     so a command waits up to one period (default).
//   on_arrival: at the next update after it is accepted; the running segment is cut at the
//     current reference (q_ref, qd_ref) and a new segment of one full period starts there, so
//     the next boundary is T after the arrival. The velocity stays continuous and the
//     acceleration within the limit. A command that arrives at a boundary runs exactly as with
//     next_segment.
// At every tick the driver tracks the reference with
//   tau = ID(q, qd, qdd_ref) + Kp (q_ref - q) + Kd (qd_ref - qd),
// the inverse dynamics supplied by the plant (DynamicsModel), and clamps tau to the torque
// limits. If the newest command is older than command_timeout_s (default 2 control periods) the
// driver brings the reference to rest at the acceleration limit and holds it (safe stop).
//
// Units: rad, rad/s, rad/s^2, N m, seconds; stamps are int64 nanoseconds of the plant's clock.
// The real-time methods (set_command, update) never throw and never allocate.

#include <array>
#include <cstdint>
#include <string>

#include "robot_driver/cubic.hpp"

namespace airhockey::config {
class Node;
}

namespace airhockey::robot_driver {

constexpr int kNumJoints = 7;
using JointArray = std::array<double, kNumJoints>;

/// Joint limits. Defaults: the iiwa 14 R820 data sheet (facts sheet).
struct JointLimits {
  JointArray position_upper{2.96706, 2.0944, 2.96706, 2.0944, 2.96706, 2.0944, 3.05433};  ///< hard, symmetric [rad]
  double soft_margin = 0.0349066;  ///< the reference stays this far inside the hard limits [rad] (2 deg)
  JointArray velocity{1.48353, 1.48353, 1.74533, 1.30900, 2.26893, 2.35619, 2.35619};  ///< [rad/s]
  JointArray acceleration{14.8353, 14.8353, 17.4533, 13.0900, 22.6893, 23.5619, 23.5619};  ///< [rad/s^2]
  JointArray torque{320, 320, 176, 176, 110, 40, 40};  ///< [N m]
};

/// When a newly accepted command starts to shape the reference.
enum class CommandStart {
  kNextSegment,  ///< from the next segment boundary (up to one period late)
  kOnArrival,    ///< at once: the running segment is re-planned from the current reference
};
const char* to_string(CommandStart start);

struct DriverConfig {
  JointArray kp{1500, 1500, 1200, 1200, 1000, 1000, 500};  ///< [N m/rad]
  JointArray kd{60, 80, 60, 30, 10, 1, 0.5};               ///< [N m s/rad]
  JointLimits limits;
  double control_period_s = 0.02;   ///< one 50 Hz command period
  double tick_s = 0.001;            ///< physics / torque loop period
  double command_timeout_s = 0.04;  ///< no fresh command for this long -> safe stop
  bool feed_forward = true;         ///< use the inverse dynamics (false: PD plus nothing)
  /// Tracking error beyond which the reference is re-synchronised to the measured state (after
  /// a collision or a blocked joint) instead of pulling ever harder [rad].
  double resync_error = 0.3;
  /// The reference uses this fraction of the velocity and acceleration limits, leaving headroom
  /// for the tracking error so that the measured motion stays within the limits.
  double reference_limit_scale = 0.95;
  /// When a new command starts to run (YAML: next_segment | on_arrival).
  CommandStart command_start = CommandStart::kNextSegment;
};

void read_config(config::Node& n, JointLimits& c);
void read_config(config::Node& n, DriverConfig& c);
/// Loads configs/sim/driver.yaml-style files; throws config::ConfigError.
DriverConfig load_driver_config(const std::string& path);

/// Inverse dynamics of the plant at its CURRENT state (the one the measured q, qd came from):
/// returns tau = M(q) qdd + c(q, qd) + g(q). Implemented by the physics side (MuJoCo) or, in
/// tests, by any model.
class DynamicsModel {
 public:
  virtual ~DynamicsModel() = default;
  virtual JointArray inverse_dynamics(const JointArray& qdd) = 0;
};

enum class DriverMode {
  kHolding,   ///< no command yet since reset: holds the reset pose
  kTracking,  ///< following fresh commands
  kStopping,  ///< commands stopped: decelerating at the acceleration limit
  kStopped,   ///< commands stopped: at rest, holding
};
const char* to_string(DriverMode mode);

enum class CommandResult { kAccepted, kRejectedNonFinite, kRejectedStale };

struct DriverStatus {
  DriverMode mode = DriverMode::kHolding;
  JointArray q_ref{}, qd_ref{}, qdd_ref{};  ///< reference at the last update
  JointArray tracking_error{};       ///< q_ref - q at the last update [rad]
  double max_abs_tracking_error = 0.0;  ///< max over joints, last update [rad]
  double peak_tracking_error = 0.0;     ///< max since reset [rad]
  JointArray tau{};                  ///< torque of the last update, after clamping [N m]
  std::int64_t last_command_stamp_ns = -1;
  std::int64_t ticks = 0;            ///< updates since reset
  std::uint64_t commands_accepted = 0, commands_rejected = 0;
  std::uint64_t velocity_clamps = 0, acceleration_clamps = 0, position_clamps = 0, torque_clamps = 0;
  std::uint64_t resyncs = 0;
  /// Segments planned as a stop because the newest command was older than command_timeout_s
  /// (commands late or missing while the driver had had one).
  std::uint64_t command_timeouts = 0;
  /// on_arrival only: segments re-planned at a command's arrival off a segment boundary.
  std::uint64_t replans = 0;
};

class RobotDriver {
 public:
  /// Throws std::invalid_argument for an inconsistent config (non-positive limits or gains,
  /// a period that is not a whole number of ticks, ...).
  explicit RobotDriver(const DriverConfig& config = {});

  const DriverConfig& config() const { return config_; }
  int ticks_per_period() const { return ticks_per_period_; }

  /// Holds (q, qd = 0) from now on; forgets every command. q is clamped into the soft limits.
  void reset(const JointArray& q, std::int64_t now_ns);

  /// The newest desired joint velocity [rad/s], stamped with the plant clock [ns]. Commands
  /// older than the newest one are rejected; non-finite ones too.
  CommandResult set_command(const JointArray& qd_desired, std::int64_t stamp_ns);

  /// One tick at time now_ns with the measured state; returns the clamped motor torque for the
  /// next tick. Plans a new segment every ticks_per_period() ticks, and with on_arrival also at
  /// the first update after a command was accepted (the period then restarts at that tick).
  JointArray update(std::int64_t now_ns, const JointArray& q, const JointArray& qd,
                    DynamicsModel& dynamics);

  const DriverStatus& status() const { return status_; }

 private:
  /// Plans one period from the start state (q_start [rad], v_start [rad/s]); q, qd are measured.
  void plan_segment(std::int64_t now_ns, const JointArray& q, const JointArray& qd,
                    const JointArray& q_start, const JointArray& v_start);

  DriverConfig config_;
  int ticks_per_period_ = 20;
  std::int64_t command_timeout_ns_ = 40000000;
  JointArray command_{};
  std::int64_t command_stamp_ns_ = -1;
  bool have_command_ = false;
  bool command_pending_ = false;  ///< a command was accepted since the last planned segment
  std::array<CubicSegment, kNumJoints> segment_{};
  JointArray seg_end_q_{}, seg_end_v_{};
  int tick_in_period_ = 0;
  DriverStatus status_;
};

}  // namespace airhockey::robot_driver
