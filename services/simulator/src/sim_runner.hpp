#pragma once
// The simulator service's loop, without DDS: one physics thread owns the physics::Simulation,
// feeds it the commands posted from other threads, steps it under the configured clock and hands
// what it produces to an Outputs sink (the DDS adapter publishes it). Camera frames are rendered
// and published by a CameraPublisher on a thread of its own: the physics thread only takes the
// scene snapshot at mid-exposure (a few hundred bytes), so neither the ~1 ms render nor the
// 900 KB write ever delays a physics tick. (The Simulation runs with its own camera off; the
// timing below is the same as physics::Simulation's: exposures every 1/rate from t = 0, the scene
// taken at the first tick at or after mid-exposure, the frame delivered exposure + camera
// latency after the exposure started.)
//
// Clock modes (simulated time is the Simulation's; wall time is CLOCK_MONOTONIC):
//  - real time / scaled: tick k is due at wall t0 + k * 1 ms / time_scale. The loop computes one
//    tick ahead: it sleeps to the absolute deadline of the state it already computed (no drift),
//    publishes it, applies the commands received meanwhile, and computes the next one. Falling
//    more than max_lag behind (a stalled machine) starts a new time base instead of a burst.
//  - lock-step: each joint velocity command received advances exactly one control period
//    (20 ticks, published as 20 joint states 1 ms apart and one ground truth at its end). A
//    command only advances the clock if its stamp is newer than the last one that did (one
//    period per period of the sender; repeats are counted as duplicates). No command within the
//    timeout: advance one period anyway, or hold (config). While waiting, the newest joint state
//    and ground truth are published again every republish period (same stamps, so a late joiner
//    can start the exchange). Frames are never dropped in lock-step (the loop waits for the
//    camera thread when it is behind), so a lock-step run is reproducible. Vision pacing: a tick
//    waits (bounded) until the newest puck detection is at most vision_lag_ns behind it, so the
//    clock never outruns the camera pipeline (a loaded machine; between episodes nothing else
//    gates the clock to the frames).
//
// Published: a joint state every tick; a ground truth every control period (with the latched
// referee event); the PA10 state on every change and every state period; camera frames as the
// Simulation delivers them. Stamps are the Simulation's clock (ns since reset).
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <mutex>
#include <vector>

#include "camera_model/camera_model.hpp"
#include "physics/simulation.hpp"
#include "sim_events.hpp"
#include "sim_service_config.hpp"

namespace airhockey::simulator {

struct GroundTruthSample {
  physics::GroundTruth truth;
  Referee event = Referee::kNone;
  bool puck_on_table = true;
};

struct Pa10Sample {
  std::int64_t stamp_ns = 0;
  pa10::State state;
  std::array<double, 3> gripper{};  ///< emulated gripper position, table frame [m]
};

/// Where the loop's products go (called on the physics thread only).
class Outputs {
 public:
  virtual ~Outputs() = default;
  virtual void joint_state(const physics::JointStateSample& sample) = 0;
  virtual void ground_truth(const GroundTruthSample& sample) = 0;
  virtual void pa10_state(const Pa10Sample& sample) = 0;
};

/// A bounded hand-over queue between two threads. When full, push(wait = false) drops the
/// oldest element (counted); push(wait = true) blocks until there is room or close().
template <typename T>
class BoundedQueue {
 public:
  explicit BoundedQueue(std::size_t depth) : depth_(depth > 0 ? depth : 1) {}
  /// False if the queue is closed.
  bool push(T item, bool wait) {
    std::unique_lock<std::mutex> lock(mutex_);
    if (closed_) return false;
    if (queue_.size() >= depth_) {
      if (wait) {
        cv_.wait(lock, [&] { return closed_ || queue_.size() < depth_; });
        if (closed_) return false;
      } else {
        queue_.pop_front();
        dropped_.fetch_add(1, std::memory_order_relaxed);
      }
    }
    queue_.push_back(std::move(item));
    cv_.notify_all();
    return true;
  }
  /// push(wait = false) that gives up instead of waiting for the lock (a real-time caller never
  /// blocks on a thread of lower priority): false when busy or closed; `item` is kept then.
  bool try_push(T& item) {
    std::unique_lock<std::mutex> lock(mutex_, std::try_to_lock);
    if (!lock.owns_lock() || closed_) return false;
    if (queue_.size() >= depth_) {
      queue_.pop_front();
      dropped_.fetch_add(1, std::memory_order_relaxed);
    }
    queue_.push_back(std::move(item));
    cv_.notify_all();
    return true;
  }
  /// The oldest element; false on timeout, or when closed and empty.
  bool pop(T& out, std::chrono::nanoseconds timeout) {
    std::unique_lock<std::mutex> lock(mutex_);
    if (!cv_.wait_for(lock, timeout, [&] { return closed_ || !queue_.empty(); })) return false;
    if (queue_.empty()) return false;
    out = std::move(queue_.front());
    queue_.pop_front();
    cv_.notify_all();
    return true;
  }
  void close() {
    std::lock_guard<std::mutex> lock(mutex_);
    closed_ = true;
    cv_.notify_all();
  }
  std::uint64_t dropped() const { return dropped_.load(); }

