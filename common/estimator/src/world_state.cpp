#include "estimator/world_state.hpp"

#include <algorithm>
#include <cmath>

#include "config/config.hpp"

namespace airhockey::estimator {

using config::Range;

void read_config(config::Node& n, FrameSyncConfig& c) {
  n.optional("enabled", c.enabled);
  n.optional("frame_age_s", c.frame_age_s, Range{0.0, 1.0});
  n.optional("timeout_s", c.timeout_s, Range{1e-3, 10.0});
}

void read_config(config::Node& n, WorldStateConfig& c) {
  n.optional("filter", c.filter);
  n.optional("frame_sync", c.frame_sync);
  n.optional("control_rate_hz", c.control_rate_hz, Range{1.0, 1000.0});
  n.optional("puck_stale_s", c.puck_stale_s, Range{1e-3, 10.0});
  n.optional("joints_stale_s", c.joints_stale_s, Range{1e-4, 10.0});
  n.optional("future_tolerance_s", c.future_tolerance_s, Range{0.0, 10.0});
  n.optional("clock_reset_s", c.clock_reset_s, Range{0.01, 1e5});
  n.optional("resync_after", c.resync_after, Range{1, 1000});
  n.optional("action_filter_ratio", c.action_filter_ratio, Range{1e-3, 1.0});
  n.optional("min_detection_confidence", c.min_detection_confidence, Range{0.0, 1.0});
  n.optional("table_margin", c.table_margin, Range{0.0, 2.0});
  n.optional("joint_position_margin", c.joint_position_margin, Range{0.0, 1.0});
  n.optional("joint_velocity_factor", c.joint_velocity_factor, Range{1.0, 10.0});
  n.optional("max_action", c.max_action, Range{1e-3, 1e6});
}

const char* to_string(InputStatus s) {
  switch (s) {
    case InputStatus::kAccepted: return "accepted";
    case InputStatus::kNotDetected: return "not_detected";
    case InputStatus::kNonFinite: return "non_finite";
    case InputStatus::kOutOfRange: return "out_of_range";
    case InputStatus::kFromTheFuture: return "from_the_future";
    case InputStatus::kStale: return "stale";
    case InputStatus::kClockReset: return "clock_reset";
  }
  return "?";
}

namespace {
template <typename C>
bool all_finite(const C& c) {
  return std::all_of(c.begin(), c.end(), [](double v) { return std::isfinite(v); });
}
}  // namespace

WorldStateAssembler::WorldStateAssembler(const WorldStateConfig& config)
    : config_(config),
      limits_(kinematics::iiwa14_limits()),
      filter_(config.filter),
      period_ns_(static_cast<std::int64_t>(std::llround(1e9 / config.control_rate_hz))),
      action_filter_(config.action_filter_ratio) {
  if (!(config.control_rate_hz > 0)) throw std::invalid_argument("WorldStateAssembler: control_rate_hz must be > 0");
}

void WorldStateAssembler::count(InputCounters& c, InputStatus s) {
  switch (s) {
    case InputStatus::kAccepted: ++c.accepted; break;
    case InputStatus::kNotDetected: ++c.not_detected; break;
    case InputStatus::kNonFinite: ++c.non_finite; break;
    case InputStatus::kOutOfRange: ++c.out_of_range; break;
    case InputStatus::kFromTheFuture: ++c.from_future; break;
    case InputStatus::kStale: ++c.stale; break;
    case InputStatus::kClockReset: ++c.accepted; ++c.clock_resets; break;
  }
}

void WorldStateAssembler::track_sequence(InputCounters& c, const std::string& key, std::uint64_t seq) {
  if (seq == 0) return;
  auto& last = last_seq_[key];
  if (last != 0 && seq > last + 1) c.sequence_gaps += seq - last - 1;
  if (seq > last || seq + 1000 < last) last = seq;  // a restarted writer starts again at 1
}

void WorldStateAssembler::restart() {
  filter_.reset();
  joints_.reset();
  tick_joints_.reset();
  crossed_tick_ = false;
  now_ns_ = -1;
  tick_pending_ = false;
  last_detection_ns_ = -1;
  newest_frame_ns_ = -1;
  action_filter_.reset();
  step_ = 0;
}

InputStatus WorldStateAssembler::on_joint_state(const JointInput& in) {
  track_sequence(joint_counters_, "joints/" + in.source, in.seq);
  InputStatus status = InputStatus::kAccepted;
  if (!all_finite(in.q) || !all_finite(in.qd) || in.stamp_ns < 0) {
    status = InputStatus::kNonFinite;
  } else {
    for (int i = 0; i < kinematics::kNumJoints; ++i) {
      const auto k = static_cast<std::size_t>(i);
      if (std::abs(in.q[k]) > limits_.position_upper[i] + config_.joint_position_margin ||
          std::abs(in.qd[k]) > limits_.velocity[i] * config_.joint_velocity_factor)
        status = InputStatus::kOutOfRange;
    }
  }
  if (status == InputStatus::kAccepted && now_ns_ >= 0) {
    const std::int64_t reset_ns = static_cast<std::int64_t>(config_.clock_reset_s * 1e9);
    if (in.stamp_ns < now_ns_ - reset_ns) {
      restart();
      status = InputStatus::kClockReset;
    } else if (in.stamp_ns <= now_ns_) {
      status = InputStatus::kStale;
    } else if (in.stamp_ns > now_ns_ + reset_ns) {
      // A jump far ahead: refused unless it repeats consistently (a clock that really moved on).
      if (future_joint_count_ > 0 && in.stamp_ns > future_joint_last_ &&
          in.stamp_ns - future_joint_last_ < reset_ns)
        ++future_joint_count_;
      else
        future_joint_count_ = 1;
      future_joint_last_ = in.stamp_ns;
      if (future_joint_count_ < config_.resync_after) {
        status = InputStatus::kFromTheFuture;
      } else {
        restart();
        status = InputStatus::kClockReset;
      }
    }
  }
  count(joint_counters_, status);
  if (status != InputStatus::kAccepted && status != InputStatus::kClockReset) return status;
  future_joint_count_ = 0;
  crossed_tick_ = now_ns_ < 0 || in.stamp_ns >= next_tick_ns_;
  if (crossed_tick_) {
    tick_pending_ = true;
    next_tick_ns_ = (in.stamp_ns / period_ns_) * period_ns_ + period_ns_;
    tick_joints_ = in;
  }
  now_ns_ = in.stamp_ns;
  joints_ = in;
  // The mallet for the filter's hit model.
  const kinematics::JointVector q = Eigen::Map<const kinematics::JointVector>(in.q.data());
  const kinematics::JointVector qd = Eigen::Map<const kinematics::JointVector>(in.qd.data());
  const Eigen::Vector3d mallet = kinematics::robot_to_table(kinematics_.mallet_position(q));
  const Eigen::Vector3d mallet_v = kinematics_.mallet_jacobian(q) * qd;
  filter_.set_mallet(in.stamp_ns, mallet[0], mallet[1], mallet_v[0], mallet_v[1]);
  return status;
}

InputStatus WorldStateAssembler::on_detection(const DetectionInput& in, UpdateResult* result) {
  track_sequence(detection_counters_, "puck/" + in.source, in.seq);
  InputStatus status = InputStatus::kAccepted;
  const auto& t = config_.filter.table;
  if (in.stamp_ns < 0) status = InputStatus::kNonFinite;
  else if (!in.detected) status = InputStatus::kNotDetected;
  else if (!std::isfinite(in.x) || !std::isfinite(in.y) || !std::isfinite(in.confidence) ||
           (in.yaw_valid && !std::isfinite(in.yaw)))
    status = InputStatus::kNonFinite;
  else if (std::abs(in.x) > t.half_length + config_.table_margin ||
           std::abs(in.y) > t.half_width + config_.table_margin || in.confidence < 0.0 || in.confidence > 1.0)
    status = InputStatus::kOutOfRange;
  else if (in.confidence < config_.min_detection_confidence)
    status = InputStatus::kNotDetected;
  else if (now_ns_ >= 0 && in.stamp_ns > now_ns_ + static_cast<std::int64_t>(config_.future_tolerance_s * 1e9))
    status = InputStatus::kFromTheFuture;
  if (status == InputStatus::kAccepted) {
    const UpdateResult r = filter_.update({in.stamp_ns, in.x, in.y, in.yaw, in.yaw_valid});
    if (result) *result = r;
    if (r == UpdateResult::kOutOfOrder) status = InputStatus::kStale;
    else if (r == UpdateResult::kInvalid) status = InputStatus::kNonFinite;
    else if (r != UpdateResult::kRejectedOutlier) last_detection_ns_ = in.stamp_ns;
  }
  count(detection_counters_, status);
  // Frame synchronisation: any detection message of a frame, with or without a puck, says that
  // the vision has processed that frame.
  if (in.stamp_ns >= 0 && status != InputStatus::kFromTheFuture) {
    newest_frame_ns_ = std::max(newest_frame_ns_, in.stamp_ns);
    frame_wait_suspended_ = false;
  }
  return status;
}

bool WorldStateAssembler::frames_ready(std::int64_t stamp_ns) const {
  const FrameSyncConfig& f = config_.frame_sync;
  if (!f.enabled || frame_wait_suspended_) return true;
  return newest_frame_ns_ >= 0 && newest_frame_ns_ >= stamp_ns - static_cast<std::int64_t>(std::llround(f.frame_age_s * 1e9));
}

void WorldStateAssembler::frame_wait_timed_out(std::int64_t stamp_ns) {
  if (!frames_ready(stamp_ns) || action_ready()) {
    ++frame_wait_timeouts_;
    frame_wait_suspended_ = true;
  } else {
    ++action_wait_timeouts_;
  }
}

bool WorldStateAssembler::action_ready() const {
  if (!config_.frame_sync.enabled || !episode_active_ || awaited_action_ns_ < 0) return true;
  return last_action_ns_ >= awaited_action_ns_;
}

InputStatus WorldStateAssembler::on_action(const ActionInput& in) {
  track_sequence(action_counters_, "action/" + in.source, in.seq);
  InputStatus status = InputStatus::kAccepted;
  if (in.stamp_ns < 0 || !all_finite(in.action)) status = InputStatus::kNonFinite;
  else if (in.action.size() != static_cast<std::size_t>(kActionSize) ||
           std::any_of(in.action.begin(), in.action.end(), [&](double a) { return std::abs(a) > config_.max_action; }))
    status = InputStatus::kOutOfRange;
  else if (now_ns_ >= 0 && in.stamp_ns > now_ns_ + static_cast<std::int64_t>(config_.future_tolerance_s * 1e9))
    status = InputStatus::kFromTheFuture;
  else if (in.episode_id < episode_id_)
    status = InputStatus::kStale;
  if (status == InputStatus::kAccepted) {
    observation::ActionVector a{};
    std::copy(in.action.begin(), in.action.end(), a.begin());
    action_filter_.apply(a);
    if (in.episode_id == episode_id_) last_action_ns_ = std::max(last_action_ns_, in.stamp_ns);
  }
  count(action_counters_, status);
  return status;
}

void WorldStateAssembler::start_episode(std::uint64_t episode_id) {
  episode_id_ = episode_id;
  // An episode's steps count from 1: the first world state after START is the learner's first
  // observation (the coordinator's horizon, the learner and the STOP's final_step count from 1).
  step_ = 1;
  action_filter_.reset();
  episode_active_ = true;
  awaited_action_ns_ = last_action_ns_ = -1;
}

bool WorldStateAssembler::due() const { return tick_pending_; }

WorldState WorldStateAssembler::assemble(std::int64_t stamp_ns) {
  WorldState w;
  w.stamp_ns = stamp_ns;
  w.episode_id = episode_id_;
  w.step = step_++;
  tick_pending_ = false;
  // The learner answers every world state of an episode: the next one waits for it.
  if (episode_active_) awaited_action_ns_ = stamp_ns;
  w.puck = filter_.predict(stamp_ns);
  w.puck_lost = w.puck.status == TrackStatus::kLost;
  w.puck_stale = last_detection_ns_ < 0 ||
                 static_cast<double>(stamp_ns - last_detection_ns_) * 1e-9 > config_.puck_stale_s;
  const JointInput* j = tick_joints_ && tick_joints_->stamp_ns == stamp_ns ? &*tick_joints_
                        : joints_                                        ? &*joints_
                                                                         : nullptr;
  if (j) {
    w.q = j->q;
    w.qd = j->qd;
    w.joints_stale = static_cast<double>(stamp_ns - j->stamp_ns) * 1e-9 > config_.joints_stale_s;
  }
  const kinematics::JointVector q = Eigen::Map<const kinematics::JointVector>(w.q.data());
  const kinematics::JointVector qd = Eigen::Map<const kinematics::JointVector>(w.qd.data());
  const Eigen::Vector3d mallet = kinematics::robot_to_table(kinematics_.mallet_position(q));
  const Eigen::Vector3d mallet_v = kinematics_.mallet_jacobian(q) * qd;
  for (int i = 0; i < 3; ++i) {
    w.mallet_position[static_cast<std::size_t>(i)] = mallet[i];
    w.mallet_velocity[static_cast<std::size_t>(i)] = mallet_v[i];
  }
  observation::ObservationInputs in;
  const auto& s = w.puck.state;
  for (std::size_t i = 0; i < 3; ++i) {
    in.puck_pose[i] = s[static_cast<Eigen::Index>(i)];
    in.puck_velocity[i] = s[static_cast<Eigen::Index>(i + 3)];
  }
  in.q = w.q;
  in.qd = w.qd;
  in.mallet_position = w.mallet_position;
  in.mallet_velocity = w.mallet_velocity;
  in.previous_action = action_filter_.state();
  w.observation = observation::assemble_observation(in);
  return w;
}

}  // namespace airhockey::estimator
