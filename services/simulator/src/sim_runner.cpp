#include "sim_runner.hpp"

#include <pthread.h>
#include <sched.h>
#include <sys/prctl.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <ctime>

#include <spdlog/spdlog.h>

#include "runtime/time.hpp"

namespace airhockey::simulator {

namespace {

void sleep_until_ns(std::int64_t t) {
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(t / runtime::kNsPerSecond);
  ts.tv_nsec = static_cast<long>(t % runtime::kNsPerSecond);
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
  }
}

bool same_pa10(const pa10::State& a, const pa10::State& b) {
  return a.phase == b.phase && a.fault == b.fault && a.in_table_workspace == b.in_table_workspace &&
         a.holding_puck == b.holding_puck && a.command_id == b.command_id &&
         a.last_succeeded == b.last_succeeded && a.sequences_ok == b.sequences_ok &&
         a.sequences_failed == b.sequences_failed && a.commands_refused == b.commands_refused;
}

}  // namespace

// ---- FrameQueue ----

FrameQueue::FrameQueue(std::size_t depth) : depth_(std::max<std::size_t>(depth, 1)) {}

bool FrameQueue::push(camera_model::CameraFrame& frame, bool wait) {
  std::unique_lock<std::mutex> lock(mutex_);
  if (closed_) return false;
  if (queue_.size() >= depth_) {
    if (wait) {
      cv_.wait(lock, [&] { return closed_ || queue_.size() < depth_; });
      if (closed_) return false;
    } else {
      spares_.push_back(std::move(queue_.front()));
      queue_.pop_front();
      dropped_.fetch_add(1, std::memory_order_relaxed);
    }
  }
  camera_model::CameraFrame slot;
  if (!spares_.empty()) {
    slot = std::move(spares_.back());
    spares_.pop_back();
  }
  std::swap(slot, frame);  // the caller keeps a recycled buffer
  queue_.push_back(std::move(slot));
  cv_.notify_all();
  return true;
}

bool FrameQueue::pop(camera_model::CameraFrame& out, std::chrono::milliseconds timeout) {
  std::unique_lock<std::mutex> lock(mutex_);
  if (!cv_.wait_for(lock, timeout, [&] { return closed_ || !queue_.empty(); })) return false;
  if (queue_.empty()) return false;
  std::swap(out, queue_.front());
  spares_.push_back(std::move(queue_.front()));
  queue_.pop_front();
  cv_.notify_all();
  return true;
}

void FrameQueue::close() {
  std::lock_guard<std::mutex> lock(mutex_);
  closed_ = true;
  cv_.notify_all();
}

// ---- Runner ----

RunnerConfig make_runner_config(const SimulatorServiceConfig& c) {
  RunnerConfig r;
  r.mode = parse_clock_mode(c.clock.mode);
  r.time_scale = r.mode == ClockMode::kScaled ? c.clock.time_scale : 1.0;
  r.lock_step_timeout_ns = runtime::s_to_ns(c.clock.lock_step_timeout_s);
  r.on_timeout = c.clock.lock_step_on_timeout == "hold" ? TimeoutAction::kHold : TimeoutAction::kAdvance;
  r.republish_ns = runtime::s_to_ns(c.clock.lock_step_republish_s);
  r.max_lag_ns = runtime::s_to_ns(c.clock.max_lag_s);
  r.realtime_priority = c.clock.realtime_priority;
  r.pa10 = c.pa10;
  return r;
}

Runner::Runner(physics::Simulation& sim, const RunnerConfig& config, Outputs& outputs, FrameQueue* frames)
    : sim_(sim), config_(config), outputs_(outputs), frames_(frames), gripper_(config.pa10) {
  if (!(config.time_scale > 0.0)) throw std::invalid_argument("Runner: time_scale must be positive");
  tick_ns_ = sim.physics().tick_ns();
  control_period_ns_ = static_cast<std::int64_t>(std::llround(sim.config().driver.control_period_s * 1e9));
  if (tick_ns_ <= 0 || control_period_ns_ % tick_ns_ != 0)
    throw std::invalid_argument("Runner: the control period is not a whole number of physics ticks");
  ticks_per_period_ = static_cast<int>(control_period_ns_ / tick_ns_);
  pa10_period_ns_ = runtime::s_to_ns(config.pa10.state_period_s);
  last_pa10_ = sim.pa10_state();
  stats_.sim_time_ns = sim.time_ns();
}

void Runner::push_input(const Input& in) {
  {
    std::lock_guard<std::mutex> lock(input_mutex_);
    // A sender far ahead of a stalled loop: keep the newest (commands are 50 Hz).
    if (inputs_.size() >= 4096) inputs_.pop_front();
    inputs_.push_back(in);
  }
  input_cv_.notify_one();
}

void Runner::post_joint_velocity(const physics::JointArray& qd, std::int64_t stamp_ns, double period_s) {
  Input in{Input::Kind::kJointVelocity};
  in.qd = qd;
  in.stamp_ns = stamp_ns;
  in.period_s = period_s;
  push_input(in);
}

