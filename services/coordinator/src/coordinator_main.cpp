// airhockey-coordinator: runs a fine-tuning campaign (campaign::Coordinator, common/campaign) over
// DDS and keeps its folder (episodes.csv, evaluations.csv, state.yaml, the report).
//
//   airhockey-coordinator --campaign configs/campaign/short.yaml --run-dir runs/short [common options]
//
// Subscribes to the world state (the referee, from the estimated puck), the agent's actions (is the
// learner acting?), the safety status (constraint figures, faults), the reset status, the learner
// status, the simulator's ground truth (evaluation figures only) and the episode control (an
// operator's EPISODE_CLEAR_FAULT resumes a paused campaign). Publishes the episode control, reset
// requests, learner commands, one EpisodeSummary per recorded episode and the CampaignStatus
// (latched, once per second and on every change). Prints a progress line per episode. Exits 0
// when the campaign is done (after writing the report).
#include <malloc.h>

#include <cstdio>
#include <mutex>

#include "campaign/coordinator.hpp"
#include "campaign_report/report.hpp"
#include "dds/service.hpp"
#include "runtime/time.hpp"

namespace airhockey::coordinator_service {

using config::Range;
namespace cp = campaign;

const char* referee_event_name(msgs::RefereeEvent e) {
  switch (e) {
    case msgs::REFEREE_NONE: return "none";
    case msgs::REFEREE_GOAL_OPPONENT: return "goal_opponent";
    case msgs::REFEREE_GOAL_OWN: return "goal_own";
    case msgs::REFEREE_PUCK_OFF_TABLE: return "off_table";
    case msgs::REFEREE_PUCK_RETURNED: return "returned";
  }
  return "unknown";
}

struct ServiceConfig {
  std::optional<int> domain_id;
  double status_period_s = 1.0;     ///< campaign status at least this often [wall s]
  double tick_period_s = 0.005;     ///< the state machine's timeouts are checked this often
  double match_timeout_s = 60.0;    ///< wait this long for the other services' readers at start
  bool plot = true;                 ///< draw the report's pictures (gnuplot)
};

void read_config(config::Node& n, ServiceConfig& c) {
  n.optional("domain_id", c.domain_id, Range{0, 232});
  n.optional("status_period_s", c.status_period_s, Range{0.05, 60.0});
  n.optional("tick_period_s", c.tick_period_s, Range{0.0005, 1.0});
  n.optional("match_timeout_s", c.match_timeout_s, Range{0.0, 3600.0});
  n.optional("plot", c.plot);
}

std::string g_campaign_file, g_run_dir;

msgs::EpisodeKind kind_of(cp::Phase p) {
  switch (p) {
    case cp::Phase::kCollect: return msgs::EPISODE_COLLECT;
    case cp::Phase::kEvaluate: return msgs::EPISODE_EVAL;
    default: return msgs::EPISODE_TRAIN;
  }
}

msgs::Termination to_msg(hitting_task::Termination t) {
  using T = hitting_task::Termination;
  switch (t) {
    case T::kNone: return msgs::TERMINATION_NONE;
    case T::kSuccess: return msgs::TERMINATION_SUCCESS;
    case T::kHorizon: return msgs::TERMINATION_HORIZON;
    case T::kPuckReturned: return msgs::TERMINATION_PUCK_RETURNED;
    case T::kOffTable: return msgs::TERMINATION_PUCK_OFF_TABLE;
    case T::kOwnGoal: return msgs::TERMINATION_OWN_GOAL;
    case T::kPuckStopped: return msgs::TERMINATION_PUCK_STOPPED;
  }
  return msgs::TERMINATION_NONE;
}

msgs::Termination termination_from(const std::string& s) {
  if (s == "success") return msgs::TERMINATION_SUCCESS;
  if (s == "horizon") return msgs::TERMINATION_HORIZON;
  if (s == "puck_returned") return msgs::TERMINATION_PUCK_RETURNED;
  if (s == "puck_off_table") return msgs::TERMINATION_PUCK_OFF_TABLE;
  if (s == "own_goal") return msgs::TERMINATION_OWN_GOAL;
  if (s == "puck_stopped") return msgs::TERMINATION_PUCK_STOPPED;
  return msgs::TERMINATION_NONE;
}

msgs::CampaignPhase to_msg(cp::ProgressPhase p) {
  switch (p) {
    case cp::ProgressPhase::kStarting: return msgs::CAMPAIGN_PRETRAIN;
    case cp::ProgressPhase::kCollect: return msgs::CAMPAIGN_COLLECT;
    case cp::ProgressPhase::kValuePretrain: return msgs::CAMPAIGN_VALUE_PRETRAIN;
    case cp::ProgressPhase::kFinetune: return msgs::CAMPAIGN_FINETUNE;
    case cp::ProgressPhase::kEvaluate: return msgs::CAMPAIGN_EVALUATE;
    case cp::ProgressPhase::kPaused: return msgs::CAMPAIGN_PAUSED;
    case cp::ProgressPhase::kDone: return msgs::CAMPAIGN_DONE;
  }
  return msgs::CAMPAIGN_FAULT;
}

class Shell : public cp::CoordinatorIo {
 public:
  Shell(dds::ServiceContext& ctx, const ServiceConfig& cfg, const cp::CampaignConfig& campaign)
      : ctx_(ctx), cfg_(cfg), campaign_(campaign), folder_(g_run_dir) {
    control_ = ctx.participant.create_writer(dds::topics::kEpisodeControl);
    reset_ = ctx.participant.create_writer(dds::topics::kResetRequest);
    learner_cmd_ = ctx.participant.create_writer(dds::topics::kLearnerCommand);
    summary_ = ctx.participant.create_writer(dds::topics::kEpisodeSummary);
    status_ = ctx.participant.create_writer(dds::topics::kCampaignStatus);
  }

