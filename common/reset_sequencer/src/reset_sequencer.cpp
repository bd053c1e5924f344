#include "reset_sequencer/reset_sequencer.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>

#include "config/config.hpp"

namespace airhockey::reset_sequencer {

using config::OneOf;
using config::Range;

void read_config(config::Node& n, ResetConfig& c) {
  n.optional("homing_timeout_s", c.homing_timeout_s, Range{0.1, 3600.0});
  n.optional("puck_rest_timeout_s", c.puck_rest_timeout_s, Range{0.1, 3600.0});
  n.optional("pick_timeout_s", c.pick_timeout_s, Range{0.1, 600.0});
  n.optional("place_timeout_s", c.place_timeout_s, Range{0.1, 600.0});
  n.optional("retract_timeout_s", c.retract_timeout_s, Range{0.1, 600.0});
  n.optional("verify_timeout_s", c.verify_timeout_s, Range{0.1, 600.0});
  n.optional("command_ack_timeout_s", c.command_ack_timeout_s, Range{0.01, 60.0});
  std::int64_t attempts = c.max_attempts;
  n.optional("max_attempts", attempts, Range{1, 100});
  c.max_attempts = static_cast<int>(attempts);
  n.optional("rest_speed_m_s", c.rest_speed_m_s, Range{1e-4, 1.0});
  n.optional("rest_hold_s", c.rest_hold_s, Range{0.0, 60.0});
  n.optional("verify_speed_m_s", c.verify_speed_m_s, Range{0.0, 1.0});
  n.optional("puck_stale_s", c.puck_stale_s, Range{0.001, 60.0});
  n.optional("state_stale_s", c.state_stale_s, Range{0.001, 60.0});
  n.optional("reach_half_length", c.reach_half_length, Range{0.0, 1.0});
  n.optional("reach_half_width", c.reach_half_width, Range{0.0, 0.6});
  n.optional("skip_if_in_place", c.skip_if_in_place);
  n.optional("operator_mode", c.operator_mode, OneOf{{"simulator", "manual"}});
  n.optional("unreachable_confirm_s", c.unreachable_confirm_s, Range{0.0, 60.0});
  n.optional("operator_timeout_s", c.operator_timeout_s, Range{0.0, 86400.0});
}

void validate(const ResetConfig& c) {
  for (double t : {c.homing_timeout_s, c.puck_rest_timeout_s, c.pick_timeout_s, c.place_timeout_s,
                   c.retract_timeout_s, c.verify_timeout_s, c.command_ack_timeout_s, c.puck_stale_s, c.state_stale_s})
    if (!(t > 0.0) || !std::isfinite(t)) throw std::invalid_argument("reset sequencer: timeouts must be > 0");
  if (c.max_attempts < 1) throw std::invalid_argument("reset sequencer: max_attempts must be >= 1");
  if (!(c.rest_speed_m_s > 0.0) || !(c.rest_hold_s >= 0.0) || !(c.unreachable_confirm_s >= 0.0) ||
      !(c.operator_timeout_s >= 0.0))
    throw std::invalid_argument("reset sequencer: rest_speed_m_s > 0, rest_hold_s, unreachable_confirm_s, "
                                "operator_timeout_s >= 0");
  if (!(c.reach_half_length > 0.0) || !(c.reach_half_width > 0.0))
    throw std::invalid_argument("reset sequencer: the reach region must not be empty");
  if (c.operator_mode != "simulator" && c.operator_mode != "manual")
    throw std::invalid_argument("reset sequencer: operator_mode is simulator or manual");
}

const char* to_string(Phase p) {
  switch (p) {
    case Phase::idle: return "idle";
    case Phase::homing_robot: return "homing_robot";
    case Phase::waiting_puck_rest: return "waiting_puck_rest";
    case Phase::picking: return "picking";
    case Phase::placing: return "placing";
    case Phase::retracting: return "retracting";
    case Phase::verifying: return "verifying";
    case Phase::done: return "done";
    case Phase::fault: return "fault";
  }
  return "unknown";
}

const char* to_string(FaultKind f) {
  switch (f) {
    case FaultKind::none: return "none";
    case FaultKind::invalid_request: return "invalid_request";
    case FaultKind::homing_timeout: return "homing_timeout";
    case FaultKind::puck_rest_timeout: return "puck_rest_timeout";
    case FaultKind::operator_timeout: return "operator_timeout";
    case FaultKind::pa10_refused: return "pa10_refused";
    case FaultKind::pick_timeout: return "pick_timeout";
    case FaultKind::pick_failed: return "pick_failed";
    case FaultKind::place_timeout: return "place_timeout";
    case FaultKind::dropped_puck: return "dropped_puck";
    case FaultKind::retract_timeout: return "retract_timeout";
    case FaultKind::verify_timeout: return "verify_timeout";
    case FaultKind::puck_slid: return "puck_slid";
    case FaultKind::interlock_lost: return "interlock_lost";
    case FaultKind::pa10_fault: return "pa10_fault";
    case FaultKind::pa10_stale: return "pa10_stale";
    case FaultKind::external: return "external";
  }
  return "unknown";
}

namespace {

std::int64_t to_ns(double s) { return static_cast<std::int64_t>(std::llround(s * 1e9)); }

/// "(x, y) m"
std::string xy(double x, double y) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "(%.3f, %.3f) m", x, y);
  return buf;
}

