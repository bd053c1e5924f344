#include "reset_sequencer/reset_sequencer.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>

#include "config/config.hpp"

namespace airhockey::reset_sequencer {

using config::OneOf;
using config::Range;

void read_config(config::Node& n, DriftMapConfig& c) {
  n.optional("cell_m", c.cell_m, Range{0.01, 1.0});
  n.optional("window_s", c.window_s, Range{0.05, 10.0});
  std::int64_t v = c.min_samples;
  n.optional("min_samples", v, Range{4, 100000});
  c.min_samples = static_cast<int>(v);
  n.optional("max_gap_s", c.max_gap_s, Range{1e-3, 10.0});
  n.optional("max_residual_m", c.max_residual_m, Range{1e-5, 0.1});
  v = c.min_fits;
  n.optional("min_fits", v, Range{1, 100000});
  c.min_fits = static_cast<int>(v);
  v = c.max_fits;
  n.optional("max_fits", v, Range{1, 100000});
  c.max_fits = static_cast<int>(v);
  v = c.min_placements;
  n.optional("min_placements", v, Range{1, 100000});
  c.min_placements = static_cast<int>(v);
  v = c.max_placements;
  n.optional("max_placements", v, Range{1, 100000});
  c.max_placements = static_cast<int>(v);
}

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
  n.optional("pick_half_length", c.pick_half_length, Range{0.0, 1.0});
  n.optional("pick_half_width", c.pick_half_width, Range{0.0, 0.6});
  n.optional("skip_if_in_place", c.skip_if_in_place);
  n.optional("pick_lead_s", c.pick_lead_s, Range{0.0, 60.0});
  n.optional("pick_speed_m_s", c.pick_speed_m_s, Range{0.0, 1.0});
  n.optional("pick_travel_max_m", c.pick_travel_max_m, Range{0.0, 1.0});
  n.optional("pick_fit_s", c.pick_fit_s, Range{0.05, 10.0});
  n.optional("pick_steady_m_s", c.pick_steady_m_s, Range{0.0, 1.0});
  n.optional("pick_rest_travel_m", c.pick_rest_travel_m, Range{0.0, 1.0});
  n.optional("drift_compensation", c.drift_compensation);
  n.optional("accept_off_target", c.accept_off_target);
  n.optional("drift_map", c.drift_map);
  n.optional("operator_mode", c.operator_mode, OneOf{{"simulator", "manual"}});
  n.optional("unreachable_confirm_s", c.unreachable_confirm_s, Range{0.0, 60.0});
  n.optional("unseen_confirm_s", c.unseen_confirm_s, Range{0.0, 600.0});
  n.optional("operator_timeout_s", c.operator_timeout_s, Range{0.0, 86400.0});
}