 private:
  std::size_t depth_;
  std::mutex mutex_;
  std::condition_variable cv_;
  std::deque<T> queue_;
  bool closed_ = false;
  std::atomic<std::uint64_t> dropped_{0};
};

/// One exposure to render: the scene at mid-exposure and when the frame is due.
struct CameraJob {
  camera_model::SceneState scene;
  std::int64_t exposure_start_ns = 0;
  std::int64_t due_ns = 0;  ///< exposure end + camera latency (simulated time)
};
using CameraJobQueue = BoundedQueue<CameraJob>;

using CameraTiming = physics::Simulation::CameraTiming;

/// The camera thread: renders every job in order (one camera, one random sequence: lock-step
/// frames are reproducible) and hands each frame to `sink` once the simulated time has reached
/// its due time.
class CameraPublisher {
 public:
  using Sink = std::function<void(camera_model::CameraFrame&)>;
  CameraPublisher(const camera_model::CameraConfig& config, CameraJobQueue& jobs, Sink sink);
  /// Runs until stop is set; sim_time_ns is the simulated time now (the Runner's stats).
  void run(const std::atomic<bool>& stop, const std::atomic<std::int64_t>& sim_time_ns);
  std::uint64_t published() const { return published_.load(); }

 private:
  camera_model::CameraModel camera_;
  CameraJobQueue& jobs_;
  Sink sink_;
  std::deque<std::pair<std::int64_t, camera_model::CameraFrame>> pending_;
  std::vector<camera_model::CameraFrame> spare_;
  std::atomic<std::uint64_t> published_{0};
};

struct RunnerConfig {
  ClockMode mode = ClockMode::kRealTime;
  double time_scale = 1.0;
  std::int64_t lock_step_timeout_ns = 200'000'000;
  TimeoutAction on_timeout = TimeoutAction::kAdvance;
  std::int64_t republish_ns = 250'000'000;  ///< 0: never
  std::int64_t vision_lag_ns = 0;            ///< lock-step vision pacing (ClockConfig); 0: off
  std::int64_t vision_wait_ns = 250'000'000;
  std::int64_t max_lag_ns = 50'000'000;
  int realtime_priority = 0;
  Pa10ServiceConfig pa10;
  OperatorServiceConfig lab_operator;
  GoalReturnConfig goal_return;
};
/// From the service config (validated there).
RunnerConfig make_runner_config(const SimulatorServiceConfig& c);

/// Counters shown in the heartbeat (written by the physics thread, read by anyone).
struct RunnerStats {
  std::atomic<std::uint64_t> ticks{0};
  std::atomic<std::int64_t> sim_time_ns{0};
  std::atomic<std::uint64_t> commands_accepted{0};
  std::atomic<std::uint64_t> rejected_period{0};     ///< period_s is not the control period
  std::atomic<std::uint64_t> rejected_future{0};     ///< stamped after now + one control period
  std::atomic<std::uint64_t> rejected_stale{0};      ///< older than the newest (driver)
  std::atomic<std::uint64_t> rejected_nonfinite{0};
  std::atomic<std::uint64_t> lock_step_duplicates{0};  ///< lock-step: stamp not newer, no advance
  /// lock-step: computed a whole period or more before the state the clock waits at (its period
  /// already ran), dropped so that commands never queue up behind the clock
  std::atomic<std::uint64_t> lock_step_late{0};
  std::atomic<std::uint64_t> lock_step_timeouts{0};    ///< periods advanced without a command
  std::atomic<std::uint64_t> vision_waits{0};          ///< lock-step ticks that waited for a detection
  std::atomic<std::int64_t> vision_wait_ns{0};         ///< wall time spent in those waits
  std::atomic<std::uint64_t> vision_wait_timeouts{0};  ///< waits that ended without it (pacing paused)
  std::atomic<std::uint64_t> pa10_accepted{0}, pa10_refused{0};
  std::atomic<std::uint64_t> episode_starts{0};
  std::atomic<std::uint64_t> operator_placements{0};  ///< pucks the operator put back
  std::atomic<std::uint64_t> goal_returns{0};         ///< scored pucks the table's return put back
  std::atomic<std::uint64_t> exposures{0};            ///< scenes handed to the camera thread
  std::atomic<std::uint64_t> deadline_misses{0};      ///< woke more than one tick late
  std::atomic<std::uint64_t> resyncs{0};              ///< new time base after a stall
  std::uint64_t rejected() const {
    return rejected_period + rejected_future + rejected_stale + rejected_nonfinite;
  }
};

/// Spacing of consecutive joint-state publications in wall time (real time / scaled).
struct TimingReport {
  std::uint64_t samples = 0;
  double median_us = 0.0, p99_us = 0.0, max_us = 0.0;
  double max_wake_lag_us = 0.0;  ///< latest wake-up after a deadline
};

class Runner {
 public:
  /// `camera_jobs` may be null (camera off); the Simulation's own camera should be off. The
  /// Simulation must outlive the Runner and is used only by the thread that calls run() /
  /// lock_step_cycle().
  Runner(physics::Simulation& sim, const RunnerConfig& config, Outputs& outputs,
         CameraJobQueue* camera_jobs = nullptr, const CameraTiming& camera = {});