/// "12.3 mm"
std::string mm(double m) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.1f mm", m * 1e3);
  return buf;
}

std::string seconds(double s) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.1f s", s);
  return buf;
}

}  // namespace

ResetSequencer::ResetSequencer(const ResetConfig& config, std::uint64_t first_command_id)
    : config_(config), next_command_id_(first_command_id == 0 ? 1 : first_command_id) {
  validate(config_);
}

void ResetSequencer::request(const Request& r) { pending_request_ = r; }
void ResetSequencer::operator_command() { pending_operator_ = true; }
void ResetSequencer::latch_fault(const std::string& reason) { pending_external_ = reason; }

bool ResetSequencer::active() const {
  switch (status_.phase) {
    case Phase::homing_robot:
    case Phase::waiting_puck_rest:
    case Phase::picking:
    case Phase::placing:
    case Phase::retracting:
    case Phase::verifying:
      return true;
    case Phase::idle:
    case Phase::done:
    case Phase::fault:
      return false;
  }
  return false;
}

bool ResetSequencer::homed_ok(const Observations& obs) const {
  return obs.safety.valid && obs.safety.homed_and_holding &&
         now_ - obs.safety.stamp_ns <= to_ns(config_.state_stale_s);
}

bool ResetSequencer::pa10_ready(const Observations& obs) const {
  return obs.pa10.valid && now_ - obs.pa10.stamp_ns <= to_ns(config_.state_stale_s) &&
         obs.pa10.phase == Pa10Phase::idle && !obs.pa10.in_shared_workspace;
}

bool ResetSequencer::puck_fresh(const Observations& obs) const {
  return obs.puck.valid && obs.puck.tracking && now_ - obs.puck.stamp_ns <= to_ns(config_.puck_stale_s) &&
         std::isfinite(obs.puck.x) && std::isfinite(obs.puck.y) && std::isfinite(obs.puck.vx) &&
         std::isfinite(obs.puck.vy);
}

bool ResetSequencer::reachable(double x, double y) const {
  return std::isfinite(x) && std::isfinite(y) && std::abs(x) <= config_.reach_half_length &&
         std::abs(y) <= config_.reach_half_width;
}

void ResetSequencer::enter(Phase p) {
  status_.phase = p;
  phase_start_ns_ = now_;
  rest_since_ns_ = -1;
  unreachable_since_ns_ = -1;
}

void ResetSequencer::fault(FaultKind kind, const std::string& reason, Output& out) {
  if (status_.phase == Phase::fault) return;
  request_in_fault_ = active() && kind != FaultKind::invalid_request;
  enter(Phase::fault);
  status_.fault = kind;
  status_.fault_reason = (std::string(to_string(kind)) + ": " + reason).substr(0, 250);
  status_.waiting_for_operator = false;
  status_.operator_reason.clear();
  ++status_.counters.faults;
  retry_after_retract_ = false;
  out.status_changed = true;
}

void ResetSequencer::set_operator(bool waiting, const std::string& reason, Output& out) {
  if (status_.waiting_for_operator == waiting && status_.operator_reason == reason) return;
  status_.waiting_for_operator = waiting;
  status_.operator_reason = waiting ? reason.substr(0, 250) : std::string();
  out.status_changed = true;
}

Pa10Order ResetSequencer::next_command(Pa10CommandKind kind) {
  Pa10Order o;
  o.kind = kind;
  o.command_id = next_command_id_++;
  return o;
}

bool ResetSequencer::at_rest(const Observations& obs, double speed_m_s) {
  const auto& p = obs.puck;
  if (!puck_fresh(obs) || std::hypot(p.vx, p.vy) >= speed_m_s || p.stamp_ns < phase_start_ns_) {
    rest_since_ns_ = -1;
    return false;
  }
  if (rest_since_ns_ < 0) rest_since_ns_ = p.stamp_ns;
  return p.stamp_ns - rest_since_ns_ >= to_ns(config_.rest_hold_s);
}

