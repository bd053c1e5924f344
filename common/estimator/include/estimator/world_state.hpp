#pragma once
// The world state the learner observes, assembled from the puck filter and the joint states at
// the control rate, with every input checked before use.
//
// Clock: the joint states (1 kHz, from the robot or the simulator) are the clock. "Now" is the
// newest accepted joint-state stamp; a world state is due every control period (ticks at integer
// multiples of the period on that clock) and is stamped with the joint state that crossed the
// tick; the puck is predicted from its last detection to that stamp (latency compensation).
// Inputs whose stamps lie more than future_tolerance_s ahead of now are "from the future" and
// rejected (a joint state jumping ahead is accepted after resync_after consistent ones: a
// restarted clock); a joint state stamped more than clock_reset_s before now means the clock owner
// restarted (a simulator reset): the assembler starts over.
//
// Observation: the paper's 33 numbers in the shared layout of observation/observation.hpp (the
// one the in-process hitting task builds). Its previous action is the FILTERED action that went
// into ATACOM: the estimator runs the same observation::ActionFilter over the learner's actions
// as the safety service does (action_filter_ratio must equal the safety service's; the repository
// configs are checked to agree by world_state_test), zeros at the start of an episode.
// The mallet is the universal joint's centre from forward kinematics (iiwa_kinematics), moved from
// the robot base frame to the table frame; its velocity is J(q) qd. Every joint state also hands
// the mallet to the puck filter (its mallet-hit model).

#include <array>
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "estimator/puck_filter.hpp"
#include "iiwa_kinematics/iiwa_kinematics.hpp"
#include "observation/observation.hpp"

namespace airhockey::config {
class Node;
}