void validate(const ResetConfig& c) {
  for (double t : {c.homing_timeout_s, c.puck_rest_timeout_s, c.pick_timeout_s, c.place_timeout_s,
                   c.retract_timeout_s, c.verify_timeout_s, c.command_ack_timeout_s, c.puck_stale_s, c.state_stale_s})
    if (!(t > 0.0) || !std::isfinite(t)) throw std::invalid_argument("reset sequencer: timeouts must be > 0");
  if (c.max_attempts < 1) throw std::invalid_argument("reset sequencer: max_attempts must be >= 1");
  if (!(c.rest_speed_m_s > 0.0) || !(c.rest_hold_s >= 0.0) || !(c.unreachable_confirm_s >= 0.0) || !(c.unseen_confirm_s >= 0.0) ||
      !(c.operator_timeout_s >= 0.0))
    throw std::invalid_argument("reset sequencer: rest_speed_m_s > 0, rest_hold_s, unreachable_confirm_s, unseen_confirm_s, "
                                "operator_timeout_s >= 0");
  if (!(c.reach_half_length > 0.0) || !(c.reach_half_width > 0.0))
    throw std::invalid_argument("reset sequencer: the reach region must not be empty");
  if (!(c.pick_half_length >= c.reach_half_length) || !(c.pick_half_width >= c.reach_half_width))
    throw std::invalid_argument("reset sequencer: the pick region must contain the place (reach) region");
  validate(c.drift_map);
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

// A measured drift towards a side rim above this holds a puck that reaches it there [m/s^2].
constexpr double kPressingDrift = 0.003;
// A longer gap between the puck's estimates starts its track afresh [s].
constexpr double kTrackGapS = 0.3;
// A predicted crossing of a side rim by less than this is the fit's noise: the rim holds it [m].
constexpr double kRimSlack = 0.01;
// The fitted change of velocity counts as the table slowing the puck above this [m/s^2].
constexpr double kSlowingAccel = 0.002;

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
    : config_(config), next_command_id_(first_command_id == 0 ? 1 : first_command_id),
      drift_((validate(config), config.drift_map)) {}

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

bool ResetSequencer::pickable_region(double x, double y) const {
  return std::isfinite(x) && std::isfinite(y) && std::abs(x) <= config_.pick_half_length &&
         std::abs(y) <= config_.pick_half_width;
}

void ResetSequencer::enter(Phase p) {
  if (have_request_ && phase_start_ns_ >= 0 && now_ > phase_start_ns_)
    status_.phase_s[static_cast<std::size_t>(status_.phase)] += static_cast<double>(now_ - phase_start_ns_) * 1e-9;
  // The puck's track is watched while the iiwa homes too (nothing of ours touches the puck then),
  // so that a puck already at rest is picked as soon as the arm is home; it starts afresh after
  // anything else (a pick, a placement).
  const auto watching = [](Phase x) { return x == Phase::homing_robot || x == Phase::waiting_puck_rest; };
  const bool keep_track = have_request_ && watching(status_.phase) && watching(p);
  status_.phase = p;
  phase_start_ns_ = now_;
  rest_since_ns_ = -1;
  pick_since_ns_ = -1;
  in_place_since_ns_ = -1;
  unreachable_since_ns_ = -1;
  if (!keep_track) track_.clear();
}

void ResetSequencer::feed_drift_map(const Observations& obs) {
  // Free: tracked, nothing touches it (the iiwa home and holding, the PA10 outside and empty),
  // away from the rims and the home mallet.
  const bool free = puck_fresh(obs) && homed_ok(obs) && obs.pa10.valid && !obs.pa10.in_shared_workspace &&
                    !obs.pa10.holding_puck && std::abs(obs.puck.x) <= 0.8 && std::abs(obs.puck.y) <= 0.44;
  if (free) drift_.add(obs.puck.stamp_ns, obs.puck.x, obs.puck.y);
  else drift_.break_track();
}

void ResetSequencer::place_point(double target_x, double target_y, double& x, double& y) const {
  x = target_x;
  y = target_y;
  double dx = 0.0, dy = 0.0;
  if (config_.drift_compensation && drift_.placement_offset(target_x, target_y, dx, dy)) {
    // Released at p, a puck was seen at p + d(p) once the PA10 was out: release at target - d,
    // with d taken where the release is (a second pass).
    x = target_x - dx;
    y = target_y - dy;
    if (drift_.placement_offset(x, y, dx, dy)) {
      x = target_x - dx;
      y = target_y - dy;
    }
  }
  x = std::clamp(x, -config_.reach_half_length, config_.reach_half_length);
  y = std::clamp(y, -config_.reach_half_width, config_.reach_half_width);
}

bool ResetSequencer::line_fit(std::size_t from, std::size_t to, double& vx, double& vy) const {
  vx = vy = 0.0;
  if (to <= from || to - from < 4) return false;
  double tm = 0.0, xm = 0.0, ym = 0.0;
  for (std::size_t k = from; k < to; ++k) {
    tm += track_[k][0];
    xm += track_[k][1];
    ym += track_[k][2];
  }
  const double n = static_cast<double>(to - from);
  tm /= n;
  xm /= n;
  ym /= n;
  double stt = 0.0, stx = 0.0, sty = 0.0;
  for (std::size_t k = from; k < to; ++k) {
    const double dt = track_[k][0] - tm;
    stt += dt * dt;
    stx += dt * (track_[k][1] - xm);
    sty += dt * (track_[k][2] - ym);
  }
  if (!(stt > 0.0)) return false;
  vx = stx / stt;
  vy = sty / stt;
  return std::isfinite(vx) && std::isfinite(vy);
}

bool ResetSequencer::pickable(const Observations& obs, double& x, double& y) {
  const auto& p = obs.puck;
  x = p.x;
  y = p.y;
  auto no = [&] {
    pick_since_ns_ = -1;
    return false;
  };
  // The track must span the fit window, and its two halves agree: steady motion.
  char why[96];
  if (!puck_fresh(obs)) {
    // A momentary coasting estimate (dropped frames) does not restart the hold.
    not_pickable_ = "no fresh tracked estimate";
    return false;
  }
  if (track_.size() < 16 || track_.back()[0] - track_.front()[0] < 0.95 * config_.pick_fit_s) {
    std::snprintf(why, sizeof why, "track of %.2f s (%zu estimates), %.2f s needed",
                  track_.empty() ? 0.0 : track_.back()[0] - track_.front()[0], track_.size(), config_.pick_fit_s);
    not_pickable_ = why;
    return no();
  }
  const std::size_t half = track_.size() / 2;
  double vx = 0.0, vy = 0.0, v1x = 0.0, v1y = 0.0, v2x = 0.0, v2y = 0.0;
  if (!line_fit(0, track_.size(), vx, vy) || !line_fit(0, half, v1x, v1y) || !line_fit(half, track_.size(), v2x, v2y))
    return no();
  // After a missed pick (strict_rest_): the prediction must hold four times as long.
  const double steady = config_.pick_steady_m_s;
  const double hold_s = strict_rest_ ? 4.0 * config_.rest_hold_s : config_.rest_hold_s;
  if (std::hypot(v2x - v1x, v2y - v1y) > steady) {
    std::snprintf(why, sizeof why, "not steady: the halves differ by %.1f mm/s", 1e3 * std::hypot(v2x - v1x, v2y - v1y));
    not_pickable_ = why;
    return no();
  }
  // Where it will be when the gripper closes: from the newest estimate with the velocity at the
  // track's end and the change between the halves as a constant acceleration (the table's
  // damping and friction slowing it), until it would stop. A puck speeding up is taken at its
  // newest velocity: the air flow's push fades as the damping nears its drift speed (a constant
  // acceleration over the 3.3 s lead overshot: 4 times the misses on the real-world profile).
  const double t_mid1 = 0.5 * (track_.front()[0] + track_[half - 1][0]);
  const double t_mid2 = 0.5 * (track_[half][0] + track_.back()[0]);
  double ax = (v2x - v1x) / std::max(1e-3, t_mid2 - t_mid1), ay = (v2y - v1y) / std::max(1e-3, t_mid2 - t_mid1);
  // Only a clear slowing down counts (the halves' noise is ~1.5 mm/s^2).
  if (std::hypot(ax, ay) < kSlowingAccel || ax * v2x + ay * v2y >= 0.0) ax = ay = 0.0;
  const double t_end = static_cast<double>(p.stamp_ns) * 1e-9;
  const double vex = v2x + ax * (t_end - t_mid2), vey = v2y + ay * (t_end - t_mid2);
  double t = config_.pick_lead_s;
  const double va = vex * ax + vey * ay, aa = ax * ax + ay * ay;
  if (va < 0.0 && aa > 0.0) t = std::min(t, -va / aa);
  double px = p.x + vex * t + 0.5 * ax * t * t, py = p.y + vey * t + 0.5 * ay * t * t;
  vx = vex + ax * t;
  vy = vey + ay * t;
  // A side rim stops it (where the air flow presses it there it stays; one that bounces back
  // makes the pick miss, and the next waits for rest).
  const double rim = config_.pick_half_width;
  if (std::abs(py) > rim) py = std::copysign(rim, py);
  const double travel = std::hypot(px - p.x, py - p.y), speed = std::hypot(vex, vey);
  // After a missed pick only a puck that stays where it is: the prediction was wrong once (a puck
  // the air flow still speeds up, a bounce off the rim read as a motion, a puck that stopped),
  // and a drifting puck comes to rest against the side rim it goes to (or gets the best-effort
  // pick at the rest timeout). Three predicted picks missing in a row was a fault for a person.
  const bool rest_only = !(config_.pick_speed_m_s > 0.0) || strict_rest_;
  const bool ok = rest_only ? travel <= config_.pick_rest_travel_m
                            : speed < config_.pick_speed_m_s && travel <= config_.pick_travel_max_m;
  if (!ok || !pickable_region(px, py)) {
    std::snprintf(why, sizeof why, "%.1f cm/s, would move %.1f cm%s", 1e2 * speed, 1e2 * travel,
                  pickable_region(px, py) ? "" : " out of the pick region");
    not_pickable_ = why;
    return no();
  }
  not_pickable_.clear();
  if (pick_since_ns_ < 0) pick_since_ns_ = p.stamp_ns;
  x = px;
  y = py;
  return p.stamp_ns - pick_since_ns_ >= to_ns(hold_s);
}

bool ResetSequencer::best_effort_pick(const Observations& obs, double& x, double& y) const {
  double vx = 0.0, vy = 0.0;
  if (!puck_fresh(obs) || !line_fit(0, track_.size(), vx, vy)) return false;
  const double t = config_.pick_lead_s;
  x = obs.puck.x + vx * t;
  y = std::clamp(obs.puck.y + vy * t, -config_.pick_half_width, config_.pick_half_width);
  return std::hypot(vx, vy) < config_.pick_speed_m_s && pickable_region(x, y);
}

void ResetSequencer::send_pick(double pick_x, double pick_y, Output& out) {
  Pa10Order o = next_command(Pa10CommandKind::pick_and_place);
  o.pick_x = pick_x;
  o.pick_y = pick_y;
  place_point(active_.x, active_.y, o.place_x, o.place_y);
  placed_x_ = o.place_x;
  placed_y_ = o.place_y;
  placement_pending_ = false;
  out.command = o;
  command_id_ = o.command_id;
  command_ns_ = now_;
  acked_ = false;
  saw_holding_ = false;
  ++status_.attempts;
  enter(Phase::picking);
  out.status_changed = true;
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
  if (request_in_fault_) ++status_.request_faults;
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
      status_.request_operator_calls = 0;
      status_.request_faults = 0;
      status_.off_target = false;
      status_.elapsed_s = 0.0;
      status_.phase_s.fill(0.0);
      phase_start_ns_ = now_;
      request_start_ns_ = now_;
      strict_rest_ = false;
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

  feed_drift_map(obs);
  // The puck's recent track while waiting (and while the iiwa homes): the tracked estimates by
  // their own stamps (a late one still belongs to it; a coasting estimate is a prediction, left
  // out). A gap of kTrackGapS without a tracked estimate starts it afresh.
  const bool watching = status_.phase == Phase::waiting_puck_rest || status_.phase == Phase::homing_robot;
  if (watching && obs.puck.valid && obs.puck.tracking && std::isfinite(obs.puck.x) &&
      std::isfinite(obs.puck.y)) {
    const double t = static_cast<double>(obs.puck.stamp_ns) * 1e-9;
    if (track_.empty() || t > track_.back()[0]) {
      if (!track_.empty() && t - track_.back()[0] > kTrackGapS) track_.clear();
      track_.push_back({t, obs.puck.x, obs.puck.y});
      while (track_.back()[0] - track_.front()[0] > config_.pick_fit_s) track_.pop_front();
    }
  }
  if (puck_fresh(obs)) {
    status_.puck_x = obs.puck.x;
    status_.puck_y = obs.puck.y;
    status_.puck_vx = obs.puck.vx;
    status_.puck_vy = obs.puck.vy;
  }
  if (have_request_ && status_.phase != Phase::done && status_.phase != Phase::idle)
    status_.elapsed_s = static_cast<double>(now_ - request_start_ns_) * 1e-9;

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
          send_pick(active_.x, active_.y, out);
        }
        break;
      }
      const bool seen = puck_fresh(obs);
      const bool reach = seen && pickable_region(obs.puck.x, obs.puck.y);
      if (!reach) {
        rest_since_ns_ = -1;
        if (unreachable_since_ns_ < 0) unreachable_since_ns_ = now_;
        const double confirm_s = seen ? config_.unreachable_confirm_s : config_.unseen_confirm_s;
        if (!status_.waiting_for_operator && now_ - unreachable_since_ns_ >= to_ns(confirm_s)) {
          set_operator(true,
                       seen ? "puck at " + xy(obs.puck.x, obs.puck.y) + ", outside the PA10's reach"
                            : "puck not seen by the vision (off the table or in a goal)",
                       out);
          operator_since_ns_ = now_;
          operator_confirmed_ = false;
          ++status_.counters.operator_calls;
          ++status_.request_operator_calls;
        }
      } else {
        unreachable_since_ns_ = -1;
      }
      if (status_.waiting_for_operator) {
        const bool release = config_.operator_mode == "manual" ? operator_confirmed_ : reach;
        if (release) {
          set_operator(false, "", out);
          operator_confirmed_ = false;
          // The rest timeout starts again (the time so far stays the phase's).
          status_.phase_s[static_cast<std::size_t>(status_.phase)] += static_cast<double>(now_ - phase_start_ns_) * 1e-9;
          phase_start_ns_ = now_;
          unreachable_since_ns_ = reach ? -1 : now_;
        } else if (config_.operator_mode == "simulator" && config_.operator_timeout_s > 0.0 &&
                   now_ - operator_since_ns_ > to_ns(config_.operator_timeout_s)) {
          fault(FaultKind::operator_timeout, "the puck was not put back within " + seconds(config_.operator_timeout_s),
                out);
        }
        break;
      }
      double pick_x = 0.0, pick_y = 0.0;
      if (reach && pickable(obs, pick_x, pick_y)) {
        const double d = std::hypot(obs.puck.x - active_.x, obs.puck.y - active_.y);
        const bool resting = std::hypot(obs.puck.vx, obs.puck.vy) < config_.rest_speed_m_s;
        if (config_.skip_if_in_place && resting && d <= active_.tolerance) {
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
          send_pick(pick_x, pick_y, out);
        }
      } else if (reach && t > config_.puck_rest_timeout_s && status_.attempts < static_cast<std::uint32_t>(config_.max_attempts) &&
                 homed_ok(obs) && pa10_ready(obs) && best_effort_pick(obs, pick_x, pick_y)) {
        // Never steady enough, but slow and in reach: one attempt where it is heading, rather
        // than a person.
        ++status_.counters.best_effort_picks;
        send_pick(pick_x, pick_y, out);
      } else if (reach && t > config_.puck_rest_timeout_s) {
        fault(FaultKind::puck_rest_timeout,
              "the puck could not be picked within " + seconds(config_.puck_rest_timeout_s) +
                  (not_pickable_.empty() ? std::string() : " (" + not_pickable_ + ")"),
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
          strict_rest_ = true;  // the next pick more carefully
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
        placement_pending_ = true;  // released at placed_x_, placed_y_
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
      if (!seen || !pickable_region(obs.puck.x, obs.puck.y)) {
        in_place_since_ns_ = -1;
        if (unreachable_since_ns_ < 0) unreachable_since_ns_ = now_;
        if (now_ - unreachable_since_ns_ >= to_ns(config_.unreachable_confirm_s)) {
          // Gone after placing: the waiting phase calls the operator.
          enter(Phase::waiting_puck_rest);
          out.status_changed = true;
        }
        break;
      }
      unreachable_since_ns_ = -1;
      if (placement_pending_ && obs.puck.stamp_ns >= phase_start_ns_) {
        drift_.add_placement(placed_x_, placed_y_, obs.puck.x, obs.puck.y);
        placement_pending_ = false;
      }
      const double speed = std::hypot(obs.puck.vx, obs.puck.vy);
      const double verify_speed = std::max(config_.rest_speed_m_s, config_.verify_speed_m_s);
      const double d = std::hypot(obs.puck.x - active_.x, obs.puck.y - active_.y);
      // In place: within the tolerance and slower than the verify speed, for rest_hold_s.
      if (d <= active_.tolerance && speed < verify_speed && obs.puck.stamp_ns >= phase_start_ns_) {
        if (in_place_since_ns_ < 0) in_place_since_ns_ = obs.puck.stamp_ns;
        if (obs.puck.stamp_ns - in_place_since_ns_ >= to_ns(config_.rest_hold_s)) {
          ++status_.counters.done;
          enter(Phase::done);
          out.status_changed = true;
        }
        break;
      }
      in_place_since_ns_ = -1;
      // Missed: at rest outside the tolerance, or not in place within the verify window.
      const bool resting = at_rest(obs, config_.rest_speed_m_s);
      if (!resting && t <= config_.verify_timeout_s) break;
      if (status_.attempts < static_cast<std::uint32_t>(config_.max_attempts)) {
        // Another pick; the drift map has meanwhile measured how the table moved this puck.
        ++status_.counters.retries;
        enter(Phase::waiting_puck_rest);
        out.status_changed = true;
      } else if (config_.accept_off_target && speed < verify_speed) {
        // The table will not hold the puck at the target: the episode starts where it is.
        status_.off_target = true;
        ++status_.counters.done;
        ++status_.counters.off_target;
        enter(Phase::done);
        out.status_changed = true;
      } else if (resting) {
        fault(FaultKind::puck_slid,
              "puck at rest " + mm(d) + " from the target (tolerance " + mm(active_.tolerance) + ")" + " after " +
                  std::to_string(status_.attempts) + " attempts",
              out);
      } else {
        fault(FaultKind::verify_timeout,
              "the puck was not in place within " + seconds(config_.verify_timeout_s) + " (" + mm(d) +
                  " from the target, " + std::to_string(speed).substr(0, 5) + " m/s)",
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