  void attach(cp::Coordinator* c) { coordinator_ = c; }

  void send_control(const cp::ControlOut& c) override {
    msgs::EpisodeControl m;
    m.header().stamp_ns(newest_stamp_);
    m.episode_id(c.episode_id);
    switch (c.command) {
      case cp::ControlCommand::kStart: m.command(msgs::EPISODE_START); break;
      case cp::ControlCommand::kStop: m.command(msgs::EPISODE_STOP); break;
      case cp::ControlCommand::kAbort: m.command(msgs::EPISODE_ABORT); break;
      case cp::ControlCommand::kHome: m.command(msgs::EPISODE_HOME); break;
      case cp::ControlCommand::kClearFault: m.command(msgs::EPISODE_CLEAR_FAULT); break;
    }
    m.kind(kind_of(c.phase));
    m.horizon_steps(static_cast<std::uint32_t>(c.horizon_steps));
    m.puck_start_x_m(c.puck_x);
    m.puck_start_y_m(c.puck_y);
    m.final_step(c.final_step);
    m.termination(c.command == cp::ControlCommand::kAbort ? msgs::TERMINATION_FAULT : to_msg(c.termination));
    control_->write(m);
  }
  void send_reset(const cp::ResetOut& r) override {
    msgs::ResetRequest m;
    m.header().stamp_ns(newest_stamp_);
    m.request_id(r.request_id);
    m.episode_id(r.episode_id);
    m.puck_x_m(r.puck_x);
    m.puck_y_m(r.puck_y);
    m.tolerance_m(r.tolerance_m);
    reset_->write(m);
  }
  void send_learner_command(const cp::LearnerCommandOut& c) override {
    msgs::LearnerCommand m;
    m.header().stamp_ns(newest_stamp_);
    m.command_id(c.command_id);
    m.value_batches_target(static_cast<std::uint32_t>(c.value_batches_target));
    m.steps_per_batch(static_cast<std::uint32_t>(c.steps_per_batch));
    learner_cmd_->write(m);
  }
  void episode_recorded(const cp::EpisodeRecord& r) override {
    msgs::EpisodeSummary m;
    m.header().stamp_ns(newest_stamp_);
    m.episode_id(r.episode_id);
    m.kind(kind_of(r.phase));
    m.steps(static_cast<std::uint32_t>(r.steps));
    m.episode_return(r.episode_return);
    m.success(r.success);
    m.termination(termination_from(r.termination));
    m.puck_start_x_m(r.puck_start_x);
    m.puck_start_y_m(r.puck_start_y);
    m.max_puck_speed_m_s(r.max_puck_speed);
    m.max_constraint_value(r.max_constraint);
    m.constraint_violations(static_cast<std::uint32_t>(r.violation_steps));
    m.duration_ns(static_cast<std::int64_t>(r.sim_s * 1e9));
    m.success_truth_known(r.success_truth >= 0);
    m.success_truth(r.success_truth == 1);
    m.replay_transitions(r.replay_transitions);
    m.critic_steps(r.critic_steps);
    summary_->write(m);
    const auto p = coordinator_->progress();
    std::printf("[campaign %s] %d/%d %-8s episode %llu (index %d, attempt %d): %-14s steps %3d return %8.1f "
                "max k %+.2e | recent success %.2f, last evaluation %s\n",
                campaign_.name.c_str(), p.episodes_done, p.episodes_total, cp::to_string(r.phase),
                static_cast<unsigned long long>(r.episode_id), r.index, r.attempt, r.termination.c_str(), r.steps,
                r.episode_return, r.max_constraint, p.recent_success,
                p.last_eval_success < 0 ? "-" : std::to_string(p.last_eval_success).substr(0, 4).c_str());
    std::fflush(stdout);
    publish_status();
  }
  void evaluation_recorded(const cp::EvaluationRecord& e) override {
    std::printf("[campaign %s] evaluation %d after %d fine-tuning episodes: success %.2f (ground truth %.2f), "
                "mean return %.1f, largest constraint value %+.2e, %d episodes with a violation\n",
                campaign_.name.c_str(), e.evaluation, e.finetune_episodes, e.success_rate, e.success_rate_truth,
                e.mean_return, e.max_constraint, e.violation_episodes);
    std::fflush(stdout);
    write_report();
  }
  void log(const std::string& line) override { spdlog::info("{}", line); }