  // Inputs, from any thread (DDS callbacks). Checked and applied on the physics thread.
  void post_joint_velocity(const physics::JointArray& qd, std::int64_t stamp_ns, double period_s);
  void post_pa10(const pa10::Command& command);
  void post_episode_start(std::uint64_t episode_id);
  /// The reset sequencer's status: it waits (or no longer waits) for the operator (SimOperator).
  void post_operator_request(bool waiting);
  /// A puck detection of this camera's frame stamped frame_stamp_ns (simulated time): lock-step
  /// vision pacing (RunnerConfig::vision_lag_ns).
  void post_detection(std::int64_t frame_stamp_ns);
  /// Makes run() return (from any thread).
  void stop();

  /// The physics thread: publishes the initial state, then runs the configured mode until stop().
  void run();

  // Building blocks of run(), for tests (physics thread only).
  void publish_initial();
  /// Lock-step: waits up to timeout_ns (wall) for a command; true if one control period was
  /// advanced (by a command, or by the timeout with on_timeout = advance).
  bool lock_step_cycle(std::int64_t timeout_ns);

  const RunnerStats& stats() const { return stats_; }
  /// Period statistics of the latest second (wall) of the real-time loop (any thread).
  TimingReport take_timing();
  /// Period statistics since the start; call after run() returned.
  TimingReport total_timing() const { return total_.report(); }
  std::int64_t control_period_ns() const { return control_period_ns_; }

 private:
  struct Input {
    enum class Kind { kJointVelocity, kPa10, kEpisodeStart, kOperator } kind;
    physics::JointArray qd{};
    std::int64_t stamp_ns = 0;
    double period_s = 0.0;
    pa10::Command pa10{};
    std::uint64_t episode_id = 0;
    bool waiting = false;
  };
  void push_input(const Input& in);
  /// Applies one input; true if it is a joint velocity command that was accepted.
  bool apply(const Input& in);
  void run_timed();
  void advance_period();
  void step_and_publish(bool wait_for_frames);
  void publish_tick(bool wait_for_frames);
  void publish_truth();
  void publish_pa10(bool force);
  /// The operator puts the puck back when due (control-period boundaries).
  void run_operator();
  /// The table's goal return puts a scored puck back when due (control-period boundaries).
  void run_goal_return();
  void take_exposure(bool wait);
  /// Lock-step vision pacing: waits until the newest detection is at most vision_lag_ns older
  /// than tick_ns (bounded; paused after a wait in vain until the next detection).
  void pace_to_vision(std::int64_t tick_ns);
  void record_period(std::int64_t wake_ns, std::int64_t deadline_ns);

  physics::Simulation& sim_;
  RunnerConfig config_;
  Outputs& outputs_;
  CameraJobQueue* camera_jobs_;
  CameraTiming camera_;
  std::int64_t next_exposure_ns_ = 0;
  std::int64_t tick_ns_ = 1'000'000;
  std::int64_t control_period_ns_ = 20'000'000;
  int ticks_per_period_ = 20;

  std::mutex input_mutex_;
  std::condition_variable input_cv_;
  std::deque<Input> inputs_;
  std::atomic<bool> stop_{false};

  RefereeTracker referee_;
  GripperTrack gripper_;
  SimOperator operator_;
  GoalReturn goal_return_;
  pa10::State last_pa10_;
  std::int64_t next_pa10_ns_ = 0;
  std::int64_t pa10_period_ns_ = 50'000'000;
  std::int64_t last_advance_stamp_ns_ = -1;
  RunnerStats stats_;

  // Vision pacing: the newest detection's frame stamp and the detections heard (DDS thread, under
  // vision_mutex_); pacing is paused while no detection came since the last wait in vain.
  std::mutex vision_mutex_;
  std::condition_variable vision_cv_;
  std::int64_t newest_detection_ns_ = -1;
  std::uint64_t detections_ = 0;
  std::uint64_t paused_at_detections_ = 0;

  // Timing: period histograms in 1 us bins up to 20 ms, owned by the physics thread; it hands a
  // report of the latest second over under timing_mutex_ with try_lock (it never waits on it).
  static constexpr std::size_t kBins = 20000;
  static constexpr std::int64_t kBinNs = 1'000;
  std::mutex timing_mutex_;
  struct Histogram {
    std::vector<std::uint32_t> bins = std::vector<std::uint32_t>(kBins + 1, 0);
    std::uint64_t samples = 0;
    std::int64_t max_ns = 0, wake_lag_max_ns = 0;
    void add(std::int64_t period_ns);
    void clear();
    TimingReport report() const;
  };
  Histogram recent_, total_;
  TimingReport last_report_;
  std::int64_t next_report_ns_ = 0;
  std::vector<CameraJob> unsent_;  // real time: jobs whose hand-over found the queue busy
  std::int64_t last_wake_ns_ = -1;
};

}  // namespace airhockey::simulator