namespace airhockey::estimator {

constexpr int kObservationSize = static_cast<int>(observation::kObservationSize);
constexpr int kActionSize = static_cast<int>(observation::kActionSize);
using JointArray = std::array<double, kinematics::kNumJoints>;

// Lock-step frame synchronisation. In lock-step the simulator runs as fast as the services answer,
// and without it the camera pipeline falls behind: frames are dropped on the way and in the vision
// service, and the world state holds an older puck than the lab's camera would give (in a 1200-
// episode real-world campaign 76 % of the frames were never detected and a third of the world
// states were puck_stale). With it, a world state due at tick T waits until a detection (of any
// outcome) stamped at or after T - frame_age_s has arrived: the newest frame the camera had
// delivered by T. frame_age_s = exposure / 2 + camera latency - joint-state latency + camera
// period (the campaign computes it from the simulator's profile). A wait longer than timeout_s
// (wall) publishes anyway and suspends the waiting until the next detection arrives (a camera that
// stopped does not slow the loop down more than once). During an episode the world state of step
// k + 1 also waits for the learner's action on step k (stamped with world state k's
// stamp), so that its previous-action block holds it, as the real-time loop's 20 ms give it:
// in lock-step the plant answers at once and 3.3 % of the transitions of a real-world campaign
// missed the action. A timed-out action wait is counted and publishes; it suspends nothing.
// Real time: off.
struct FrameSyncConfig {
  bool enabled = false;
  double frame_age_s = 0.0205;  ///< the newest frame's stamp may be this much older than the tick [s]
  double timeout_s = 0.05;      ///< the longest wait for it (wall) [s]
};
void read_config(config::Node& n, FrameSyncConfig& c);

struct WorldStateConfig {
  PuckFilterConfig filter;
  FrameSyncConfig frame_sync;
  double control_rate_hz = 50.0;
  double puck_stale_s = 0.05;        ///< no accepted detection for this long: puck_stale
  double joints_stale_s = 0.01;      ///< the joint state used is older than this: joints_stale
  double future_tolerance_s = 0.005; ///< stamps ahead of now by more than this are refused
  double clock_reset_s = 1.0;        ///< a joint state this far in the past restarts the assembler
  int resync_after = 3;              ///< consecutive consistent future joint states re-sync the clock
  double action_filter_ratio = 0.3;  ///< r_u of the safety service's action filter
  double min_detection_confidence = 0.2;  ///< weaker detections are ignored
  double table_margin = 0.1;         ///< detections further outside the rims are refused [m]
  double joint_position_margin = 0.1;    ///< beyond the hard limits [rad]
  double joint_velocity_factor = 1.5;    ///< times the velocity limits
  double max_action = 100.0;         ///< |action_i| above this is refused
};
void read_config(config::Node& n, WorldStateConfig& c);

struct JointInput {
  std::int64_t stamp_ns = 0;
  std::uint64_t seq = 0;
  std::string source;
  JointArray q{}, qd{};
};
struct DetectionInput {
  std::int64_t stamp_ns = 0;
  std::uint64_t seq = 0;
  std::string source;
  bool detected = false;
  double x = 0, y = 0, yaw = 0;
  bool yaw_valid = false;
  double confidence = 0;
};
struct ActionInput {
  std::int64_t stamp_ns = 0;
  std::uint64_t seq = 0;
  std::string source;
  std::uint64_t episode_id = 0;
  std::vector<double> action;
};

enum class InputStatus {
  kAccepted,
  kNotDetected,     ///< a detection message without a puck (counted, not an error)
  kNonFinite,
  kOutOfRange,
  kFromTheFuture,
  kStale,           ///< older than what was already used
  kClockReset,      ///< accepted; the assembler started over
};
const char* to_string(InputStatus s);

struct InputCounters {
  std::uint64_t accepted = 0, not_detected = 0, non_finite = 0, out_of_range = 0, from_future = 0, stale = 0,
                sequence_gaps = 0, clock_resets = 0;
  std::uint64_t rejected() const { return non_finite + out_of_range + from_future + stale; }
};

struct WorldState {
  std::int64_t stamp_ns = 0;
  std::uint64_t episode_id = 0;
  std::uint32_t step = 0;
  PuckEstimate puck;  ///< predicted to stamp_ns
  JointArray q{}, qd{};
  std::array<double, 3> mallet_position{}, mallet_velocity{};  ///< table frame
  observation::Observation observation{};
  bool puck_stale = true, puck_lost = true, joints_stale = true;
};

class WorldStateAssembler {
 public:
  explicit WorldStateAssembler(const WorldStateConfig& config = {});

  const WorldStateConfig& config() const { return config_; }
  InputStatus on_joint_state(const JointInput& in);
  /// Feeds the filter; the filter's verdict (accepted, outlier, ...) in *result when given.
  InputStatus on_detection(const DetectionInput& in, UpdateResult* result = nullptr);
  InputStatus on_action(const ActionInput& in);
  /// A new episode: the previous action to zero, and its first world state is step 1.
  void start_episode(std::uint64_t episode_id);

  /// Newest accepted joint-state stamp (-1 before the first).
  std::int64_t now_ns() const { return now_ns_; }
  /// True when a control tick was crossed since the last assemble(); the world state is then
  /// assembled at now_ns().
  bool due() const;
  /// True when the newest accepted joint state crossed a control tick (due() stays true after it
  /// until assemble(): a world state waiting for its frame sees later joint states of the same
  /// period, which are not a new tick).
  bool joint_state_crossed_tick() const { return crossed_tick_; }
  /// The world state at `stamp_ns` (normally now_ns()); advances the step counter. The joints are
  /// the joint state stamped `stamp_ns` when it was the newest tick's (a world state that waited
  /// for its frame keeps its tick's joints), else the newest joint state.
  WorldState assemble(std::int64_t stamp_ns);
  /// The puck predicted to `stamp_ns`.
  PuckEstimate puck_at(std::int64_t stamp_ns) const { return filter_.predict(stamp_ns); }