Output ResetSequencer::update(std::int64_t now_ns, const Observations& obs) {
  Output out;
  now_ = std::max(now_, now_ns);

  if (pending_external_) {
    fault(FaultKind::external, *pending_external_, out);
    pending_external_.reset();
  }
  if (pending_operator_) {
    pending_operator_ = false;
    if (status_.phase == Phase::fault) {
      // Cleared: the PA10's own fault too; the interrupted request starts again.
      status_.fault = FaultKind::none;
      status_.fault_reason.clear();
      if (obs.pa10.valid && obs.pa10.phase == Pa10Phase::fault) {
        out.command = next_command(Pa10CommandKind::clear_fault);
        clear_sent_ns_ = now_;
      }
      if (request_in_fault_) {
        status_.attempts = 0;
        enter(Phase::homing_robot);
      } else {
        enter(Phase::idle);
      }
      request_in_fault_ = false;
      out.status_changed = true;
    } else if (status_.waiting_for_operator) {
      operator_confirmed_ = true;
    }
  }
  bool accepted = false;  // a request accepted now shows HOMING_ROBOT until the next update
  if (pending_request_) {
    const Request r = *pending_request_;
    pending_request_.reset();
    if ((have_request_ && r.request_id == active_.request_id) || active() || status_.phase == Phase::fault) {
      ++status_.counters.requests_ignored;
    } else {
      active_ = r;
      have_request_ = true;
      ++status_.counters.requests;
      status_.request_id = r.request_id;
      status_.episode_id = r.episode_id;
      status_.attempts = 0;
      status_.fault = FaultKind::none;
      status_.fault_reason.clear();
      enter(Phase::homing_robot);
      out.status_changed = true;
      accepted = true;
      if (!reachable(r.x, r.y) || !std::isfinite(r.tolerance) || !(r.tolerance > 0.0)) {
        enter(Phase::idle);  // not a request that can be restarted after a clear
        fault(FaultKind::invalid_request,
              "target " + xy(r.x, r.y) + " outside the PA10's reach, or tolerance <= 0", out);
      }
    }
  }

  if (puck_fresh(obs)) {
    status_.puck_x = obs.puck.x;
    status_.puck_y = obs.puck.y;
  }

  // The interlock: homed-and-holding lost while the PA10 is in the shared workspace.
  const bool in_workspace = obs.pa10.valid && obs.pa10.in_shared_workspace;
  if (obs.pa10.valid && !obs.pa10.in_shared_workspace) retract_sent_ = false;
  bool interlock_broken = false;
  if (in_workspace && !homed_ok(obs)) {
    interlock_broken = true;
    if (active())
      fault(FaultKind::interlock_lost,
            obs.safety.valid && obs.safety.homed_and_holding
                ? "the safety state went stale while the PA10 was in the shared workspace"
                : "the iiwa is no longer homed and holding while the PA10 is in the shared workspace",
            out);
  }

  if (active() && !accepted) step_phase(obs, out);

  // A PA10 in the shared workspace during a fault, or with the interlock broken: out (once).
  if ((status_.phase == Phase::fault || interlock_broken) && in_workspace &&
      obs.pa10.phase != Pa10Phase::retracting && !retract_sent_ && !out.command) {
    out.command = next_command(Pa10CommandKind::retract);
    retract_sent_ = true;
    if (interlock_broken) ++status_.counters.interlock_aborts;
  }
  return out;
}