  void write_report() {
    try {
      campaign_report::ReportOptions o;
      o.violation_tolerance = campaign_.violation_tolerance;
      o.start_x_min = campaign_.start.x_min;
      o.start_x_max = campaign_.start.x_max;
      o.start_y_max = campaign_.start.y_max;
      o.training_window = campaign_.training_window;
      o.plot = cfg_.plot;
      const auto s = campaign_report::write_report(folder_.dir, o);
      spdlog::info("report: {}", s.markdown_path);
    } catch (const std::exception& e) {
      spdlog::error("report failed: {}", e.what());
    }
    // The report reads the whole episodes.csv; glibc keeps the freed pages (its trim threshold
    // grows with large frees), which showed as a step of up to 0.6 MB of resident memory at
    // every evaluation of the 2026-12-19 campaign. Give them back.
    malloc_trim(0);
  }

  void publish_status() {
    const auto p = coordinator_->progress();
    msgs::CampaignStatus m;
    m.header().stamp_ns(newest_stamp_);
    m.campaign_id(campaign_.name.substr(0, 63));
    m.phase(to_msg(p.phase));
    m.episodes_done(static_cast<std::uint64_t>(p.episodes_done));
    m.episodes_total(static_cast<std::uint64_t>(p.episodes_total));
    m.current_episode_id(p.current_episode_id);
    m.recent_success_rate(p.recent_success);
    m.last_eval_success_rate(p.last_eval_success);
    m.detail(p.detail.substr(0, 255));
    status_->write(m);
  }

