#include "pa10/pa10.hpp"

#include <cmath>
#include <stdexcept>

#include "config/config.hpp"

namespace airhockey::pa10 {

using config::Range;

void read_config(config::Node& n, Pa10Config& c) {
  n.optional("move_to_pick_s", c.move_to_pick_s, Range{0.0, 60.0});
  n.optional("pick_s", c.pick_s, Range{0.0, 60.0});
  n.optional("transport_s", c.transport_s, Range{0.0, 60.0});
  n.optional("place_s", c.place_s, Range{0.0, 60.0});
  n.optional("retract_s", c.retract_s, Range{0.0, 60.0});
  n.optional("pick_failure_probability", c.pick_failure_probability, Range{0.0, 1.0});
  n.optional("pick_tolerance", c.pick_tolerance, Range{0.0, 0.5});
  n.optional("max_pick_speed", c.max_pick_speed, Range{0.0, 10.0});
  n.optional("place_half_length", c.place_half_length, Range{0.0, 0.95});
  n.optional("place_half_width", c.place_half_width, Range{0.0, 0.49});
  std::int64_t seed = static_cast<std::int64_t>(c.seed);
  n.optional("seed", seed, Range{0.0, 9e15});
  c.seed = static_cast<std::uint64_t>(seed);
}

Pa10Config load_pa10_config(const std::string& path) {
  return config::load_config_file<Pa10Config>(path);
}

const char* to_string(Phase p) {
  switch (p) {
    case Phase::kIdle: return "idle";
    case Phase::kMovingToPick: return "moving_to_pick";
    case Phase::kPicking: return "picking";
    case Phase::kTransporting: return "transporting";
    case Phase::kPlacing: return "placing";
    case Phase::kRetracting: return "retracting";
    case Phase::kFault: return "fault";
  }
  return "unknown";
}

const char* to_string(Fault f) {
  switch (f) {
    case Fault::kNone: return "none";
    case Fault::kIiwaNotHome: return "iiwa_not_home";
    case Fault::kIiwaLeftHome: return "iiwa_left_home";
    case Fault::kPickFailed: return "pick_failed";
    case Fault::kPuckNotFound: return "puck_not_found";
    case Fault::kBusy: return "busy";
    case Fault::kInvalidTarget: return "invalid_target";
  }
  return "unknown";
}

Pa10Emulator::Pa10Emulator(const Pa10Config& c) : config_(c), rng_(c.seed) {
  for (double d : {c.move_to_pick_s, c.pick_s, c.transport_s, c.place_s, c.retract_s})
    if (!(d >= 0.0)) throw std::invalid_argument("Pa10Emulator: durations must be >= 0");
  if (!(c.pick_failure_probability >= 0.0 && c.pick_failure_probability <= 1.0))
    throw std::invalid_argument("Pa10Emulator: pick_failure_probability must be in [0, 1]");
}

double Pa10Emulator::duration(Phase p) const {
  switch (p) {
    case Phase::kMovingToPick: return config_.move_to_pick_s;
    case Phase::kPicking: return config_.pick_s;
    case Phase::kTransporting: return config_.transport_s;
    case Phase::kPlacing: return config_.place_s;
    case Phase::kRetracting: return config_.retract_s;
    default: return 0.0;
  }
}

void Pa10Emulator::enter(Phase p, std::int64_t now_ns) {
  state_.phase = p;
  state_.phase_start_ns = now_ns;
  state_.phase_progress = 0.0;
  state_.in_table_workspace = p != Phase::kIdle && p != Phase::kFault;
}

CommandResult Pa10Emulator::command(const Command& cmd, std::int64_t now_ns, const Environment& env) {
  auto refuse = [&](Fault f) {
    state_.fault = f;
    ++state_.commands_refused;
    return CommandResult::kRefused;
  };
  switch (cmd.type) {
    case Command::Type::kClearFault:
      if (state_.phase == Phase::kFault) enter(Phase::kIdle, now_ns);
      state_.fault = Fault::kNone;
      return CommandResult::kAccepted;
    case Command::Type::kAbort:
      if (state_.phase == Phase::kIdle || state_.phase == Phase::kFault) return CommandResult::kAccepted;
      if (state_.phase != Phase::kRetracting) enter(Phase::kRetracting, now_ns);
      state_.last_succeeded = false;
      return CommandResult::kAccepted;
    case Command::Type::kPickAndPlace:
      break;
  }
  if (state_.phase != Phase::kIdle) return refuse(state_.phase == Phase::kFault ? state_.fault : Fault::kBusy);
  const bool finite = std::isfinite(cmd.pick_x) && std::isfinite(cmd.pick_y) &&
                      std::isfinite(cmd.place_x) && std::isfinite(cmd.place_y);
  if (!finite || std::abs(cmd.place_x) > config_.place_half_length ||
      std::abs(cmd.place_y) > config_.place_half_width)
    return refuse(Fault::kInvalidTarget);
  // The interlock: never enter the shared workspace unless the iiwa is home.
  if (!env.iiwa_at_home) return refuse(Fault::kIiwaNotHome);
  active_ = cmd;
  state_.command_id = cmd.id;
  state_.fault = Fault::kNone;
  state_.last_succeeded = false;
  // Already holding a puck (an aborted sequence): go straight to placing it.
  enter(state_.holding_puck ? Phase::kTransporting : Phase::kMovingToPick, now_ns);
  return CommandResult::kAccepted;
}

Effects Pa10Emulator::update(std::int64_t now_ns, const Environment& env) {
  Effects fx;
  if (state_.phase == Phase::kIdle || state_.phase == Phase::kFault) return fx;

  // Interlock while over the table: abort and retract if the iiwa leaves home.
  if (state_.in_table_workspace && !env.iiwa_at_home && state_.phase != Phase::kRetracting) {
    state_.fault = Fault::kIiwaLeftHome;
    state_.last_succeeded = false;
    ++state_.sequences_failed;
    enter(Phase::kRetracting, now_ns);
    return fx;
  }

  const double d = duration(state_.phase);
  const double elapsed = (now_ns - state_.phase_start_ns) * 1e-9;
  state_.phase_progress = d > 0.0 ? std::min(1.0, elapsed / d) : 1.0;
  if (elapsed < d) return fx;

  switch (state_.phase) {
    case Phase::kMovingToPick:
      enter(Phase::kPicking, now_ns);
      break;
    case Phase::kPicking: {
      const double miss = std::hypot(env.puck_x - active_.pick_x, env.puck_y - active_.pick_y);
      std::uniform_real_distribution<double> u(0.0, 1.0);
      if (miss > config_.pick_tolerance || env.puck_speed > config_.max_pick_speed) {
        state_.fault = Fault::kPuckNotFound;
      } else if (u(rng_) < config_.pick_failure_probability) {
        state_.fault = Fault::kPickFailed;
      } else {
        state_.holding_puck = true;
        fx.grab_puck = true;
        enter(Phase::kTransporting, now_ns);
        break;
      }
      ++state_.sequences_failed;
      enter(Phase::kRetracting, now_ns);
      break;
    }
    case Phase::kTransporting:
      enter(Phase::kPlacing, now_ns);
      break;
    case Phase::kPlacing:
      state_.holding_puck = false;
      fx.place_puck = true;
      fx.place_x = active_.place_x;
      fx.place_y = active_.place_y;
      state_.last_succeeded = true;
      ++state_.sequences_ok;
      enter(Phase::kRetracting, now_ns);
      break;
    case Phase::kRetracting:
      enter(state_.fault == Fault::kIiwaLeftHome ? Phase::kFault : Phase::kIdle, now_ns);
      break;
    default:
      break;
  }
  return fx;
}

}  // namespace airhockey::pa10
