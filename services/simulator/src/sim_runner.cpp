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

// ---- Camera ----

CameraPublisher::CameraPublisher(const camera_model::CameraConfig& config, CameraJobQueue& jobs, Sink sink)
    : camera_(config), jobs_(jobs), sink_(std::move(sink)) {}

void CameraPublisher::run(const std::atomic<bool>& stop, const std::atomic<std::int64_t>& sim_time_ns) {
  CameraJob job;
  while (!stop) {
    // Deliver what is due; then render the next job (short waits while frames are pending).
    while (!pending_.empty() && pending_.front().first <= sim_time_ns.load()) {
      sink_(pending_.front().second);
      ++published_;
      spare_.push_back(std::move(pending_.front().second));
      pending_.pop_front();
    }
    const auto wait = pending_.empty() ? std::chrono::nanoseconds(100'000'000) : std::chrono::nanoseconds(250'000);
    if (!jobs_.pop(job, wait)) continue;
    camera_model::CameraFrame frame;
    if (!spare_.empty()) {
      frame = std::move(spare_.back());
      spare_.pop_back();
    }
    camera_.render(job.scene, job.exposure_start_ns, frame);
    pending_.emplace_back(job.due_ns, std::move(frame));
  }
}

// ---- Runner ----

RunnerConfig make_runner_config(const SimulatorServiceConfig& c) {
  RunnerConfig r;
  r.mode = parse_clock_mode(c.clock.mode);
  r.time_scale = r.mode == ClockMode::kScaled ? c.clock.time_scale : 1.0;
  r.lock_step_timeout_ns = runtime::s_to_ns(c.clock.lock_step_timeout_s);
  r.on_timeout = c.clock.lock_step_on_timeout == "hold" ? TimeoutAction::kHold : TimeoutAction::kAdvance;
  r.republish_ns = runtime::s_to_ns(c.clock.lock_step_republish_s);
  r.vision_lag_ns = runtime::s_to_ns(c.clock.lock_step_vision_lag_s);
  r.vision_wait_ns = runtime::s_to_ns(c.clock.lock_step_vision_wait_s);
  r.max_lag_ns = runtime::s_to_ns(c.clock.max_lag_s);
  r.realtime_priority = c.clock.realtime_priority;
  r.pa10 = c.pa10;
  r.lab_operator = c.lab_operator;
  r.goal_return = c.goal_return;
  return r;
}

Runner::Runner(physics::Simulation& sim, const RunnerConfig& config, Outputs& outputs,
               CameraJobQueue* camera_jobs, const CameraTiming& camera)
    : sim_(sim), config_(config), outputs_(outputs), camera_jobs_(camera_jobs), camera_(camera),
      gripper_(config.pa10), operator_(config.lab_operator),
      goal_return_(config.goal_return) {
  if (!(config.time_scale > 0.0)) throw std::invalid_argument("Runner: time_scale must be positive");
  if (camera_jobs && (camera.period_ns <= 0 || camera.exposure_ns < 0 || camera.latency_ns < 0))
    throw std::invalid_argument("Runner: the camera timing needs a positive period");
  tick_ns_ = sim.physics().tick_ns();
  control_period_ns_ = static_cast<std::int64_t>(std::llround(sim.config().driver.control_period_s * 1e9));
  if (tick_ns_ <= 0 || control_period_ns_ % tick_ns_ != 0)
    throw std::invalid_argument("Runner: the control period is not a whole number of physics ticks");
  ticks_per_period_ = static_cast<int>(control_period_ns_ / tick_ns_);
  pa10_period_ns_ = runtime::s_to_ns(config.pa10.state_period_s);
  last_pa10_ = sim.pa10_state();
  stats_.sim_time_ns = sim.time_ns();
  unsent_.reserve(16);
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

void Runner::post_operator_request(bool waiting) {
  Input in{Input::Kind::kOperator};
  in.waiting = waiting;
  push_input(in);
}

void Runner::post_detection(std::int64_t frame_stamp_ns) {
  {
    std::lock_guard<std::mutex> lock(vision_mutex_);
    newest_detection_ns_ = std::max(newest_detection_ns_, frame_stamp_ns);
    ++detections_;
  }
  vision_cv_.notify_all();
}

void Runner::stop() {
  {
    std::lock_guard<std::mutex> lock(input_mutex_);
    stop_ = true;
  }
  input_cv_.notify_all();
  {
    std::lock_guard<std::mutex> lock(vision_mutex_);
  }
  vision_cv_.notify_all();
}

void Runner::pace_to_vision(std::int64_t tick_ns) {
  if (config_.vision_lag_ns <= 0) return;
  const std::int64_t needed = tick_ns - config_.vision_lag_ns;
  std::unique_lock<std::mutex> lock(vision_mutex_);
  // No vision heard yet, or none since the last wait in vain: the clock runs unpaced.
  if (newest_detection_ns_ >= needed || detections_ == paused_at_detections_) return;
  const auto start = std::chrono::steady_clock::now();
  const bool caught_up = vision_cv_.wait_for(lock, std::chrono::nanoseconds(config_.vision_wait_ns),
                                             [&] { return stop_ || newest_detection_ns_ >= needed; });
  ++stats_.vision_waits;
  stats_.vision_wait_ns += std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now() - start).count();
  if (caught_up) return;
  paused_at_detections_ = detections_;
  const auto timeouts = ++stats_.vision_wait_timeouts;
  if (timeouts <= 20 || timeouts % 100 == 0)
    spdlog::info("lock-step: no puck detection of a frame after {:.3f} s within {:.0f} ms at t={:.3f} s (newest {:.3f} s); "
                 "running unpaced until the next detection ({} such waits so far)",
                 static_cast<double>(needed) * 1e-9, static_cast<double>(config_.vision_wait_ns) * 1e-6,
                 static_cast<double>(sim_.time_ns()) * 1e-9, static_cast<double>(newest_detection_ns_) * 1e-9, timeouts);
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
    case Input::Kind::kOperator:
      operator_.on_request(in.waiting, sim_.time_ns());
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
  // Lock-step runs the period that starts now with a command decided at the state now (or a tick
  // or so before it). One decided a whole period or more ago belongs to a period that already ran
  // (a controller that answered a period twice, or an advance on timeout): applying it would leave
  // every later command a period behind the clock for good, and the driver would time out.
  if (config_.mode == ClockMode::kLockStep && in.stamp_ns <= sim_.time_ns() - control_period_ns_) {
    ++stats_.lock_step_late;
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

void Runner::run_operator() {
  if (!operator_.update(sim_.time_ns(), sim_.pa10_state())) return;
  const auto& place = operator_.config().place;
  sim_.set_puck_state(physics::PuckState{place[0], place[1], 0.0, 0.0, 0.0, 0.0});
  sim_.physics().clear_events();  // out of the goal / back on the table
  ++stats_.operator_placements;
  spdlog::info("operator: puck put back at ({:.3f}, {:.3f}) m at t = {:.3f} s", place[0], place[1],
               static_cast<double>(sim_.time_ns()) * 1e-9);
}

void Runner::run_goal_return() {
  std::array<double, 2> place{};
  if (!goal_return_.update(sim_.time_ns(), sim_.physics().events(), sim_.pa10_state(), place)) return;
  sim_.set_puck_state(physics::PuckState{place[0], place[1], 0.0, 0.0, 0.0, 0.0});
  sim_.physics().clear_events();  // the referee event stays latched in referee_ until the next episode
  ++stats_.goal_returns;
  spdlog::info("goal return: puck back at ({:.3f}, {:.3f}) m at t = {:.3f} s", place[0], place[1],
               static_cast<double>(sim_.time_ns()) * 1e-9);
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
  if (now % control_period_ns_ == 0) {
    run_goal_return();
    run_operator();
    publish_truth();
  }
  publish_pa10(false);
  if (camera_jobs_) take_exposure(wait_for_frames);
}

void Runner::take_exposure(bool wait) {
  const std::int64_t now = sim_.time_ns();
  if (now < next_exposure_ns_ + camera_.exposure_ns / 2) {
    if (!wait && !unsent_.empty() && camera_jobs_->try_push(unsent_.front())) {
      unsent_.erase(unsent_.begin());
      ++stats_.exposures;
    }
    return;
  }
  CameraJob job;
  job.scene = sim_.camera_scene();
  job.exposure_start_ns = next_exposure_ns_;
  job.due_ns = next_exposure_ns_ + camera_.exposure_ns + camera_.latency_ns;
  next_exposure_ns_ += camera_.period_ns;
  if (wait) {
    if (camera_jobs_->push(job, true)) ++stats_.exposures;
    return;
  }
  // Real time: hand over without waiting for the lock; a busy queue gets it at the next tick.
  unsent_.push_back(job);
  std::size_t sent = 0;
  while (sent < unsent_.size() && camera_jobs_->try_push(unsent_[sent])) ++sent;
  unsent_.erase(unsent_.begin(), unsent_.begin() + static_cast<std::ptrdiff_t>(sent));
  stats_.exposures += sent;
}

void Runner::advance_period() {
  // One control period of the PUBLISHED clock: until the joint state the services see (delayed by
  // the profile's joint_state_latency_s) reaches the next period boundary. Without latency that is
  // ticks_per_period_ ticks; with it the first period runs the latency longer, and the services'
  // command at the boundary then acts that much later in plant time, as on the lab's robot. (A
  // fixed tick count left the boundary's joint state unpublished until the next period: the
  // services waited for it and the loop advanced only on the lock-step timeout.)
  const std::int64_t target = (sim_.joint_state().stamp_ns / control_period_ns_ + 1) * control_period_ns_;
  int ticks = 0;
  while (!stop_ && (sim_.joint_state().stamp_ns < target || ticks == 0) && ticks < 2 * ticks_per_period_ + 1000) {
    pace_to_vision(sim_.time_ns() + tick_ns_);
    step_and_publish(true);
    ++ticks;
  }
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
      const bool applied = apply(in);
      if (in.kind == Input::Kind::kJointVelocity)
        spdlog::debug("lock-step: command stamped {} at t={} ({}), {} queued", in.stamp_ns, sim_.time_ns(),
                      applied ? "advance" : "refused", inputs_.size());
      if (applied && in.kind == Input::Kind::kJointVelocity) {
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
      const auto timeouts = ++stats_.lock_step_timeouts;
      // Where the loop waited in vain: the first 20, then every 100th (a lock-step campaign's
      // timeouts in an episode let the plant run a period on the old command).
      if (timeouts <= 20 || timeouts % 100 == 0)
        spdlog::info("lock-step: no command within {:.0f} ms at t={:.3f} s (last command stamped {:.3f} s); "
                     "advancing a period on the old one ({} timeouts so far)",
                     static_cast<double>(timeout_ns) * 1e-6, static_cast<double>(sim_.time_ns()) * 1e-9,
                     static_cast<double>(last_advance_stamp_ns_) * 1e-9, timeouts);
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

void Runner::Histogram::add(std::int64_t period_ns) {
  const auto bin = static_cast<std::size_t>(std::clamp<std::int64_t>(period_ns / kBinNs, 0, kBins));
  ++bins[bin];
  ++samples;
  max_ns = std::max(max_ns, period_ns);
}

void Runner::Histogram::clear() {
  std::fill(bins.begin(), bins.end(), 0u);
  samples = 0;
  max_ns = 0;
  wake_lag_max_ns = 0;
}

TimingReport Runner::Histogram::report() const {
  TimingReport r;
  r.samples = samples;
  r.max_us = static_cast<double>(max_ns) * 1e-3;
  r.max_wake_lag_us = static_cast<double>(wake_lag_max_ns) * 1e-3;
  const auto quantile = [&](double q) {
    const auto target = std::max<std::uint64_t>(static_cast<std::uint64_t>(std::ceil(q * static_cast<double>(samples))), 1);
    std::uint64_t seen = 0;
    for (std::size_t i = 0; i <= kBins; ++i) {
      seen += bins[i];
      if (seen >= target) return (static_cast<double>(i) + 0.5) * static_cast<double>(kBinNs) * 1e-3;
    }
    return r.max_us;
  };
  if (samples > 0) {
    r.median_us = quantile(0.5);
    r.p99_us = quantile(0.99);
  }
  return r;
}

void Runner::record_period(std::int64_t wake_ns, std::int64_t deadline_ns) {
  const std::int64_t lag = wake_ns - deadline_ns;
  recent_.wake_lag_max_ns = std::max(recent_.wake_lag_max_ns, lag);
  total_.wake_lag_max_ns = std::max(total_.wake_lag_max_ns, lag);
  if (last_wake_ns_ >= 0) {
    recent_.add(wake_ns - last_wake_ns_);
    total_.add(wake_ns - last_wake_ns_);
  }
  last_wake_ns_ = wake_ns;
  if (wake_ns >= next_report_ns_) {
    next_report_ns_ = wake_ns + runtime::kNsPerSecond;
    std::unique_lock<std::mutex> lock(timing_mutex_, std::try_to_lock);
    if (lock.owns_lock()) {
      last_report_ = recent_.report();
      recent_.clear();
    }
  }
}

TimingReport Runner::take_timing() {
  std::lock_guard<std::mutex> lock(timing_mutex_);
  return last_report_;
}

void Runner::run_timed() {
  // Absolute deadlines: tick k of this time base is due at base_wall + k * tick / time_scale.
  std::vector<Input> pending;
  pending.reserve(64);
  // Inputs are taken with try_lock: a DDS thread holding the lock delays them by a tick, never
  // the tick itself.
  const auto drain = [&] {
    {
      std::unique_lock<std::mutex> lock(input_mutex_, std::try_to_lock);
      if (!lock.owns_lock()) return;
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
  // Real time only: a scaled clock faster than the machine would keep a real-time thread busy.
  if (config_.realtime_priority > 0 && config_.mode == ClockMode::kRealTime) {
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