void ResetSequencer::step_phase(const Observations& obs, Output& out) {
  const auto& p = obs.pa10;
  const double t = static_cast<double>(now_ - phase_start_ns_) * 1e-9;
  const bool pa10_fresh = p.valid && now_ - p.stamp_ns <= to_ns(config_.state_stale_s);

  // A PA10 in its own fault: ours too, unless we just sent it CLEAR_FAULT.
  if (p.valid && p.phase == Pa10Phase::fault &&
      (clear_sent_ns_ < 0 || now_ - clear_sent_ns_ > to_ns(config_.command_ack_timeout_s))) {
    fault(FaultKind::pa10_fault, p.fault_reason.empty() ? "the PA10 is in fault" : "the PA10 is in fault: " + p.fault_reason,
          out);
    return;
  }
  if (!pa10_fresh && status_.phase != Phase::homing_robot) {
    fault(FaultKind::pa10_stale, "no PA10 state for " + seconds(config_.state_stale_s), out);
    return;
  }

  switch (status_.phase) {
    case Phase::homing_robot: {
      const bool homed = homed_ok(obs), ready = pa10_ready(obs);
      if (homed && ready) {
        enter(Phase::waiting_puck_rest);
        out.status_changed = true;
      } else if (t > config_.homing_timeout_s) {
        fault(FaultKind::homing_timeout,
              std::string(!homed ? "the safety service did not report the iiwa homed and holding"
                                 : "the PA10 is not idle outside the shared workspace") +
                  " within " + seconds(config_.homing_timeout_s),
              out);
      }
      break;
    }

    case Phase::waiting_puck_rest: {
      // The PA10 still holds the puck (a sequence interrupted: this service restarted, or the
      // PA10 sent back holding it): place it, straight from the gripper.
      if (obs.pa10.valid && obs.pa10.holding_puck) {
        if (!homed_ok(obs) || !pa10_ready(obs)) {
          if (!homed_ok(obs)) ++status_.counters.interlock_waits;
          enter(Phase::homing_robot);
          out.status_changed = true;
        } else if (status_.attempts >= static_cast<std::uint32_t>(config_.max_attempts)) {
          fault(FaultKind::pick_failed, "no attempts left", out);
        } else {
          Pa10Order o = next_command(Pa10CommandKind::pick_and_place);
          o.pick_x = o.place_x = active_.x;
          o.pick_y = o.place_y = active_.y;
          out.command = o;
          command_id_ = o.command_id;
          command_ns_ = now_;
          acked_ = false;
          saw_holding_ = false;
          ++status_.attempts;
          enter(Phase::picking);
          out.status_changed = true;
        }
        break;
      }
      const bool seen = puck_fresh(obs);
      const bool reach = seen && reachable(obs.puck.x, obs.puck.y);
      if (!reach) {
        rest_since_ns_ = -1;
        if (unreachable_since_ns_ < 0) unreachable_since_ns_ = now_;
        if (!status_.waiting_for_operator && now_ - unreachable_since_ns_ >= to_ns(config_.unreachable_confirm_s)) {
          set_operator(true,
                       seen ? "puck at " + xy(obs.puck.x, obs.puck.y) + ", outside the PA10's reach"
                            : "puck not seen by the vision (off the table or in a goal)",
                       out);
          operator_since_ns_ = now_;
          operator_confirmed_ = false;
          ++status_.counters.operator_calls;
        }
      } else {
        unreachable_since_ns_ = -1;
      }
      if (status_.waiting_for_operator) {
        const bool release = config_.operator_mode == "manual" ? operator_confirmed_ : reach;
        if (release) {
          set_operator(false, "", out);
          operator_confirmed_ = false;
          phase_start_ns_ = now_;  // the rest timeout starts again
          unreachable_since_ns_ = reach ? -1 : now_;
        } else if (config_.operator_mode == "simulator" && config_.operator_timeout_s > 0.0 &&
                   now_ - operator_since_ns_ > to_ns(config_.operator_timeout_s)) {
          fault(FaultKind::operator_timeout, "the puck was not put back within " + seconds(config_.operator_timeout_s),
                out);
        }
        break;
      }
      if (reach && at_rest(obs, config_.rest_speed_m_s)) {
        const double d = std::hypot(obs.puck.x - active_.x, obs.puck.y - active_.y);
        if (config_.skip_if_in_place && d <= active_.tolerance) {
          enter(Phase::verifying);
          out.status_changed = true;
        } else if (!homed_ok(obs) || !pa10_ready(obs)) {
          // The interlock: no command into the shared workspace. Back to waiting for it.
          if (!homed_ok(obs)) ++status_.counters.interlock_waits;
          enter(Phase::homing_robot);
          out.status_changed = true;
        } else if (status_.attempts >= static_cast<std::uint32_t>(config_.max_attempts)) {
          fault(FaultKind::pick_failed, "no attempts left", out);
        } else {
          Pa10Order o = next_command(Pa10CommandKind::pick_and_place);
          o.pick_x = obs.puck.x;
          o.pick_y = obs.puck.y;
          o.place_x = active_.x;
          o.place_y = active_.y;
          out.command = o;
          command_id_ = o.command_id;
          command_ns_ = now_;
          acked_ = false;
          saw_holding_ = false;
          ++status_.attempts;
          enter(Phase::picking);
          out.status_changed = true;
        }
      } else if (reach && t > config_.puck_rest_timeout_s) {
        fault(FaultKind::puck_rest_timeout, "the puck did not come to rest within " + seconds(config_.puck_rest_timeout_s),
              out);
      }
      break;
    }

    case Phase::picking:
      if (!acked_) {
        if (p.command_id == command_id_) {
          acked_ = true;
        } else if (now_ - command_ns_ > to_ns(config_.command_ack_timeout_s)) {
          fault(FaultKind::pa10_refused,
                "the PA10 did not take command " + std::to_string(command_id_) +
                    (p.fault_reason.empty() ? std::string() : " (" + p.fault_reason + ")"),
                out);
          break;
        }
      }
      if (acked_) {
        if (p.holding_puck) {
          saw_holding_ = true;
          enter(Phase::placing);
          out.status_changed = true;
          break;
        }
        if (p.phase == Pa10Phase::retracting || p.phase == Pa10Phase::idle) {
          // The pick failed: the PA10 goes home without the puck.
          retry_after_retract_ = true;
          retry_reason_ = p.fault_reason.empty() ? "pick failed" : p.fault_reason;
          enter(Phase::retracting);
          out.status_changed = true;
          break;
        }
      }
      if (t > config_.pick_timeout_s)
        fault(FaultKind::pick_timeout, "the PA10 did not hold the puck within " + seconds(config_.pick_timeout_s), out);
      break;

    case Phase::placing:
      if (p.command_id == command_id_ && !p.holding_puck &&
          (p.phase == Pa10Phase::retracting || p.phase == Pa10Phase::idle)) {
        retry_after_retract_ = false;
        enter(Phase::retracting);
        out.status_changed = true;
      } else if (p.holding_puck && (p.phase == Pa10Phase::retracting || p.phase == Pa10Phase::idle)) {
        fault(FaultKind::dropped_puck, "the PA10 went back still holding the puck (aborted)", out);
      } else if (t > config_.place_timeout_s) {
        fault(FaultKind::place_timeout, "the PA10 did not place the puck within " + seconds(config_.place_timeout_s),
              out);
      }
      break;

    case Phase::retracting:
      if (p.phase == Pa10Phase::idle && !p.in_shared_workspace) {
        if (retry_after_retract_) {
          retry_after_retract_ = false;
          if (status_.attempts < static_cast<std::uint32_t>(config_.max_attempts)) {
            ++status_.counters.retries;
            enter(Phase::waiting_puck_rest);
            out.status_changed = true;
          } else {
            fault(FaultKind::pick_failed,
                  "the pick failed " + std::to_string(status_.attempts) + " times (" + retry_reason_ + ")", out);
          }
        } else {
          enter(Phase::verifying);
          out.status_changed = true;
        }
      } else if (t > config_.retract_timeout_s) {
        fault(FaultKind::retract_timeout,
              "the PA10 is not idle outside the shared workspace after " + seconds(config_.retract_timeout_s), out);
      }
      break;

    case Phase::verifying: {
      const bool seen = puck_fresh(obs);
      if (!seen || !reachable(obs.puck.x, obs.puck.y)) {
        if (unreachable_since_ns_ < 0) unreachable_since_ns_ = now_;
        if (now_ - unreachable_since_ns_ >= to_ns(config_.unreachable_confirm_s)) {
          // Gone after placing: the waiting phase calls the operator.
          enter(Phase::waiting_puck_rest);
          out.status_changed = true;
          break;
        }
      } else {
        unreachable_since_ns_ = -1;
      }
      if (at_rest(obs, std::max(config_.rest_speed_m_s, config_.verify_speed_m_s))) {
        const double d = std::hypot(obs.puck.x - active_.x, obs.puck.y - active_.y);
        if (d <= active_.tolerance) {
          ++status_.counters.done;
          enter(Phase::done);
          out.status_changed = true;
        } else if (status_.attempts < static_cast<std::uint32_t>(config_.max_attempts)) {
          ++status_.counters.retries;  // it slid: pick it again
          enter(Phase::waiting_puck_rest);
          out.status_changed = true;
        } else {
          fault(FaultKind::puck_slid,
                "puck at rest " + mm(d) + " from the target (tolerance " + mm(active_.tolerance) + ")" +
                    " after " + std::to_string(status_.attempts) + " attempts",
                out);
        }
      } else if (t > config_.verify_timeout_s) {
        fault(FaultKind::verify_timeout, "the puck was not seen at rest within " + seconds(config_.verify_timeout_s),
              out);
      }
      break;
    }

    case Phase::idle:
    case Phase::done:
    case Phase::fault:
      break;
  }
}

}  // namespace airhockey::reset_sequencer
