#pragma once
// The simulator service's own configuration (configs/sim/service.yaml): which profile, which
// clock mode, camera on/off, the initial puck position, and the few numbers the DDS shell needs.
// The physics, driver, camera and PA10 files it points to are the libraries' own
// (configs/sim/<profile>.yaml, driver.yaml, camera.yaml, pa10.yaml).
//
// Units: seconds, metres; positions in the TABLE frame (origin at the table centre, x towards
// the opponent, z up, surface z = 0).
#include <array>
#include <optional>
#include <string>

#include "health/stream_watchdog.hpp"
#include "physics/simulation.hpp"

namespace airhockey::config {
class Node;
}

namespace airhockey::simulator {

/// How simulated time relates to wall time.
enum class ClockMode {
  kRealTime,  ///< one simulated second per wall second
  kScaled,    ///< time_scale simulated seconds per wall second (2.0: twice as fast)
  kLockStep,  ///< one control period (20 ticks) per joint velocity command received
};
const char* to_string(ClockMode mode);
/// "real_time" | "scaled" | "lock_step"; throws std::invalid_argument otherwise.
ClockMode parse_clock_mode(const std::string& text);

/// What lock-step does when no command comes within the timeout.
enum class TimeoutAction {
  kAdvance,  ///< advance one control period anyway (the driver safe-stops without commands)
  kHold,     ///< keep waiting: the clock only moves with commands
};

struct ClockConfig {
  std::string mode = "real_time";      ///< real_time | scaled | lock_step
  double time_scale = 1.0;             ///< scaled: simulated s per wall s; must be 1 for real_time
  /// lock_step: wall time to wait for a command before on_timeout applies [s].
  double lock_step_timeout_s = 0.2;
  std::string lock_step_on_timeout = "advance";  ///< advance | hold
  /// lock_step: while waiting, the newest joint state and ground truth are published again
  /// this often (same stamps), so that a late joiner can start the exchange [s]; 0: never.
  double lock_step_republish_s = 0.25;
  /// lock_step: the clock never runs further ahead of the vision than this: before a tick, the
  /// newest puck detection (its frame's exposure stamp) must be at most this old at the tick's
  /// time, or the loop waits for it (lock_step_vision_wait_s at most) [s]; 0: off. Keep it below
  /// the estimator's coast_after_s (0.05): a clock that outruns the camera pipeline (a loaded
  /// machine, between episodes where no frame synchronisation gates the clock) leaves the puck
  /// track coasting, and the reset sequencer never sees the puck at rest. Pacing starts with the
  /// first detection heard (no vision: no pacing).
  double lock_step_vision_lag_s = 0.045;
  /// lock_step: the longest wait (wall) for a detection before a tick; after one, pacing pauses
  /// until the next detection arrives (a vision that stopped or restarts) [s].
  double lock_step_vision_wait_s = 0.25;
  /// real_time / scaled: when the loop falls further behind its deadlines than this (a stalled
  /// machine) it starts a new time base instead of running a burst to catch up [s].
  double max_lag_s = 0.05;
  /// SCHED_FIFO priority of the physics thread in the real_time clock (1..99); 0: normal
  /// scheduling (always so for scaled and lock_step). Needs CAP_SYS_NICE; without it a warning
  /// is logged and the thread runs normally.
  int realtime_priority = 0;
};

struct CameraServiceConfig {
  bool enabled = true;               ///< false: no frames are rendered or published
  std::string camera_id = "sim_camera";  ///< key of the published frames
  /// Frames waiting for the publisher thread. Real time: the oldest is dropped when full
  /// (physics never waits); lock-step: the physics thread waits (every frame is published).
  int queue_depth = 2;
};

struct Pa10ServiceConfig {
  double state_period_s = 0.05;  ///< state published this often (simulated time) and on every change
  /// Where the emulated gripper waits, outside the table (table frame) [m].
  std::array<double, 3> home_position{0.0, 0.9, 0.45};
  double transit_height = 0.15;  ///< gripper height while moving above the table [m]
  double grip_height = 0.01;     ///< gripper height at the puck (its top face) [m]
};

/// The lab's operator, for a puck the PA10 cannot reach: when the reset sequencer's status says
/// it waits for the operator, the operator puts the puck at rest at `place`, delay_s of simulated
/// time later (and again every delay_s while it keeps waiting), with the PA10 idle outside the
/// table. (A real operator answers the same status on hardware.)
struct OperatorServiceConfig {
  bool enabled = true;
  double delay_s = 3.0;                       ///< [s] simulated time
  std::array<double, 2> place{-0.5, 0.0};     ///< table frame [m]
};

/// The table's goal return: a puck scored into a goal drops through it, and the table's return
/// chute delivers it back onto the surface, at rest, delay_s of simulated time after the goal, at
/// `place_away` (the opponent's goal, +x) or `place_home` (the robot's own goal, -x), with the PA10
/// outside the table. The reset sequencer then picks it as any other puck: a scored puck needs no
/// person. Off by `enabled: false` (a table without a return: the operator is called).
struct GoalReturnConfig {
  bool enabled = true;
  double delay_s = 2.0;                         ///< [s] simulated time after the goal
  std::array<double, 2> place_away{0.75, -0.25};  ///< table frame [m]
  std::array<double, 2> place_home{-0.5, -0.25};  ///< table frame [m]
};

struct SimulatorServiceConfig {
  std::optional<int> domain_id;
  std::string profile = "nominal";   ///< nominal | real_world | large_gap: <config_dir>/<profile>.yaml
  /// Folder with the profile, driver.yaml, camera.yaml and pa10.yaml; relative to the folder
  /// of this config file. Empty: the source tree's configs/sim.
  std::string config_dir;
  /// The constraints file whose `striker` block places the model's universal joint (the file the
  /// safety service uses); relative to the folder of this config file. Empty: the source tree's
  /// configs/atacom/airhockey_constraints.yaml.
  std::string constraints_file;
  ClockConfig clock;
  CameraServiceConfig camera;
  Pa10ServiceConfig pa10;
  OperatorServiceConfig lab_operator;  ///< key "operator"
  GoalReturnConfig goal_return;
  std::array<double, 2> initial_puck{-0.5, 0.0};  ///< puck at rest here at start (table frame) [m]
  double report_period_s = 10.0;     ///< timing statistics logged this often (wall time)
  /// The joint velocity command stream's watchdog (dds/stream_watch.hpp): no command for
  /// stall_after_s while the commands' writer says it wrote more -> the reader is re-created,
  /// the stall counted and the heartbeat DEGRADED while it lasts. Key "command_watchdog".
  health::StreamWatchdogConfig command_watchdog;

  std::string file_dir;  ///< folder of the loaded file (set by read_config, not a key)
};

void read_config(config::Node& n, ClockConfig& c);
void read_config(config::Node& n, CameraServiceConfig& c);
void read_config(config::Node& n, Pa10ServiceConfig& c);
void read_config(config::Node& n, OperatorServiceConfig& c);
void read_config(config::Node& n, GoalReturnConfig& c);
void read_config(config::Node& n, SimulatorServiceConfig& c);

/// The folder of the simulation files, config_dir resolved.
std::string resolve_config_dir(const SimulatorServiceConfig& c);
/// The constraints file, constraints_file resolved.
std::string resolve_constraints_file(const SimulatorServiceConfig& c);
/// Loads the four library files for c.profile and the striker of the constraints file, with the Simulation's own camera off (the
/// service renders frames on a thread of its own; camera.enabled says whether it does). Throws
/// config::ConfigError (file and key) or std::invalid_argument.
physics::SimulationConfig load_simulation_config(const SimulatorServiceConfig& c);

}  // namespace airhockey::simulator
