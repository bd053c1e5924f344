#pragma once
// The emulated Mitsubishi PA10 reset arm with its vacuum gripper, as its hardware driver would
// behave: it accepts pick-and-place commands, takes a configured time for each motion, refuses
// to enter the table while the iiwa is away from its home pose (and aborts if the iiwa leaves
// home while the PA10 is over the table), can fail a pick with a configured probability, and
// reports its state and faults.
//
// The emulator knows nothing of the physics: the caller passes the environment (iiwa at home,
// where the puck is) into every call and applies the returned effects (grab / place the puck).
// Units: metres, seconds; positions in the TABLE frame; stamps int64 ns of the plant's clock.
// command() and update() never throw.

#include <cstdint>
#include <random>
#include <string>

namespace airhockey::config {
class Node;
}

namespace airhockey::pa10 {

struct Pa10Config {
  double move_to_pick_s = 2.5;    ///< from its home, outside the table, to above the puck
  double pick_s = 0.8;            ///< descend, vacuum on, lift
  double transport_s = 1.5;       ///< to above the place position
  double place_s = 0.8;           ///< descend, vacuum off, lift
  double retract_s = 2.5;         ///< back to its home outside the table
  double pick_failure_probability = 0.0;  ///< chance that a pick of a well-placed puck fails
  double pick_tolerance = 0.02;   ///< the puck must be within this of the pick position [m]
  double max_pick_speed = 0.05;   ///< and slower than this [m/s]
  /// Place targets must lie inside |x| <= place_half_length, |y| <= place_half_width [m].
  double place_half_length = 0.9;
  double place_half_width = 0.45;
  std::uint64_t seed = 3;
};

void read_config(config::Node& n, Pa10Config& c);
/// Loads configs/sim/pa10.yaml-style files; throws config::ConfigError.
Pa10Config load_pa10_config(const std::string& path);

enum class Phase { kIdle, kMovingToPick, kPicking, kTransporting, kPlacing, kRetracting, kFault };
const char* to_string(Phase p);

enum class Fault {
  kNone,
  kIiwaNotHome,    ///< a command was refused: the iiwa is not at its home pose
  kIiwaLeftHome,   ///< the iiwa left home while the PA10 was over the table: aborted
  kPickFailed,     ///< vacuum did not hold (random, configured probability)
  kPuckNotFound,   ///< no resting puck within pick_tolerance of the pick position
  kBusy,           ///< a command arrived while a sequence was running
  kInvalidTarget,  ///< place target outside the allowed region, or non-finite
};
const char* to_string(Fault f);

struct Command {
  enum class Type { kPickAndPlace, kAbort, kClearFault };
  Type type = Type::kPickAndPlace;
  std::uint64_t id = 0;           ///< echoed in the state
  double pick_x = 0.0, pick_y = 0.0;    ///< where the puck is expected [m]
  double place_x = 0.0, place_y = 0.0;  ///< where to put it [m]
};

/// What the PA10 sees of the world at a call.
struct Environment {
  bool iiwa_at_home = true;
  double puck_x = 0.0, puck_y = 0.0;  ///< [m]
  double puck_speed = 0.0;            ///< [m/s]
};

/// What the caller must do to the world after an update.
struct Effects {
  bool grab_puck = false;    ///< remove the puck from the table (the gripper holds it)
  bool place_puck = false;   ///< put the puck, at rest, at (place_x, place_y)
  double place_x = 0.0, place_y = 0.0;
};

struct State {
  Phase phase = Phase::kIdle;
  Fault fault = Fault::kNone;          ///< the latest fault (kNone after a success or a clear)
  bool in_table_workspace = false;     ///< the PA10 is over the table (the iiwa must stay home)
  bool holding_puck = false;
  std::uint64_t command_id = 0;        ///< id of the command being (or last) executed
  bool last_succeeded = false;         ///< the last finished sequence placed the puck
  double phase_progress = 0.0;         ///< 0..1 through the current phase
  std::int64_t phase_start_ns = 0;
  std::uint64_t sequences_ok = 0, sequences_failed = 0, commands_refused = 0;
};

enum class CommandResult { kAccepted, kRefused };

class Pa10Emulator {
 public:
  /// Throws std::invalid_argument for negative durations or a probability outside [0, 1].
  explicit Pa10Emulator(const Pa10Config& config = {});

  CommandResult command(const Command& cmd, std::int64_t now_ns, const Environment& env);
  Effects update(std::int64_t now_ns, const Environment& env);
  const State& state() const { return state_; }
  const Pa10Config& config() const { return config_; }

 private:
  void enter(Phase p, std::int64_t now_ns);
  double duration(Phase p) const;

  Pa10Config config_;
  State state_;
  Command active_;
  std::mt19937_64 rng_;
};

}  // namespace airhockey::pa10