void Runner::post_pa10(const pa10::Command& command) {
  Input in{Input::Kind::kPa10};
  in.pa10 = command;
  push_input(in);
}

void Runner::post_episode_start(std::uint64_t episode_id) {
  Input in{Input::Kind::kEpisodeStart};
  in.episode_id = episode_id;
  push_input(in);
}

void Runner::stop() {
  {
    std::lock_guard<std::mutex> lock(input_mutex_);
    stop_ = true;
  }
  input_cv_.notify_all();
}

bool Runner::apply(const Input& in) {
  switch (in.kind) {
    case Input::Kind::kPa10: {
      if (sim_.pa10_command(in.pa10) == pa10::CommandResult::kAccepted) {
        ++stats_.pa10_accepted;
        gripper_.on_accepted(in.pa10);
      } else {
        ++stats_.pa10_refused;
      }
      publish_pa10(true);
      return false;
    }
    case Input::Kind::kEpisodeStart:
      // A new episode: the referee starts afresh (goal, off table, returned, contact counts).
      sim_.physics().clear_events();
      referee_.clear();
      ++stats_.episode_starts;
      return false;
    case Input::Kind::kJointVelocity:
      break;
  }
  const double period_s = static_cast<double>(control_period_ns_) * 1e-9;
  if (std::abs(in.period_s - period_s) > 1e-6) {
    ++stats_.rejected_period;
    return false;
  }
  // Stamps are this clock's: one from beyond the next period comes from another clock.
  if (in.stamp_ns > sim_.time_ns() + control_period_ns_) {
    ++stats_.rejected_future;
    return false;
  }
  if (config_.mode == ClockMode::kLockStep && in.stamp_ns <= last_advance_stamp_ns_) {
    ++stats_.lock_step_duplicates;
    return false;
  }
  switch (sim_.set_joint_velocity_command(in.qd, in.stamp_ns)) {
    case robot_driver::CommandResult::kAccepted:
      ++stats_.commands_accepted;
      return true;
    case robot_driver::CommandResult::kRejectedStale:
      ++stats_.rejected_stale;
      return false;
    case robot_driver::CommandResult::kRejectedNonFinite:
      ++stats_.rejected_nonfinite;
      return false;
  }
  return false;
}

void Runner::publish_truth() {
  GroundTruthSample s;
  s.truth = sim_.ground_truth();
  s.event = referee_.update(s.truth);
  s.puck_on_table = puck_on_table(s.truth);
  outputs_.ground_truth(s);
}

void Runner::publish_pa10(bool force) {
  const pa10::State& st = sim_.pa10_state();
  const auto gripper = gripper_.update(st);
  const std::int64_t now = sim_.time_ns();
  if (!force && same_pa10(st, last_pa10_) && now < next_pa10_ns_) return;
  outputs_.pa10_state(Pa10Sample{now, st, gripper});
  last_pa10_ = st;
  next_pa10_ns_ = now + pa10_period_ns_;
}

void Runner::publish_initial() {
  stats_.sim_time_ns = sim_.time_ns();
  outputs_.joint_state(sim_.joint_state());
  publish_truth();
  publish_pa10(true);
}

void Runner::step_and_publish(bool wait_for_frames) {
  sim_.step();
  ++stats_.ticks;
  publish_tick(wait_for_frames);
}

void Runner::publish_tick(bool wait_for_frames) {
  const std::int64_t now = sim_.time_ns();
  stats_.sim_time_ns = now;
  outputs_.joint_state(sim_.joint_state());
  if (now % control_period_ns_ == 0) publish_truth();
  publish_pa10(false);
  if (frames_)
    while (sim_.take_camera_frame(frame_))
      if (frames_->push(frame_, wait_for_frames)) ++stats_.frames;
}

void Runner::advance_period() {
  for (int k = 0; k < ticks_per_period_ && !stop_; ++k) step_and_publish(true);
}

bool Runner::lock_step_cycle(std::int64_t timeout_ns) {
  using Clock = std::chrono::steady_clock;
  const auto start = Clock::now();
  const auto deadline = start + std::chrono::nanoseconds(timeout_ns);
  auto next_republish = config_.republish_ns > 0 ? start + std::chrono::nanoseconds(config_.republish_ns)
                                                 : Clock::time_point::max();
  while (!stop_) {
    Input in{Input::Kind::kEpisodeStart};
    bool have = false;
    {
      std::unique_lock<std::mutex> lock(input_mutex_);
      input_cv_.wait_until(lock, std::min(deadline, next_republish), [&] { return stop_ || !inputs_.empty(); });
      if (!inputs_.empty()) {
        in = inputs_.front();
        inputs_.pop_front();
        have = true;
      }
    }
    if (have) {
      if (apply(in) && in.kind == Input::Kind::kJointVelocity) {
        last_advance_stamp_ns_ = in.stamp_ns;
        advance_period();
        return true;
      }
      continue;
    }
    if (stop_) break;
    const auto now = Clock::now();
    if (now >= deadline) {
      if (config_.on_timeout == TimeoutAction::kHold) return false;
      ++stats_.lock_step_timeouts;
      advance_period();
      return true;
    }
    if (now >= next_republish) {
      outputs_.joint_state(sim_.joint_state());
      publish_truth();
      next_republish += std::chrono::nanoseconds(config_.republish_ns);
    }
  }
  return false;
}

