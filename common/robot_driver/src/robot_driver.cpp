#include "robot_driver/robot_driver.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "config/config.hpp"

namespace airhockey::robot_driver {

using config::Range;

void read_config(config::Node& n, JointLimits& c) {
  n.optional("position_upper", c.position_upper, Range{0.01, 3.2});
  n.optional("soft_margin", c.soft_margin, Range{0.0, 0.5});
  n.optional("velocity", c.velocity, Range{1e-3, 10.0});
  n.optional("acceleration", c.acceleration, Range{1e-3, 1000.0});
  n.optional("torque", c.torque, Range{1e-3, 1000.0});
}

void read_config(config::Node& n, DriverConfig& c) {
  n.optional("kp", c.kp, Range{0.0, 1e5});
  n.optional("kd", c.kd, Range{0.0, 1e4});
  n.optional("limits", c.limits);
  n.optional("control_period_s", c.control_period_s, Range{1e-4, 1.0});
  n.optional("tick_s", c.tick_s, Range{1e-5, 0.1});
  n.optional("command_timeout_s", c.command_timeout_s, Range{0.0, 10.0});
  n.optional("feed_forward", c.feed_forward);
  n.optional("resync_error", c.resync_error, Range{1e-3, 10.0});
  n.optional("reference_limit_scale", c.reference_limit_scale, Range{0.1, 1.0});
  std::string start = to_string(c.command_start);
  n.optional("command_start", start, config::OneOf{{"next_segment", "on_arrival"}});
  c.command_start = start == "on_arrival" ? CommandStart::kOnArrival : CommandStart::kNextSegment;
}

DriverConfig load_driver_config(const std::string& path) {
  return config::load_config_file<DriverConfig>(path);
}

const char* to_string(CommandStart start) {
  switch (start) {
    case CommandStart::kNextSegment: return "next_segment";
    case CommandStart::kOnArrival: return "on_arrival";
  }
  return "unknown";
}

const char* to_string(DriverMode mode) {
  switch (mode) {
    case DriverMode::kHolding: return "holding";
    case DriverMode::kTracking: return "tracking";
    case DriverMode::kStopping: return "stopping";
    case DriverMode::kStopped: return "stopped";
  }
  return "unknown";
}

RobotDriver::RobotDriver(const DriverConfig& config) : config_(config) {
  const double ratio = config.control_period_s / config.tick_s;
  ticks_per_period_ = static_cast<int>(std::lround(ratio));
  if (ticks_per_period_ < 1 || std::abs(ratio - ticks_per_period_) > 1e-6)
    throw std::invalid_argument("RobotDriver: control_period_s must be a whole number of ticks");
  for (int i = 0; i < kNumJoints; ++i) {
    const auto k = static_cast<std::size_t>(i);
    const JointLimits& l = config.limits;
    if (!(l.velocity[k] > 0) || !(l.acceleration[k] > 0) || !(l.torque[k] > 0) ||
        !(l.position_upper[k] > l.soft_margin) || !(config.kp[k] >= 0) || !(config.kd[k] >= 0))
      throw std::invalid_argument("RobotDriver: invalid limits or gains for joint " +
                                  std::to_string(i + 1));
  }
  command_timeout_ns_ = static_cast<std::int64_t>(std::llround(config.command_timeout_s * 1e9));
  reset(JointArray{}, 0);
}

void RobotDriver::reset(const JointArray& q, std::int64_t now_ns) {
  (void)now_ns;
  have_command_ = false;
  command_pending_ = false;
  command_ = JointArray{};
  command_stamp_ns_ = std::numeric_limits<std::int64_t>::min();
  tick_in_period_ = 0;
  status_ = DriverStatus{};
  for (int i = 0; i < kNumJoints; ++i) {
    const auto k = static_cast<std::size_t>(i);
    const double up = config_.limits.position_upper[k] - config_.limits.soft_margin;
    seg_end_q_[k] = std::clamp(q[k], -up, up);
    seg_end_v_[k] = 0.0;
    segment_[k] = CubicSegment::hermite(seg_end_q_[k], 0.0, seg_end_q_[k], 0.0, config_.control_period_s);
  }
  status_.q_ref = seg_end_q_;
}

CommandResult RobotDriver::set_command(const JointArray& qd_desired, std::int64_t stamp_ns) {
  for (double v : qd_desired)
    if (!std::isfinite(v)) {
      ++status_.commands_rejected;
      return CommandResult::kRejectedNonFinite;
    }
  if (have_command_ && stamp_ns < command_stamp_ns_) {
    ++status_.commands_rejected;
    return CommandResult::kRejectedStale;
  }
  command_ = qd_desired;
  command_stamp_ns_ = stamp_ns;
  have_command_ = true;
  command_pending_ = true;
  status_.last_command_stamp_ns = stamp_ns;
  ++status_.commands_accepted;
  return CommandResult::kAccepted;
}

namespace {
// Largest end velocity v of this period (trapezoidal q1 = q0 + (v0 + v) T / 2) from which a
// stop at deceleration a still ends before `room` [rad] ahead; -inf when none is. The stop is
// planned in whole periods, which may travel up to a T^2 / 8 more than the continuous v^2 / 2a:
// half a period of margin covers it.
double stoppable_velocity(double room, double v0, double a, double T) {
  room -= 0.5 * a * T * T;
  const double disc = 0.25 * T * T - 2.0 * (0.5 * v0 * T - room) / a;
  if (disc < 0.0) return -std::numeric_limits<double>::infinity();
  return a * (-0.5 * T + std::sqrt(disc));
}
}  // namespace

void RobotDriver::plan_segment(std::int64_t now_ns, const JointArray& q, const JointArray& qd,
                               const JointArray& q_start, const JointArray& v_start) {
  command_pending_ = false;
  // Copies: the arguments may be seg_end_q_, seg_end_v_, which are written below.
  JointArray start_q = q_start, start_v = v_start;
  const double T = config_.control_period_s;
  const double s = config_.reference_limit_scale;
  const JointLimits& lim = config_.limits;

  // Mode from the age of the newest command.
  const bool fresh = have_command_ && now_ns - command_stamp_ns_ <= command_timeout_ns_;
  DriverMode mode = !have_command_ ? DriverMode::kHolding
                    : fresh        ? DriverMode::kTracking
                                   : DriverMode::kStopping;
  if (have_command_ && !fresh) ++status_.command_timeouts;

  // Re-synchronise the reference after a large tracking error (collision, blocked joint).
  double worst = 0.0;
  for (int i = 0; i < kNumJoints; ++i) {
    const auto k = static_cast<std::size_t>(i);
    worst = std::max(worst, std::abs(start_q[k] - q[k]));
  }
  if (worst > config_.resync_error) {
    ++status_.resyncs;
    for (int i = 0; i < kNumJoints; ++i) {
      const auto k = static_cast<std::size_t>(i);
      const double up = lim.position_upper[k] - lim.soft_margin;
      start_q[k] = std::clamp(q[k], -up, up);
      start_v[k] = std::clamp(qd[k], -s * lim.velocity[k], s * lim.velocity[k]);
    }
  }

  bool all_at_rest = true;
  for (int i = 0; i < kNumJoints; ++i) {
    const auto k = static_cast<std::size_t>(i);
    const double q0 = start_q[k], v0 = start_v[k];
    const double vmax = s * lim.velocity[k];
    const double a = s * lim.acceleration[k];
    const double up = lim.position_upper[k] - lim.soft_margin;

    double target = mode == DriverMode::kTracking ? command_[k] : 0.0;
    if (std::abs(target) > vmax) ++status_.velocity_clamps;
    target = std::clamp(target, -vmax, vmax);
    double v1 = target;
    // Keep a stop before the soft limits possible.
    const double v_up = stoppable_velocity(up - q0, v0, a, T);
    const double v_lo = -stoppable_velocity(q0 + up, -v0, a, T);
    if (v1 > v_up || v1 < v_lo) ++status_.position_clamps;
    v1 = std::min(v1, v_up);
    v1 = std::max(v1, v_lo);
    // The acceleration limit has the last word.
    if (v1 > v0 + a * T || v1 < v0 - a * T) {
      if (std::abs(target - v0) > a * T) ++status_.acceleration_clamps;
      v1 = std::clamp(v1, v0 - a * T, v0 + a * T);
    }
    double q1 = q0 + 0.5 * (v0 + v1) * T;
    if (q1 > up || q1 < -up) {
      ++status_.position_clamps;
      q1 = std::clamp(q1, -up, up);
      v1 = 0.0;
    }
    segment_[k] = CubicSegment::hermite(q0, v0, q1, v1, T);
    seg_end_q_[k] = q1;
    seg_end_v_[k] = v1;
    if (v0 != 0.0 || v1 != 0.0) all_at_rest = false;
  }
  if (mode == DriverMode::kStopping && all_at_rest) mode = DriverMode::kStopped;
  status_.mode = mode;
}

JointArray RobotDriver::update(std::int64_t now_ns, const JointArray& q, const JointArray& qd,
                               DynamicsModel& dynamics) {
  if (tick_in_period_ == 0) {
    plan_segment(now_ns, q, qd, seg_end_q_, seg_end_v_);
  } else if (config_.command_start == CommandStart::kOnArrival && command_pending_ && have_command_) {
    // Cut the running segment at this tick's reference and start a full period from there.
    const double t_cut = tick_in_period_ * config_.tick_s;
    JointArray q_cut{}, v_cut{};
    for (int i = 0; i < kNumJoints; ++i) {
      const auto k = static_cast<std::size_t>(i);
      double a_cut = 0.0;
      segment_[k].evaluate(t_cut, q_cut[k], v_cut[k], a_cut);
    }
    plan_segment(now_ns, q, qd, q_cut, v_cut);
    tick_in_period_ = 0;
    ++status_.replans;
  }
  const double t = tick_in_period_ * config_.tick_s;
  if (++tick_in_period_ >= ticks_per_period_) tick_in_period_ = 0;

  JointArray qdd_ref{};
  double worst = 0.0;
  for (int i = 0; i < kNumJoints; ++i) {
    const auto k = static_cast<std::size_t>(i);
    segment_[k].evaluate(t, status_.q_ref[k], status_.qd_ref[k], qdd_ref[k]);
    status_.tracking_error[k] = status_.q_ref[k] - q[k];
    worst = std::max(worst, std::abs(status_.tracking_error[k]));
  }
  status_.qdd_ref = qdd_ref;
  status_.max_abs_tracking_error = worst;
  status_.peak_tracking_error = std::max(status_.peak_tracking_error, worst);

  JointArray tau{};
  if (config_.feed_forward) tau = dynamics.inverse_dynamics(qdd_ref);
  for (int i = 0; i < kNumJoints; ++i) {
    const auto k = static_cast<std::size_t>(i);
    double t_k = tau[k] + config_.kp[k] * status_.tracking_error[k] +
                 config_.kd[k] * (status_.qd_ref[k] - qd[k]);
    if (!std::isfinite(t_k)) t_k = 0.0;
    const double limit = config_.limits.torque[k];
    if (std::abs(t_k) > limit) ++status_.torque_clamps;
    tau[k] = std::clamp(t_k, -limit, limit);
  }
  status_.tau = tau;
  ++status_.ticks;
  return tau;
}

}  // namespace airhockey::robot_driver
