#include "campaign/coordinator.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "airhockey_constraints/airhockey_constraints.hpp"

namespace airhockey::campaign {

using hitting_task::Termination;

const char* to_string(ProgressPhase p) {
  switch (p) {
    case ProgressPhase::kStarting: return "starting";
    case ProgressPhase::kCollect: return "collect";
    case ProgressPhase::kValuePretrain: return "value_pretrain";
    case ProgressPhase::kFinetune: return "finetune";
    case ProgressPhase::kEvaluate: return "evaluate";
    case ProgressPhase::kPaused: return "paused";
    case ProgressPhase::kDone: return "done";
  }
  return "?";
}

namespace {
constexpr std::int64_t kSecond = 1'000'000'000;
std::int64_t wall(double s) { return static_cast<std::int64_t>(s * 1e9); }
}  // namespace

Coordinator::Coordinator(CampaignConfig config, RunFolder folder, CoordinatorIo& io)
    : config_(std::move(config)), folder_(std::move(folder)), io_(io), referee_(config_.referee) {
  plan_ = make_plan(config_);
  episodes_total_ = plan_episodes(plan_);
  state_ = load_state(folder_.state_file());
  if (state_.campaign.empty()) state_.campaign = config_.name;
  if (state_.campaign != config_.name)
    throw std::runtime_error(folder_.state_file() + ": the folder holds campaign '" + state_.campaign + "', not '" +
                             config_.name + "'");
  // episodes.csv is the record of what completed: rows beyond the state (a crash between the
  // row and the state) count, and no row is ever written twice.
  const auto rows = folder_.read_episodes();
  for (const auto& r : rows) {
    state_.next_index = std::max(state_.next_index, r.index + 1);
    state_.next_episode_id = std::max(state_.next_episode_id, r.episode_id + 1);
    if (r.phase != Phase::kEvaluate) last_stored_needed_ = std::max(last_stored_needed_, r.episode_id);
    if (r.phase == Phase::kFinetune) finetune_recent_.push_back(r);
  }
  episodes_done_ = static_cast<int>(rows.size());
  if (finetune_recent_.size() > static_cast<std::size_t>(config_.training_window))
    finetune_recent_.erase(finetune_recent_.begin(),
                           finetune_recent_.end() - config_.training_window);
  // The evaluation block in progress, and the last complete one.
  if (state_.next_index > 0 && state_.next_index <= static_cast<int>(plan_.size())) {
    for (const auto& s : plan_) {
      if (s.index < 0 || s.index >= state_.next_index || s.phase != Phase::kEvaluate) continue;
      evaluations_ = std::max(evaluations_, s.block + 1);
    }
    for (const auto& r : rows)
      if (r.phase == Phase::kEvaluate && r.block == evaluations_ - 1) eval_block_.push_back(r);
    // A block is complete when its last planned episode is done.
    int block_size = 0;
    for (const auto& s : plan_) block_size += (s.phase == Phase::kEvaluate && s.block == evaluations_ - 1) ? 1 : 0;
    if (static_cast<int>(eval_block_.size()) == block_size && block_size > 0) {
      last_eval_success_ = summarize_evaluation(evaluations_ - 1, 0, eval_block_, config_.violation_tolerance).success_rate;
      eval_block_.clear();
    } else if (evaluations_ > 0) {
      --evaluations_;  // in progress
      if (evaluations_ > 0) {
        std::vector<EpisodeRecord> prev;
        for (const auto& r : rows)
          if (r.phase == Phase::kEvaluate && r.block == evaluations_ - 1) prev.push_back(r);
        last_eval_success_ = summarize_evaluation(evaluations_ - 1, 0, prev, config_.violation_tolerance).success_rate;
      }
    }
  }
  if (state_.stage == "stopped" && state_.stopped.index < state_.next_index) state_.stage = "none";
}

void Coordinator::save() { save_state(folder_.state_file(), state_); }

Progress Coordinator::progress() const {
  Progress p;
  p.episodes_done = episodes_done_;
  p.episodes_total = episodes_total_;
  p.current_episode_id = state_.episode_id;
  p.evaluations = evaluations_;
  p.last_eval_success = last_eval_success_;
  p.aborted = state_.aborted;
  p.operator_clears = state_.operator_clears;
  int s = 0;
  for (const auto& r : finetune_recent_) s += r.success ? 1 : 0;
  p.recent_success = finetune_recent_.empty() ? 0.0 : static_cast<double>(s) / static_cast<double>(finetune_recent_.size());
  if (stage_ == Stage::kDone) {
    p.phase = ProgressPhase::kDone;
  } else if (paused_) {
    p.phase = ProgressPhase::kPaused;
    p.detail = pause_reason_;
  } else if (stage_ == Stage::kStartup) {
    p.phase = ProgressPhase::kStarting;
    p.detail = "waiting for the learner and the safety service";
  } else {
    switch (current().phase) {
      case Phase::kCollect: p.phase = ProgressPhase::kCollect; break;
      case Phase::kValuePretrain: p.phase = ProgressPhase::kValuePretrain; break;
      case Phase::kFinetune: p.phase = ProgressPhase::kFinetune; break;
      case Phase::kEvaluate: p.phase = ProgressPhase::kEvaluate; break;
    }
    static const char* names[] = {"starting", "value pre-training", "reset", "waiting for the learner", "running",
                                  "recording", "done"};
    p.detail = names[static_cast<int>(stage_)];
    if (stage_ == Stage::kReset && reset_ && reset_->waiting_for_operator) p.detail += ": waiting for the operator (" + reset_->operator_reason + ")";
    if (stage_ == Stage::kValue && learner_)
      p.detail += " " + std::to_string(learner_->value_batches_done) + "/" + std::to_string(config_.value_batches);
  }
  return p;
}

void Coordinator::pause(const std::string& why) {
  if (!paused_) io_.log("campaign paused: " + why);
  paused_ = true;
  paused_by_reset_ = false;
  paused_by_aborts_ = false;
  pause_wall_ns_ = last_tick_wall_ns_;
  pause_reason_ = why;
}

void Coordinator::on_operator_clear(std::int64_t wall_ns) {
  if (!paused_) return;
  io_.log("operator cleared the pause (" + pause_reason_ + ")");
  paused_ = false;
  paused_by_aborts_ = false;
  pause_reason_.clear();
  stage_wall_ns_ = wall_ns;
  reset_sent_wall_ns_ = wall_ns;
  clear_sent_wall_ns_ = wall_ns;
}

bool Coordinator::learner_caught_up(std::int64_t wall_ns) const {
  // A fresh status only (within half the staleness limit of an episode): the last status of a
  // learner that died while ready would start episodes the running stage then aborts one after
  // another until the restarted learner reports.
  return learner_ && learner_->state == LearnerIn::State::kReady && learner_->last_stored >= last_stored_needed_ &&
         learner_->last_updated >= last_stored_needed_ &&
         wall_ns - learner_wall_ns_ <= wall(config_.timeouts.learner_stale_wall_s) / 2;
}

bool Coordinator::locate() {
  plan_pos_ = 0;
  while (plan_pos_ < static_cast<int>(plan_.size())) {
    const PlanStep& s = plan_[static_cast<std::size_t>(plan_pos_)];
    if (s.index < 0 ? !state_.value_pretrain_done : s.index >= state_.next_index) break;
    ++plan_pos_;
  }
  return plan_pos_ < static_cast<int>(plan_.size());
}

// The plan position of the first step not done, and the stage it starts in.
void Coordinator::advance(std::int64_t wall_ns) {
  stage_wall_ns_ = wall_ns;
  if (!locate()) {
    if (stage_ != Stage::kDone) io_.log("campaign done: " + std::to_string(episodes_done_) + " episodes");
    stage_ = Stage::kDone;
    state_.stage = "none";
    save();
    return;
  }
  if (current().index < 0) {
    stage_ = Stage::kValue;
    value_sent_wall_ns_ = 0;
    return;
  }
  enter_reset(wall_ns, true);
}

void Coordinator::enter_reset(std::int64_t wall_ns, bool new_episode) {
  stage_ = Stage::kReset;
  have_reset_puck_ = false;
  stage_wall_ns_ = wall_ns;
  if (new_episode) {
    state_.episode_id = state_.next_episode_id++;
    state_.reset_request_id = 0;
  }
  state_.stage = "reset";
  send_reset_request(wall_ns);
  start_reset_tally();
}

void Coordinator::start_reset_tally() {
  reset_first_request_ = state_.reset_request_id;
  tally_request_ = 0;
  tally_earlier_ = tally_ = ResetTally{};
  tally_attempts_cleared_ = tally_attempts_last_ = 0;
  reset_fault_pauses_ = 0;
  have_reset_figures_ = false;
}

void Coordinator::tally_reset(const ResetIn& r) {
  // Only the requests of this reset, the newest seen (a late status of an earlier one is stale).
  if (r.request_id < reset_first_request_ || r.request_id > state_.reset_request_id || r.request_id < tally_request_)
    return;
  if (r.request_id > tally_request_) {
    tally_earlier_.add(tally_);
    tally_ = ResetTally{};
    tally_request_ = r.request_id;
    tally_attempts_cleared_ = tally_attempts_last_ = 0;
  }
  // A clear restarts the request with its attempts at 0: those before it count too.
  const int attempts = static_cast<int>(r.attempts);
  if (attempts < tally_attempts_last_) tally_attempts_cleared_ += tally_attempts_last_;
  tally_attempts_last_ = attempts;
  tally_.attempts = tally_attempts_cleared_ + attempts;
  tally_.sim_s = std::max(tally_.sim_s, r.elapsed_s);
  tally_.faults = std::max(tally_.faults, static_cast<int>(r.faults));
  // New operator calls, by the reason of the status that shows them (a call whose status was
  // missed counts in operator_calls alone).
  const int calls = static_cast<int>(r.operator_calls);
  if (calls > tally_.operator_calls) {
    if (r.waiting_for_operator && r.operator_reason.find("not seen") != std::string::npos)
      tally_.calls_not_seen += calls - tally_.operator_calls;
    else if (r.waiting_for_operator && r.operator_reason.find("reach") != std::string::npos)
      tally_.calls_out_of_reach += calls - tally_.operator_calls;
    tally_.operator_calls = calls;
  }
}

void Coordinator::send_reset_request(std::int64_t wall_ns) {
  state_.reset_request_id = state_.next_request_id++;
  save();
  ControlOut home;
  home.command = ControlCommand::kHome;
  home.episode_id = state_.episode_id;
  io_.send_control(home);
  home_sent_wall_ns_ = wall_ns;
  const PlanStep& s = current();
  ResetOut r;
  r.request_id = state_.reset_request_id;
  r.episode_id = state_.episode_id;
  r.puck_x = s.puck_x;
  r.puck_y = s.puck_y;
  r.tolerance_m = config_.reset_tolerance_m;
  io_.send_reset(r);
  reset_sent_wall_ns_ = wall_ns;
}

void Coordinator::start_episode(std::int64_t wall_ns) {
  const PlanStep& s = current();
  stage_ = Stage::kRunning;
  stage_wall_ns_ = wall_ns;
  state_.stage = "running";
  save();
  referee_.reset();
  record_ = EpisodeRecord{};
  record_.episode_id = state_.episode_id;
  record_.index = s.index;
  record_.phase = s.phase;
  record_.block = s.block;
  record_.attempt = state_.attempt;
  record_.puck_stale_steps = 0;
  record_.puck_start_x = have_reset_puck_ ? reset_puck_x_ : s.puck_x;
  record_.puck_start_y = have_reset_puck_ ? reset_puck_y_ : s.puck_y;
  record_.plan_x = s.puck_x;
  record_.plan_y = s.puck_y;
  if (have_reset_puck_) record_.puck_start_speed = reset_puck_speed_;
  if (have_reset_figures_) {
    record_.reset_sim_s = reset_done_.sim_s;
    record_.reset_attempts = reset_done_.attempts;
    record_.reset_operator_calls = reset_done_.operator_calls;
    record_.reset_operator_calls_not_seen = reset_done_.calls_not_seen;
    record_.reset_operator_calls_out_of_reach = reset_done_.calls_out_of_reach;
    record_.reset_faults = reset_done_.faults;
    record_.reset_fault_pauses = reset_done_pauses_;
    record_.reset_off_target = reset_off_target_ ? 1 : 0;
  }
  have_reset_puck_ = false;
  have_reset_figures_ = false;
  last_world_step_ = last_action_step_ = 0;
  row_best_ = -1e9;
  last_world_wall_ns_ = wall_ns;
  first_stamp_ns_ = last_stamp_ns_ = stop_stamp_ns_ = -1;
  truth_seen_ = truth_goal_ = truth_clear_seen_ = false;
  truth_goal_stamp_ns_ = final_stamp_ns_ = -1;
  trace_.clear();
  trace_.reserve(static_cast<std::size_t>(config_.horizon_steps) + 64);
  have_truth_sample_ = false;
  last_truth_row_ns_ = -1;
  ControlOut c;
  c.command = ControlCommand::kStart;
  c.episode_id = state_.episode_id;
  c.phase = s.phase;
  c.horizon_steps = config_.horizon_steps;
  c.puck_x = s.puck_x;
  c.puck_y = s.puck_y;
  io_.send_control(c);
}

void Coordinator::stop_episode(std::uint32_t final_step, Termination why, std::int64_t wall_ns) {
  record_.steps = static_cast<int>(final_step);
  record_.termination = hitting_task::to_string(why);
  record_.success = why == Termination::kSuccess;
  record_.sim_s = last_stamp_ns_ > first_stamp_ns_ ? static_cast<double>(last_stamp_ns_ - first_stamp_ns_) * 1e-9 : 0.0;
  record_.wall_s = static_cast<double>(wall_ns - stage_wall_ns_) * 1e-9;
  stop_stamp_ns_ = last_stamp_ns_;
  state_.stage = "stopped";
  state_.stopped = record_;
  save();
  ControlOut c;
  c.command = ControlCommand::kStop;
  c.episode_id = state_.episode_id;
  c.phase = record_.phase;
  c.final_step = final_step;
  c.termination = why;
  io_.send_control(c);
  stage_ = Stage::kStopped;
  stage_wall_ns_ = wall_ns;
}

void Coordinator::abort_episode(const std::string& why, std::int64_t wall_ns) {
  io_.log("episode " + std::to_string(state_.episode_id) + " (index " + std::to_string(current().index) + ", attempt " +
          std::to_string(state_.attempt) + ") aborted: " + why);
  ++state_.aborted;
  ControlOut c;
  c.command = ControlCommand::kAbort;
  c.episode_id = state_.episode_id;
  c.phase = current().phase;
  c.fault = true;
  io_.send_control(c);
  ++state_.attempt;
  // Every max_attempts aborts of one plan index: the reset still runs, but no START until an
  // operator clears the pause (the attempts go on counting, so the row says how many it took).
  if ((state_.attempt - 1) % config_.max_attempts == 0) {
    pause("episode index " + std::to_string(current().index) + " aborted " + std::to_string(state_.attempt - 1) +
          " times, last: " + why);
    paused_by_aborts_ = true;
    pause_wall_ns_ = wall_ns;
  }
  enter_reset(wall_ns, true);
}

void Coordinator::on_world_state(const WorldStateIn& w, std::int64_t wall_ns) {
  // After the STOP, until the episode is recorded: the estimate goes on into the trace, so that a
  // verdict can be checked against what the referee would have seen next.
  if (stage_ == Stage::kStopped && w.episode_id == state_.episode_id && w.step > last_world_step_) {
    last_world_step_ = w.step;
    RefereeTraceRow row;
    row.kind = "after";
    row.step = w.step;
    row.stamp_ns = w.stamp_ns;
    row.in = w.referee;
    row.verdict = record_.termination;
    fill_truth(row);
    trace_.push_back(std::move(row));
    return;
  }
  if (stage_ != Stage::kRunning || w.episode_id != state_.episode_id || w.step <= last_world_step_) return;
  last_world_step_ = w.step;
  last_world_wall_ns_ = wall_ns;
  if (first_stamp_ns_ < 0) first_stamp_ns_ = w.stamp_ns;
  last_stamp_ns_ = w.stamp_ns;
  record_.max_puck_speed = std::max(record_.max_puck_speed, std::hypot(w.referee.puck_vx, w.referee.puck_vy));
  if (w.referee.puck_stale) ++record_.puck_stale_steps;
  if (static_cast<int>(w.step) - static_cast<int>(last_action_step_) > config_.action_lag_steps) {
    abort_episode("the learner is not acting (world state " + std::to_string(w.step) + ", last action " +
                      std::to_string(last_action_step_) + ")",
                  wall_ns);
    return;
  }
  Termination t = referee_.update(w.referee);
  int lag = t != Termination::kNone ? referee_.verdict_lag_steps() : 0;
  // The horizon; a goal still waiting for its confirmation then counts (the puck crossed the line
  // within the horizon and was not seen back).
  if (t == Termination::kNone && static_cast<int>(w.step) >= config_.horizon_steps) {
    t = referee_.pending_goal() != Termination::kNone ? referee_.pending_goal() : Termination::kHorizon;
    lag = referee_.pending_lag_steps();
  }
  {
    RefereeTraceRow row;
    row.kind = "world";
    row.step = w.step;
    row.stamp_ns = w.stamp_ns;
    row.in = w.referee;
    row.verdict = hitting_task::to_string(t);
    fill_truth(row);
    trace_.push_back(std::move(row));
  }
  if (t == Termination::kNone) return;
  // The episode ends at the world state that gave the verdict its evidence (a goal's crossing of
  // the line, not its confirmation): the learner keeps the transitions up to it and pays r_pg
  // there, and the ground truth is judged up to its stamp.
  const std::uint32_t final_step = w.step > static_cast<std::uint32_t>(lag) ? w.step - static_cast<std::uint32_t>(lag) : 1;
  std::int64_t final_stamp = w.stamp_ns;
  for (auto it = trace_.rbegin(); it != trace_.rend(); ++it)
    if (it->kind == "world" && it->step == final_step) {
      final_stamp = it->stamp_ns;
      break;
    }
  stop_episode(final_step, t, wall_ns);
  final_stamp_ns_ = final_stamp;
}

void Coordinator::on_action(std::uint64_t episode_id, std::uint32_t step) {
  if (stage_ == Stage::kRunning && episode_id == state_.episode_id) last_action_step_ = std::max(last_action_step_, step);
}

void Coordinator::on_safety(const SafetyIn& s, std::int64_t wall_ns) {
  safety_ = s;
  if (stage_ == Stage::kRunning && s.mode == SafetyIn::Mode::kFault) {
    abort_episode("safety fault: " + s.fault_reason, wall_ns);
    return;
  }
  if ((stage_ != Stage::kRunning && stage_ != Stage::kStopped) || s.episode_id != state_.episode_id ||
      s.mode != SafetyIn::Mode::kEpisode)
    return;
  // The service's largest value of the episode (from every joint state), and per status the
  // 21 rows: the groups' largest values, the row of the largest, the statuses with a violation.
  record_.max_constraint = std::max(record_.max_constraint, s.max_constraint);
  bool violating = false;
  for (std::size_t i = 0; i < s.values.size(); ++i) {
    const double v = s.values[i];
    const int row = static_cast<int>(i);
    double* group = &record_.max_links;
    switch (group_of_row(row)) {
      case ConstraintGroup::kJointLimits: group = &record_.max_joint_limits; break;
      case ConstraintGroup::kMalletXy: group = &record_.max_mallet_xy; break;
      case ConstraintGroup::kMalletZ: group = &record_.max_mallet_z; break;
      case ConstraintGroup::kLinks: group = &record_.max_links; break;
    }
    *group = std::max(*group, v);
    if (record_.max_constraint_row < 0 || v > row_best_) {
      row_best_ = v;
      record_.max_constraint_row = row;
    }
    violating = violating || v > config_.violation_tolerance;
  }
  if (violating) ++record_.violation_steps;
}

void Coordinator::on_reset(const ResetIn& r, std::int64_t wall_ns) {
  reset_ = r;
  if (stage_ != Stage::kReset) return;
  tally_reset(r);
  // A latched fault blocks the sequencer whichever request it was working on (it refuses new ones
  // until cleared): pause for it, also when it is an earlier request's. Until 2026-12-15 only our
  // own request's fault paused, and a fault of a request sent before a resend deadlocked the
  // campaign (resending every reset_wall_s, forever). Statuses within 2 s of a clear may still
  // be the cleared fault's.
  if (r.phase == ResetIn::Phase::kFault) {
    // Under a pause for aborts the fault takes its place: one clear (the reset's) ends both.
    if ((!paused_ || paused_by_aborts_) && wall_ns - clear_sent_wall_ns_ > 2 * kSecond) {
      paused_ = false;
      pause("reset fault: " + r.fault_reason);
      paused_by_reset_ = true;
      pause_wall_ns_ = wall_ns;
      ++reset_fault_pauses_;
    }
    return;
  }
  if (r.request_id != state_.reset_request_id) return;
  if (r.phase == ResetIn::Phase::kDone) {
    operator_clears_in_a_row_ = 0;
    have_reset_puck_ = r.have_puck;
    reset_puck_x_ = r.puck_x;
    reset_puck_y_ = r.puck_y;
    reset_puck_speed_ = std::hypot(r.puck_vx, r.puck_vy);
    // The reset's figures: its earlier requests' and this one's.
    have_reset_figures_ = true;
    reset_done_ = tally_earlier_;
    reset_done_.add(tally_);
    reset_done_pauses_ = reset_fault_pauses_;
    reset_off_target_ = r.off_target;
    stage_ = Stage::kWaitLearner;
    stage_wall_ns_ = wall_ns;
    if (paused_ && !paused_by_aborts_) {
      paused_ = false;
      pause_reason_.clear();
    }
  }
}

void Coordinator::on_learner(const LearnerIn& l, std::int64_t wall_ns) {
  learner_ = l;
  learner_wall_ns_ = wall_ns;
}

void Coordinator::on_truth(const TruthIn& t) {
  if (stage_ != Stage::kRunning && stage_ != Stage::kStopped) return;
  // Only samples of this episode: the simulator's referee event stays latched from the last
  // episode until it starts this one, and such a sample can arrive after the START (a goal of the
  // previous episode was counted for the next one until 2026-12-15). The episode begins with its
  // first world state.
  if (first_stamp_ns_ < 0 || t.stamp_ns < first_stamp_ns_) return;
  truth_seen_ = true;
  truth_stamp_ns_ = std::max(truth_stamp_ns_, t.stamp_ns);
  // A goal of this episode: after a sample without one (the simulator's event of the previous
  // episode can still be latched in the first samples after the START: in a real-world campaign 2
  // of 380 episodes were counted as goals that way).
  if (!t.goal_opponent) truth_clear_seen_ = true;
  if (t.goal_opponent && truth_clear_seen_ && !truth_goal_) {
    truth_goal_stamp_ns_ = t.stamp_ns;
    truth_goal_ = true;
  }
  last_truth_ = t;
  have_truth_sample_ = true;
  // After the STOP the trace goes on with the ground truth alone (one row per 20 ms of plant
  // time), so that a goal the referee missed shows where the puck went.
  if (stage_ == Stage::kStopped && (last_truth_row_ns_ < 0 || t.stamp_ns - last_truth_row_ns_ >= 20'000'000)) {
    RefereeTraceRow row;
    row.kind = "truth";
    row.stamp_ns = t.stamp_ns;
    row.verdict = record_.termination;
    fill_truth(row);
    trace_.push_back(std::move(row));
    last_truth_row_ns_ = t.stamp_ns;
  }
}

void Coordinator::fill_truth(RefereeTraceRow& row) const {
  row.truth_valid = have_truth_sample_;
  if (!have_truth_sample_) return;
  row.truth_x = last_truth_.puck_x;
  row.truth_y = last_truth_.puck_y;
  row.truth_vx = last_truth_.puck_vx;
  row.truth_vy = last_truth_.puck_vy;
  row.truth_on_table = last_truth_.puck_on_table;
  row.truth_event = last_truth_.event;
}

void Coordinator::try_record(std::int64_t wall_ns) {
  const bool eval = record_.phase == Phase::kEvaluate;
  const bool stored = eval || (learner_ && learner_->last_stored >= record_.episode_id);
  const bool truth_done = !truth_seen_ || stop_stamp_ns_ < 0 ||
                          truth_stamp_ns_ >= stop_stamp_ns_ + wall(config_.timeouts.truth_grace_s) ||
                          wall_ns - stage_wall_ns_ > 2 * kSecond;
  if (!stored) {
    if (wall_ns - stage_wall_ns_ > wall(config_.timeouts.record_wall_s)) {
      io_.log("episode " + std::to_string(record_.episode_id) + ": the learner did not store it; repeating");
      ++state_.aborted;
      ++state_.attempt;
      enter_reset(wall_ns, true);
    }
    return;
  }
  if (!truth_done) return;
  // A goal of the plant counts up to truth_window_s after the episode's last world state (the
  // estimate crosses the line up to a few steps before or after the puck does); at the horizon
  // only up to it: a goal after the horizon is the next thing that happened, as in process.
  const double window_s = record_.termination == "horizon" ? 0.0 : config_.timeouts.truth_window_s;
  const bool goal_in_time = truth_goal_ && (final_stamp_ns_ < 0 || truth_goal_stamp_ns_ <= final_stamp_ns_ + wall(window_s));
  record_.success_truth = truth_seen_ ? (goal_in_time ? 1 : 0) : -1;
  const bool disagrees = record_.success_truth >= 0 && record_.success_truth != (record_.success ? 1 : 0);
  if (disagrees) ++state_.referee_disagreements;
  if (disagrees || (record_.success_truth >= 0 && config_.referee_traces == "all")) {
    try {
      const std::string path = folder_.write_referee_trace(record_.episode_id, trace_);
      if (disagrees)
        io_.log("episode " + std::to_string(record_.episode_id) + ": referee '" + record_.termination +
                "' disagrees with the ground truth (" + (record_.success_truth ? "goal" : "no goal") + "); trace " + path);
    } catch (const std::exception& e) {
      io_.log(std::string("referee trace not written: ") + e.what());
    }
  }
  if (learner_) {
    record_.replay_transitions = learner_->transitions;
    record_.critic_steps = learner_->critic_steps;
    record_.actor_steps = learner_->actor_steps;
    record_.alpha = learner_->alpha;
    record_.target_entropy = learner_->target_entropy;
    record_.critic_loss = learner_->critic_loss;
    if (!eval || learner_->episode_id == record_.episode_id) record_.episode_return = learner_->last_return;
  }
  folder_.append_episode(record_);
  ++episodes_done_;
  if (!eval) last_stored_needed_ = std::max(last_stored_needed_, record_.episode_id);
  if (record_.phase == Phase::kFinetune) {
    finetune_recent_.push_back(record_);
    if (finetune_recent_.size() > static_cast<std::size_t>(config_.training_window))
      finetune_recent_.erase(finetune_recent_.begin());
  }
  io_.episode_recorded(record_);
  abort_clears_in_a_row_ = 0;
  state_.next_index = record_.index + 1;
  state_.attempt = 1;
  state_.stage = "none";
  save();
  if (eval) {
    eval_block_.push_back(record_);
    const bool last_of_block = state_.next_index >= static_cast<int>(plan_.size()) ||
                               [&] {
                                 for (const auto& s : plan_)
                                   if (s.index == state_.next_index) return s.phase != Phase::kEvaluate || s.block != record_.block;
                                 return true;
                               }();
    if (last_of_block) {
      int finetune_done = 0;
      for (const auto& s : plan_)
        if (s.phase == Phase::kFinetune && s.index < state_.next_index) finetune_done = std::max(finetune_done, s.block);
      const EvaluationRecord e = summarize_evaluation(record_.block, finetune_done, eval_block_, config_.violation_tolerance);
      folder_.append_evaluation(e);
      last_eval_success_ = e.success_rate;
      evaluations_ = record_.block + 1;
      eval_block_.clear();
      io_.evaluation_recorded(e);
    }
  }
  advance(wall_ns);
}

void Coordinator::tick(std::int64_t wall_ns) {
  last_tick_wall_ns_ = wall_ns;
  const auto& t = config_.timeouts;
  switch (stage_) {
    case Stage::kStartup: {
      if (!learner_ || !safety_) return;
      if (state_.stage != "none" && !locate()) {
        advance(wall_ns);
        return;
      }
      if (state_.stage == "running" && current().index >= 0) {
        // Interrupted by a restart: abort it (whoever still runs it) and repeat the index.
        io_.log("episode " + std::to_string(state_.episode_id) + " was running when the coordinator stopped");
        stage_ = Stage::kRunning;
        abort_episode("interrupted by a coordinator restart", wall_ns);
        return;
      }
      if (state_.stage == "stopped" && current().index == state_.stopped.index) {
        // Stopped before the restart: recorded once the learner confirms it.
        record_ = state_.stopped;
        stage_ = Stage::kStopped;
        stage_wall_ns_ = wall_ns;
        truth_seen_ = false;
        stop_stamp_ns_ = -1;
        return;
      }
      if (state_.stage == "reset" && current().index >= 0 && state_.reset_request_id != 0) {
        // The request sent before the restart may still run (or be done): adopt it (the figures
        // of its requests before it are lost with the coordinator).
        stage_ = Stage::kReset;
        stage_wall_ns_ = reset_sent_wall_ns_ = wall_ns;
        start_reset_tally();
        if (reset_) on_reset(*reset_, wall_ns);
        return;
      }
      advance(wall_ns);
      return;
    }
    case Stage::kValue: {
      if (learner_ && learner_->value_batches_done >= config_.value_batches) {
        io_.log("value-function pre-training done: " + std::to_string(learner_->value_batches_done) + " batches");
        state_.value_pretrain_done = true;
        save();
        advance(wall_ns);
        return;
      }
      if (wall_ns - value_sent_wall_ns_ >= kSecond) {
        LearnerCommandOut c;
        c.command_id = ++learner_command_id_;
        c.value_batches_target = config_.value_batches;
        c.steps_per_batch = config_.value_steps_per_batch;
        io_.send_learner_command(c);
        value_sent_wall_ns_ = wall_ns;
      }
      return;
    }
    case Stage::kReset: {
      if (paused_ && paused_by_reset_ && config_.operator_clear_after_s > 0 &&
          operator_clears_in_a_row_ < config_.operator_max_clears &&
          wall_ns - pause_wall_ns_ >= wall(config_.operator_clear_after_s)) {
        // The simulated lab's operator: clears the reset fault; the sequencer restarts the request.
        ++operator_clears_in_a_row_;
        ++state_.operator_clears;
        io_.log("operator (simulated) clears the reset fault: " + pause_reason_);
        ControlOut c;
        c.command = ControlCommand::kClearFault;
        c.episode_id = state_.episode_id;
        io_.send_control(c);
        paused_ = false;
        paused_by_reset_ = false;
        pause_reason_.clear();
        reset_sent_wall_ns_ = wall_ns;
        clear_sent_wall_ns_ = wall_ns;
      }
      if (paused_ && !paused_by_aborts_) return;
      // The iiwa idle away from home (a homing that faulted and was cleared, a HOME lost): the
      // sequencer waits for it homed, so ask again.
      if (safety_ && safety_->mode == SafetyIn::Mode::kIdle && !safety_->homed &&
          wall_ns - home_sent_wall_ns_ > 5 * kSecond) {
        io_.log("the iiwa is idle away from home: HOME again");
        ControlOut home;
        home.command = ControlCommand::kHome;
        home.episode_id = state_.episode_id;
        io_.send_control(home);
        home_sent_wall_ns_ = wall_ns;
      }
      const bool lost = reset_ && reset_->request_id != state_.reset_request_id && wall_ns - reset_sent_wall_ns_ > 3 * kSecond &&
                        (reset_->phase == ResetIn::Phase::kIdle || reset_->phase == ResetIn::Phase::kDone);
      if (lost || wall_ns - reset_sent_wall_ns_ > wall(t.reset_wall_s)) {
        io_.log(lost ? "the reset sequencer does not hold our request (restarted?): sending it again"
                     : "reset timed out: sending it again");
        send_reset_request(wall_ns);
      }
      return;
    }
    case Stage::kWaitLearner: {
      if (paused_ && paused_by_aborts_) {
        // The simulated lab's operator, as for a reset fault: after operator_clear_after_s, at
        // most operator_max_clears times before an episode completes; else a person decides.
        if (config_.operator_clear_after_s <= 0 || abort_clears_in_a_row_ >= config_.operator_max_clears ||
            wall_ns - pause_wall_ns_ < wall(config_.operator_clear_after_s))
          return;
        ++abort_clears_in_a_row_;
        ++state_.operator_clears;
        io_.log("operator (simulated) clears the pause: " + pause_reason_);
        paused_ = false;
        paused_by_aborts_ = false;
        pause_reason_.clear();
        stage_wall_ns_ = wall_ns;
      }
      if (learner_caught_up(wall_ns)) {
        if (paused_ && pause_reason_.rfind("learner", 0) == 0) {
          paused_ = false;
          pause_reason_.clear();
        }
        start_episode(wall_ns);
      } else if (!paused_ && wall_ns - stage_wall_ns_ > wall(t.learner_wall_s)) {
        pause("learner not ready after " + std::to_string(t.learner_wall_s) + " s");
      }
      return;
    }
    case Stage::kRunning: {
      if (wall_ns - learner_wall_ns_ > wall(t.learner_stale_wall_s))
        abort_episode("no learner status for " + std::to_string(t.learner_stale_wall_s) + " s", wall_ns);
      else if (learner_ && learner_->state == LearnerIn::State::kFault)
        abort_episode("learner fault: " + learner_->detail, wall_ns);
      else if (wall_ns - last_world_wall_ns_ > wall(t.world_state_wall_s))
        abort_episode("no world state for " + std::to_string(t.world_state_wall_s) + " s", wall_ns);
      else if (wall_ns - stage_wall_ns_ > wall(t.episode_wall_s))
        abort_episode("episode ran longer than " + std::to_string(t.episode_wall_s) + " s", wall_ns);
      return;
    }
    case Stage::kStopped:
      try_record(wall_ns);
      return;
    case Stage::kDone:
      return;
  }
}

}  // namespace airhockey::campaign