void Runner::record_period(std::int64_t wake_ns, std::int64_t deadline_ns) {
  std::lock_guard<std::mutex> lock(timing_mutex_);
  wake_lag_max_ns_ = std::max(wake_lag_max_ns_, wake_ns - deadline_ns);
  if (last_wake_ns_ >= 0) {
    const std::int64_t p = wake_ns - last_wake_ns_;
    const auto bin = static_cast<std::size_t>(std::clamp<std::int64_t>(p / kBinNs, 0, kBins));
    ++period_bins_[bin];
    ++period_samples_;
    period_max_ns_ = std::max(period_max_ns_, p);
  }
  last_wake_ns_ = wake_ns;
}

TimingReport Runner::take_timing() {
  std::lock_guard<std::mutex> lock(timing_mutex_);
  TimingReport r;
  r.samples = period_samples_;
  r.max_us = static_cast<double>(period_max_ns_) * 1e-3;
  r.max_wake_lag_us = static_cast<double>(wake_lag_max_ns_) * 1e-3;
  const auto quantile = [&](double q) {
    const auto target = static_cast<std::uint64_t>(std::ceil(q * static_cast<double>(period_samples_)));
    std::uint64_t seen = 0;
    for (std::size_t i = 0; i <= kBins; ++i) {
      seen += period_bins_[i];
      if (seen >= std::max<std::uint64_t>(target, 1))
        return (static_cast<double>(i) + 0.5) * static_cast<double>(kBinNs) * 1e-3;
    }
    return r.max_us;
  };
  if (period_samples_ > 0) {
    r.median_us = quantile(0.5);
    r.p99_us = quantile(0.99);
  }
  std::fill(period_bins_.begin(), period_bins_.end(), 0u);
  period_samples_ = 0;
  period_max_ns_ = 0;
  wake_lag_max_ns_ = 0;
  return r;
}

void Runner::run_timed() {
  // Absolute deadlines: tick k of this time base is due at base_wall + k * tick / time_scale.
  std::vector<Input> pending;
  pending.reserve(64);
  const auto drain = [&] {
    {
      std::lock_guard<std::mutex> lock(input_mutex_);
      for (auto& in : inputs_) pending.push_back(in);
      inputs_.clear();
    }
    for (const auto& in : pending) apply(in);
    pending.clear();
  };
  const double wall_per_sim = 1.0 / config_.time_scale;
  const auto tick_wall_ns = static_cast<std::int64_t>(std::llround(static_cast<double>(tick_ns_) * wall_per_sim));
  std::int64_t base_wall = runtime::monotonic_ns();
  std::int64_t base_sim = sim_.time_ns();
  // Compute one tick ahead; publish it at its deadline.
  drain();
  sim_.step();
  ++stats_.ticks;
  while (!stop_) {
    const std::int64_t deadline =
        base_wall + std::llround(static_cast<double>(sim_.time_ns() - base_sim) * wall_per_sim);
    sleep_until_ns(deadline);
    const std::int64_t wake = runtime::monotonic_ns();
    if (wake - deadline > config_.max_lag_ns) {
      ++stats_.resyncs;
      base_wall = wake;
      base_sim = sim_.time_ns();
    } else if (wake - deadline > tick_wall_ns) {
      ++stats_.deadline_misses;
    }
    record_period(wake, deadline);
    // Publish the state computed for this deadline (real time never waits for frames).
    publish_tick(false);
    // Then the next one.
    drain();
    sim_.step();
    ++stats_.ticks;
  }
}

void Runner::run() {
  prctl(PR_SET_TIMERSLACK, 1UL, 0UL, 0UL, 0UL);  // wake-ups to the microsecond, not 50 us
  if (config_.realtime_priority > 0) {
    sched_param param{};
    param.sched_priority = config_.realtime_priority;
    const int err = pthread_setschedparam(pthread_self(), SCHED_FIFO, &param);
    if (err != 0)
      spdlog::warn("physics thread: SCHED_FIFO priority {} refused ({}); running with normal scheduling",
                   config_.realtime_priority, std::strerror(err));
    else
      spdlog::info("physics thread: SCHED_FIFO priority {}", config_.realtime_priority);
  }
  publish_initial();
  if (config_.mode == ClockMode::kLockStep) {
    while (!stop_) lock_step_cycle(config_.lock_step_timeout_ns);
  } else {
    run_timed();
  }
}

}  // namespace airhockey::simulator