  const PuckFilter& filter() const { return filter_; }
  const InputCounters& joint_counters() const { return joint_counters_; }
  const InputCounters& detection_counters() const { return detection_counters_; }
  const InputCounters& action_counters() const { return action_counters_; }
  std::int64_t last_detection_ns() const { return last_detection_ns_; }

  /// Frame synchronisation (FrameSyncConfig): true when a world state at `stamp_ns` may be
  /// published now, i.e. waiting is off or suspended, or a detection message (detected or not)
  /// stamped at or after stamp_ns - frame_age_s has been received.
  bool frames_ready(std::int64_t stamp_ns) const;
  /// The wait for a world state timed out: waiting for frames is suspended until the next
  /// detection (if it was the frame that was missing; a missing action is only counted).
  void frame_wait_timed_out(std::int64_t stamp_ns);
  /// Frame synchronisation: true unless an episode runs and the learner's action on the last
  /// world state of it has not arrived.
  bool action_ready() const;
  /// The episode ended (STOP or ABORT): no action is waited for until the next START.
  void end_episode() { episode_active_ = false; }
  std::uint64_t action_wait_timeouts() const { return action_wait_timeouts_; }
  /// The next tick came while a world state waited (the clock owner did not wait for it: between
  /// episodes the safety service commands the arm on joint states alone): it goes out as it is.
  void frame_wait_overtaken() {
    ++frame_wait_overtaken_;
    if (episode_active_) ++frame_wait_overtaken_in_episode_;
  }
  /// Of them, during an episode (the plant advanced without the learner's action).
  std::uint64_t frame_wait_overtaken_in_episode() const { return frame_wait_overtaken_in_episode_; }
  bool episode_active() const { return episode_active_; }
  std::uint32_t next_step() const { return step_; }
  std::uint64_t frame_waits() const { return frame_waits_; }
  std::uint64_t frame_wait_timeouts() const { return frame_wait_timeouts_; }
  std::uint64_t frame_wait_overtaken_count() const { return frame_wait_overtaken_; }
  /// The newest stamp of any detection message (-1 before the first) [ns].
  std::int64_t newest_frame_ns() const { return newest_frame_ns_; }
  /// Counts a world state that had to wait for its frame.
  void count_frame_wait() { ++frame_waits_; }

 private:
  void count(InputCounters& c, InputStatus s);
  void track_sequence(InputCounters& c, const std::string& source, std::uint64_t seq);
  void restart();

  WorldStateConfig config_;
  kinematics::IiwaKinematics kinematics_;
  kinematics::JointLimits limits_;
  PuckFilter filter_;
  std::int64_t period_ns_;
  std::int64_t now_ns_ = -1;
  std::int64_t next_tick_ns_ = 0;
  bool tick_pending_ = false;
  std::optional<JointInput> joints_;
  std::optional<JointInput> tick_joints_;  ///< the joint state that crossed the newest tick
  bool crossed_tick_ = false;
  int future_joint_count_ = 0;
  std::int64_t future_joint_last_ = 0;
  std::int64_t last_detection_ns_ = -1;
  std::int64_t newest_frame_ns_ = -1;   ///< newest stamp of any detection message (frame sync)
  bool frame_wait_suspended_ = false;
  std::uint64_t frame_waits_ = 0, frame_wait_timeouts_ = 0, frame_wait_overtaken_ = 0, action_wait_timeouts_ = 0,
                frame_wait_overtaken_in_episode_ = 0;
  bool episode_active_ = false;
  std::int64_t awaited_action_ns_ = -1;  ///< the stamp whose action the next world state waits for
  std::int64_t last_action_ns_ = -1;     ///< newest accepted action stamp of the running episode
  observation::ActionFilter action_filter_;
  std::uint64_t episode_id_ = 0;
  std::uint32_t step_ = 0;
  InputCounters joint_counters_, detection_counters_, action_counters_;
  std::map<std::string, std::uint64_t> last_seq_;
};

}  // namespace airhockey::estimator