  bool wait_for_services(const runtime::ShutdownSignal& shutdown) {
    // Volatile reliable topics lose what is written before a reader matches.
    const auto deadline = runtime::monotonic_ns() + runtime::s_to_ns(cfg_.match_timeout_s);
    while (!shutdown.requested() && runtime::monotonic_ns() < deadline) {
      if (control_->matched_readers() >= 4 && reset_->matched_readers() >= 1 && learner_cmd_->matched_readers() >= 1) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    spdlog::warn("after {} s: episode control matched {} readers (want learner, safety, estimator, simulator), reset "
                 "request {}, learner command {}; going on",
                 cfg_.match_timeout_s, control_->matched_readers(), reset_->matched_readers(), learner_cmd_->matched_readers());
    return false;
  }

  std::int64_t newest_stamp_ = 0;

 private:
  dds::ServiceContext& ctx_;
  ServiceConfig cfg_;
  cp::CampaignConfig campaign_;
  cp::RunFolder folder_;
  cp::Coordinator* coordinator_ = nullptr;
  std::unique_ptr<dds::Writer<msgs::EpisodeControl>> control_;
  std::unique_ptr<dds::Writer<msgs::ResetRequest>> reset_;
  std::unique_ptr<dds::Writer<msgs::LearnerCommand>> learner_cmd_;
  std::unique_ptr<dds::Writer<msgs::EpisodeSummary>> summary_;
  std::unique_ptr<dds::Writer<msgs::CampaignStatus>> status_;
};

int run(dds::ServiceContext& ctx, const ServiceConfig& cfg) {
  if (g_campaign_file.empty() || g_run_dir.empty()) {
    spdlog::error("--campaign and --run-dir are required");
    return 2;
  }
  cp::CampaignConfig campaign;
  try {
    campaign = cp::load_campaign_config(g_campaign_file);
  } catch (const config::ConfigError& e) {
    spdlog::error("configuration error: {}", e.what());
    return 2;
  }
  std::mutex mutex;
  Shell shell(ctx, cfg, campaign);
  cp::Coordinator coordinator(campaign, cp::RunFolder(g_run_dir), shell);
  shell.attach(&coordinator);
  spdlog::info("campaign '{}' in {}: {} plan steps, {} episodes; {} done before", campaign.name, g_run_dir,
               coordinator.plan().size(), coordinator.progress().episodes_total, coordinator.progress().episodes_done);
  const auto now = [] { return runtime::monotonic_ns(); };
  const std::string own_source = ctx.name;

  auto world = ctx.participant.create_reader(dds::topics::kWorldState, [&](const msgs::WorldState& m) {
    cp::WorldStateIn w;
    w.episode_id = m.episode_id();
    w.step = m.step();
    w.stamp_ns = m.header().stamp_ns();
    w.referee.puck_x = m.puck().x_m();
    w.referee.puck_y = m.puck().y_m();
    w.referee.puck_vx = m.puck().vx_m_s();
    w.referee.puck_vy = m.puck().vy_m_s();
    w.referee.puck_lost = m.puck_lost();
    w.referee.puck_stale = m.puck_stale();
    w.referee.mallet_x = m.mallet_position_m().x();
    w.referee.mallet_y = m.mallet_position_m().y();
    std::lock_guard<std::mutex> lock(mutex);
    shell.newest_stamp_ = std::max(shell.newest_stamp_, w.stamp_ns);
    coordinator.on_world_state(w, now());
  });
  auto actions = ctx.participant.create_reader(dds::topics::kAgentAction, [&](const msgs::AgentAction& m) {
    std::lock_guard<std::mutex> lock(mutex);
    coordinator.on_action(m.episode_id(), m.step());
  });
  auto safety = ctx.participant.create_reader(dds::topics::kSafetyStatus, [&](const msgs::SafetyStatus& m) {
    cp::SafetyIn s;
    switch (m.mode()) {
      case msgs::SAFETY_IDLE: s.mode = cp::SafetyIn::Mode::kIdle; break;
      case msgs::SAFETY_EPISODE: s.mode = cp::SafetyIn::Mode::kEpisode; break;
      case msgs::SAFETY_HOMING: s.mode = cp::SafetyIn::Mode::kHoming; break;
      case msgs::SAFETY_FAULT: s.mode = cp::SafetyIn::Mode::kFault; break;
    }
    s.episode_id = m.episode_id();
    s.max_constraint = m.max_constraint_value();
    s.values.assign(m.constraint_values().begin(), m.constraint_values().end());
    s.homed = m.iiwa_homed();
    s.fault_reason = m.fault_reason().to_string();
    std::lock_guard<std::mutex> lock(mutex);
    coordinator.on_safety(s, now());
  });
  auto reset = ctx.participant.create_reader(dds::topics::kResetStatus, [&](const msgs::ResetStatus& m) {
    cp::ResetIn r;
    r.request_id = m.request_id();
    switch (m.phase()) {
      case msgs::RESET_IDLE: r.phase = cp::ResetIn::Phase::kIdle; break;
      case msgs::RESET_DONE: r.phase = cp::ResetIn::Phase::kDone; break;
      case msgs::RESET_FAULT: r.phase = cp::ResetIn::Phase::kFault; break;
      default: r.phase = cp::ResetIn::Phase::kBusy; break;
    }
    r.fault_reason = m.fault_reason().to_string();
    r.waiting_for_operator = m.waiting_for_operator();
    r.operator_reason = m.operator_reason().to_string();
    r.have_puck = true;
    r.puck_x = m.puck_x_m();
    r.puck_y = m.puck_y_m();
    r.puck_vx = m.puck_vx_m_s();
    r.puck_vy = m.puck_vy_m_s();
    r.attempts = m.attempts();
    r.elapsed_s = m.elapsed_s();
    r.operator_calls = m.operator_calls();
    r.faults = m.faults();
    r.off_target = m.off_target();
    std::lock_guard<std::mutex> lock(mutex);
    coordinator.on_reset(r, now());
  });
  auto learner = ctx.participant.create_reader(dds::topics::kLearnerStatus, [&](const msgs::LearnerStatus& m) {
    cp::LearnerIn l;
    switch (m.state()) {
      case msgs::LEARNER_STARTING: l.state = cp::LearnerIn::State::kStarting; break;
      case msgs::LEARNER_READY: l.state = cp::LearnerIn::State::kReady; break;
      case msgs::LEARNER_ACTING: l.state = cp::LearnerIn::State::kActing; break;
      case msgs::LEARNER_UPDATING: l.state = cp::LearnerIn::State::kUpdating; break;
      case msgs::LEARNER_FAULT: l.state = cp::LearnerIn::State::kFault; break;
    }
    l.episode_id = m.episode_id();
    l.last_stored = m.last_stored_episode_id();
    l.last_updated = m.last_updated_episode_id();
    l.value_batches_done = static_cast<int>(m.value_batches_done());
    l.transitions = m.transitions_stored();
    l.critic_steps = m.critic_steps();
    l.actor_steps = m.actor_steps();
    l.alpha = m.alpha();
    l.target_entropy = m.target_entropy();
    l.critic_loss = m.critic_loss();
    l.last_return = m.last_episode_return();
    l.detail = m.detail().to_string();
    std::lock_guard<std::mutex> lock(mutex);
    coordinator.on_learner(l, now());
  });
  auto truth = ctx.participant.create_reader(dds::topics::kGroundTruth, [&](const msgs::GroundTruth& m) {
    cp::TruthIn t;
    t.stamp_ns = m.header().stamp_ns();
    t.goal_opponent = m.event() == msgs::REFEREE_GOAL_OPPONENT;
    t.puck_x = m.puck().x_m();
    t.puck_y = m.puck().y_m();
    t.puck_vx = m.puck().vx_m_s();
    t.puck_vy = m.puck().vy_m_s();
    t.puck_on_table = m.puck_on_table();
    t.event = referee_event_name(m.event());
    std::lock_guard<std::mutex> lock(mutex);
    coordinator.on_truth(t);
  });
  auto control = ctx.participant.create_reader(dds::topics::kEpisodeControl, [&](const msgs::EpisodeControl& m) {
    if (m.command() != msgs::EPISODE_CLEAR_FAULT || m.header().source().to_string() == own_source) return;
    std::lock_guard<std::mutex> lock(mutex);
    coordinator.on_operator_clear(now());
  });

  shell.wait_for_services(ctx.shutdown);
  const std::int64_t wall_start = now();
  std::int64_t plant_start = -1;
  ctx.heartbeat.set_state(msgs::SERVICE_RUNNING, "campaign " + campaign.name);
  const auto tick = std::chrono::microseconds(static_cast<int>(cfg.tick_period_s * 1e6));
  std::int64_t next_status = 0;
  cp::ProgressPhase last_phase = cp::ProgressPhase::kStarting;
  bool last_paused = false;
  while (!ctx.shutdown.wait_for(tick)) {
    std::lock_guard<std::mutex> lock(mutex);
    if (plant_start < 0 && shell.newest_stamp_ > 0) plant_start = shell.newest_stamp_;
    coordinator.tick(now());
    const auto p = coordinator.progress();
    if (now() >= next_status || p.phase != last_phase || coordinator.paused() != last_paused) {
      next_status = now() + runtime::s_to_ns(cfg.status_period_s);
      last_phase = p.phase;
      last_paused = coordinator.paused();
      shell.publish_status();
      ctx.heartbeat.set_state(coordinator.paused() ? msgs::SERVICE_DEGRADED : msgs::SERVICE_RUNNING,
                              std::string(cp::to_string(p.phase)) + " " + std::to_string(p.episodes_done) + "/" +
                                  std::to_string(p.episodes_total) + ": " + p.detail);
    }
    if (coordinator.done()) break;
  }
  if (!coordinator.done()) return 0;  // stopped by a signal: the state on disk resumes it
  {
    std::lock_guard<std::mutex> lock(mutex);
    shell.publish_status();
    shell.write_report();
  }
  // The whole pipeline's speed: plant time (the simulator's stamps) per wall second, from the
  // first world state on.
  const double plant_s = plant_start < 0 ? 0.0 : static_cast<double>(shell.newest_stamp_ - plant_start) * 1e-9;
  const double wall_s = static_cast<double>(now() - wall_start) * 1e-9;
  std::printf("[campaign %s] done: %d episodes, %llu aborted and repeated, %llu reset faults cleared, %llu referee "
              "verdicts against the ground truth (RUN/referee/); %.0f s of plant time in %.0f s: %.2f x real time; "
              "report in %s/report/report.md\n",
              campaign.name.c_str(), coordinator.progress().episodes_done,
              static_cast<unsigned long long>(coordinator.progress().aborted),
              static_cast<unsigned long long>(coordinator.progress().operator_clears),
              static_cast<unsigned long long>(coordinator.referee_disagreements()), plant_s, wall_s,
              wall_s > 0 ? plant_s / wall_s : 0.0, g_run_dir.c_str());
  std::fflush(stdout);
  // Leave the latched DONE status a moment for late readers.
  ctx.shutdown.wait_for(std::chrono::milliseconds(500));
  return 0;
}

}  // namespace airhockey::coordinator_service

int main(int argc, char** argv) {
  namespace cs = airhockey::coordinator_service;
  return airhockey::dds::run_service<cs::ServiceConfig>(
      "coordinator", argc, argv, cs::run,
      [](CLI::App& app) {
        app.add_option("--campaign", cs::g_campaign_file, "campaign file (YAML)")->required();
        app.add_option("--run-dir", cs::g_run_dir, "the campaign's folder (created; resumed if it exists)")
            ->required();
      },
      false);
}
