// airhockey-reset: the PA10 reset sequencer between episodes. A thin DDS shell around
// reset_sequencer::ResetSequencer (common/reset_sequencer):
//
//   airhockey-reset --config configs/reset/reset.yaml [common service options]
//
// Subscribes to the reset requests (coordinator), the PA10's state (its driver, or the simulator),
// the safety service's status (iiwa_homed: homed and holding) and the estimator's puck state; every
// sample was validated by the DDS layer (finite numbers, enum ranges, headers), rejections are
// counted and shown in the heartbeat. EPISODE_CLEAR_FAULT on the episode control is the operator's
// command: it clears a latched fault (the interrupted request restarts) or confirms that the
// operator put the puck back. Every sample is handed to the sequencer under one mutex with "now"
// = the newest stamp received from the PA10, the safety service or the estimator (the plant's
// clock); what it returns is published at once: a Pa10Command, and the ResetStatus on every change
// (latched, so a late joiner sees the current one).
//
// The one guard that cannot use stamps: while a request runs, no PA10 state for
// pa10_state_timeout_wall_s of wall time (the PA10 driver or the simulator stopped, so the stamps
// stopped too) latches a fault.
//
// With a state folder (`state_dir`, or --state-dir: a campaign gives RUN/reset), what the drift
// map learned (where the table drifts a free puck, where placed pucks slid) is written to
// STATE/drift_map.txt whenever it changed (at most twice a second, whole or not at all) and read
// back at start, so that a restarted service places pucks as well as before. A file it refuses
// (another grid, a damaged line) is logged with its reason and the map starts empty.
#include <chrono>
#include <cstdio>
#include <mutex>

#include <filesystem>

#include "dds/service.hpp"
#include "reset_sequencer/reset_sequencer.hpp"
#include "runtime/durable_file.hpp"
#include "runtime/time.hpp"

namespace airhockey::reset_service {

using config::Range;
namespace rs = reset_sequencer;

struct ServiceConfig {
  std::optional<int> domain_id;
  rs::ResetConfig sequencer;
  double pa10_state_timeout_wall_s = 2.0;  ///< wall time without a PA10 state during a request: fault
  double report_period_s = 10.0;           ///< a status line in the log this often (wall)
  /// Folder of the drift map file (drift_map.txt) kept across restarts; empty: not kept.
  /// Relative to the working folder; --state-dir overrides it.
  std::string state_dir;
};

std::string g_state_dir;  // --state-dir

// "homing_robot 2.10 s, waiting_puck_rest 4.02 s, ...": the request's plant time by phase.
std::string phase_times(const rs::Status& st) {
  std::string out;
  char buf[64];
  for (std::size_t i = 0; i < rs::kNumPhases; ++i) {
    if (st.phase_s[i] <= 0.0) continue;
    std::snprintf(buf, sizeof(buf), "%s%s %.2f s", out.empty() ? "" : ", ", rs::to_string(static_cast<rs::Phase>(i)),
                  st.phase_s[i]);
    out += buf;
  }
  return out;
}

void read_config(config::Node& n, ServiceConfig& c) {
  n.optional("domain_id", c.domain_id, Range{0, 232});
  n.optional("sequencer", c.sequencer);
  n.optional("pa10_state_timeout_wall_s", c.pa10_state_timeout_wall_s, Range{0.05, 600.0});
  n.optional("report_period_s", c.report_period_s, Range{0.5, 3600.0});
  n.optional("state_dir", c.state_dir);
}

msgs::ResetPhase to_msg(rs::Phase p) {
  switch (p) {
    case rs::Phase::idle: return msgs::RESET_IDLE;
    case rs::Phase::homing_robot: return msgs::RESET_HOMING_ROBOT;
    case rs::Phase::waiting_puck_rest: return msgs::RESET_WAITING_PUCK_REST;
    case rs::Phase::picking: return msgs::RESET_PICKING;
    case rs::Phase::placing: return msgs::RESET_PLACING;
    case rs::Phase::retracting: return msgs::RESET_RETRACTING;
    case rs::Phase::verifying: return msgs::RESET_VERIFYING;
    case rs::Phase::done: return msgs::RESET_DONE;
    case rs::Phase::fault: return msgs::RESET_FAULT;
  }
  return msgs::RESET_FAULT;
}

rs::Pa10Phase from_msg(msgs::Pa10Phase p) {
  switch (p) {
    case msgs::PA10_IDLE: return rs::Pa10Phase::idle;
    case msgs::PA10_MOVING_TO_PICK: return rs::Pa10Phase::moving_to_pick;
    case msgs::PA10_PICKING: return rs::Pa10Phase::picking;
    case msgs::PA10_CARRYING: return rs::Pa10Phase::carrying;
    case msgs::PA10_PLACING: return rs::Pa10Phase::placing;
    case msgs::PA10_RETRACTING: return rs::Pa10Phase::retracting;
    case msgs::PA10_FAULT: return rs::Pa10Phase::fault;
  }
  return rs::Pa10Phase::fault;
}

msgs::Pa10CommandKind to_msg(rs::Pa10CommandKind k) {
  switch (k) {
    case rs::Pa10CommandKind::pick_and_place: return msgs::PA10_PICK_AND_PLACE;
    case rs::Pa10CommandKind::retract: return msgs::PA10_RETRACT;
    case rs::Pa10CommandKind::clear_fault: return msgs::PA10_CLEAR_FAULT;
  }
  return msgs::PA10_RETRACT;
}

const char* kind_name(rs::Pa10CommandKind k) {
  switch (k) {
    case rs::Pa10CommandKind::pick_and_place: return "PICK_AND_PLACE";
    case rs::Pa10CommandKind::retract: return "RETRACT";
    case rs::Pa10CommandKind::clear_fault: return "CLEAR_FAULT";
  }
  return "?";
}

class ResetNode {
 public:
  ResetNode(dds::ServiceContext& ctx, const ServiceConfig& cfg)
      : ctx_(ctx),
        cfg_(cfg),
        // Command ids unique per run: a PA10 state from before a restart never echoes one of ours.
        sequencer_(cfg.sequencer, static_cast<std::uint64_t>(std::chrono::duration_cast<std::chrono::milliseconds>(
                                                                  std::chrono::system_clock::now().time_since_epoch())
                                                                  .count()) *
                                      1000) {
    command_writer_ = ctx.participant.create_writer(dds::topics::kPa10Command);
    status_writer_ = ctx.participant.create_writer(dds::topics::kResetStatus);
    request_reader_ = ctx.participant.create_reader(dds::topics::kResetRequest, [this](const msgs::ResetRequest& m) {
      std::lock_guard<std::mutex> lock(mutex_);
      spdlog::info("request {} (episode {}): puck to ({:.3f}, {:.3f}) m within {:.3f} m", m.request_id(), m.episode_id(),
                   m.puck_x_m(), m.puck_y_m(), m.tolerance_m());
      sequencer_.request(rs::Request{m.request_id(), m.episode_id(), m.puck_x_m(), m.puck_y_m(), m.tolerance_m()});
      step();
    });
    pa10_reader_ = ctx.participant.create_reader(dds::topics::kPa10State, [this](const msgs::Pa10State& m) {
      std::lock_guard<std::mutex> lock(mutex_);
      auto& p = obs_.pa10;
      p.valid = true;
      p.stamp_ns = m.header().stamp_ns();
      p.command_id = m.command_id();
      p.phase = from_msg(m.phase());
      p.in_shared_workspace = m.in_shared_workspace();
      p.holding_puck = m.holding_puck();
      p.failed_picks = m.failed_picks();
      p.fault_reason = m.fault_reason().to_string();
      last_pa10_wall_ns_ = runtime::monotonic_ns();
      advance(p.stamp_ns);
      step();
    });
    safety_reader_ = ctx.participant.create_reader(dds::topics::kSafetyStatus, [this](const msgs::SafetyStatus& m) {
      std::lock_guard<std::mutex> lock(mutex_);
      obs_.safety.valid = true;
      obs_.safety.stamp_ns = m.header().stamp_ns();
      obs_.safety.homed_and_holding = m.iiwa_homed() && m.mode() == msgs::SAFETY_IDLE;
      advance(obs_.safety.stamp_ns);
      step();
    });
    puck_reader_ = ctx.participant.create_reader(dds::topics::kPuckState, [this](const msgs::PuckState& m) {
      std::lock_guard<std::mutex> lock(mutex_);
      auto& p = obs_.puck;
      p.valid = true;
      p.stamp_ns = m.header().stamp_ns();
      p.tracking = m.status() == msgs::TRACK_TRACKING;
      p.x = m.puck().x_m();
      p.y = m.puck().y_m();
      p.vx = m.puck().vx_m_s();
      p.vy = m.puck().vy_m_s();
      advance(p.stamp_ns);
      step();
    });
    control_reader_ = ctx.participant.create_reader(dds::topics::kEpisodeControl, [this](const msgs::EpisodeControl& m) {
      if (m.command() != msgs::EPISODE_CLEAR_FAULT) return;
      std::lock_guard<std::mutex> lock(mutex_);
      spdlog::info("operator command (EPISODE_CLEAR_FAULT) in phase {}", rs::to_string(sequencer_.status().phase));
      sequencer_.operator_command();
      step();
    });
    std::lock_guard<std::mutex> lock(mutex_);
    restore_drift_map();
    publish_status();  // the latched state exists from the start
  }

  /// Writes the drift map when it changed since the last write (main thread; the file I/O outside
  /// the mutex). A failed write is logged and counted, and tried again next time.
  void save_drift_map() {
    if (cfg_.state_dir.empty()) return;
    std::string text;
    std::uint64_t revision = 0;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      revision = sequencer_.drift_map().revision();
      if (revision == saved_revision_) return;
      text = sequencer_.drift_map().to_text();
    }
    try {
      std::filesystem::create_directories(cfg_.state_dir);
      runtime::write_file_durably(drift_map_path(), text);
      saved_revision_ = revision;
    } catch (const std::exception& e) {
      ++drift_map_write_errors_;
      spdlog::warn("drift map not kept: {}", e.what());
    }
  }

  /// The wall-clock guard and the heartbeat (main thread).
  void on_wall_clock() {
    std::lock_guard<std::mutex> lock(mutex_);
    const auto phase = sequencer_.status().phase;
    const bool running = phase != rs::Phase::idle && phase != rs::Phase::done && phase != rs::Phase::fault;
    if (running && runtime::monotonic_ns() - last_pa10_wall_ns_ > runtime::s_to_ns(cfg_.pa10_state_timeout_wall_s)) {
      char why[96];
      std::snprintf(why, sizeof why, "no PA10 state for %.1f s of wall time", cfg_.pa10_state_timeout_wall_s);
      sequencer_.latch_fault(why);
      step();
    }
  }

  std::string detail(bool& degraded) {
    std::lock_guard<std::mutex> lock(mutex_);
    const auto& st = sequencer_.status();
    const auto& c = st.counters;
    std::string d = std::string("phase ") + rs::to_string(st.phase) + ", request " + std::to_string(st.request_id) +
                    ", attempts " + std::to_string(st.attempts) + "; done " + std::to_string(c.done) + ", faults " +
                    std::to_string(c.faults) + ", retries " + std::to_string(c.retries) + ", interlock waits " +
                    std::to_string(c.interlock_waits) + ", interlock aborts " + std::to_string(c.interlock_aborts) +
                    ", operator calls " + std::to_string(c.operator_calls);
    const std::uint64_t rejected = request_reader_->counters().rejected + pa10_reader_->counters().rejected +
                                   safety_reader_->counters().rejected + puck_reader_->counters().rejected +
                                   control_reader_->counters().rejected;
    if (rejected) d += "; " + std::to_string(rejected) + " malformed messages";
    if (drift_map_write_errors_) d += "; drift map write errors " + std::to_string(drift_map_write_errors_);
    if (st.waiting_for_operator) d += "; waiting for the operator: " + st.operator_reason;
    if (st.phase == rs::Phase::fault) d += "; fault: " + st.fault_reason;
    degraded = rejected > 0 || st.phase == rs::Phase::fault || drift_map_write_errors_ > 0;
    return d.substr(0, 250);
  }

 private:
  void advance(std::int64_t stamp_ns) { now_ns_ = std::max(now_ns_, stamp_ns); }

  std::string drift_map_path() const { return (std::filesystem::path(cfg_.state_dir) / "drift_map.txt").string(); }

  /// At start (mutex held): what an earlier run learned, if its file is there and acceptable.
  void restore_drift_map() {
    if (cfg_.state_dir.empty()) return;
    const std::string path = drift_map_path();
    try {
      const auto text = runtime::read_file_if_exists(path);
      if (!text) {
        spdlog::info("drift map: {} not there yet, starting empty", path);
        return;
      }
      std::string why;
      if (sequencer_.restore_drift_map(*text, why)) {
        saved_revision_ = sequencer_.drift_map().revision();
        spdlog::info("drift map restored from {}", path);
      } else {
        spdlog::warn("drift map: {} refused ({}), starting empty", path, why);
      }
    } catch (const std::exception& e) {
      spdlog::warn("drift map: {}, starting empty", e.what());
    }
  }

  /// Runs the sequencer and publishes what it returns (mutex held).
  void step() {
    const rs::Output out = sequencer_.update(now_ns_, obs_);
    if (out.command) {
      const auto& o = *out.command;
      cmd_.header().stamp_ns(now_ns_);
      cmd_.command_id(o.command_id);
      cmd_.kind(to_msg(o.kind));
      cmd_.pick_x_m(o.pick_x);
      cmd_.pick_y_m(o.pick_y);
      cmd_.place_x_m(o.place_x);
      cmd_.place_y_m(o.place_y);
      command_writer_->write(cmd_);
      spdlog::info("PA10 {} (command {}): pick ({:.3f}, {:.3f}) place ({:.3f}, {:.3f})", kind_name(o.kind), o.command_id,
                   o.pick_x, o.pick_y, o.place_x, o.place_y);
    }
    if (out.status_changed) publish_status();
  }

  void publish_status() {
    const auto& st = sequencer_.status();
    status_.header().stamp_ns(now_ns_);
    status_.request_id(st.request_id);
    status_.phase(to_msg(st.phase));
    status_.attempts(st.attempts);
    status_.puck_x_m(st.puck_x);
    status_.puck_y_m(st.puck_y);
    status_.fault_reason(st.fault_reason.substr(0, 250));
    status_.waiting_for_operator(st.waiting_for_operator);
    status_.operator_reason(st.operator_reason.substr(0, 250));
    status_.elapsed_s(st.elapsed_s);
    status_.operator_calls(st.request_operator_calls);
    status_.faults(st.request_faults);
    status_.off_target(st.off_target);
    status_.puck_vx_m_s(st.puck_vx);
    status_.puck_vy_m_s(st.puck_vy);
    status_writer_->write(status_);
    if (st.phase == rs::Phase::fault)
      spdlog::error("request {}: fault: {}", st.request_id, st.fault_reason);
    else if (st.phase == rs::Phase::done)
      spdlog::info("request {}: done (attempt {}) in {:.2f} s of plant time{}: {}", st.request_id, st.attempts,
                   st.elapsed_s, st.off_target ? ", off target" : "", phase_times(st));
    else
      spdlog::info("request {}: {} (attempt {}){}{}", st.request_id, rs::to_string(st.phase), st.attempts,
                   st.waiting_for_operator ? ", waiting for the operator: " : "", st.operator_reason);
  }

  dds::ServiceContext& ctx_;
  ServiceConfig cfg_;
  std::mutex mutex_;
  rs::ResetSequencer sequencer_;
  rs::Observations obs_;
  std::int64_t now_ns_ = 0;
  std::int64_t last_pa10_wall_ns_ = runtime::monotonic_ns();
  msgs::Pa10Command cmd_;
  msgs::ResetStatus status_;
  std::unique_ptr<dds::Writer<msgs::Pa10Command>> command_writer_;
  std::unique_ptr<dds::Writer<msgs::ResetStatus>> status_writer_;
  std::unique_ptr<dds::Reader<msgs::ResetRequest>> request_reader_;
  std::unique_ptr<dds::Reader<msgs::Pa10State>> pa10_reader_;
  std::unique_ptr<dds::Reader<msgs::SafetyStatus>> safety_reader_;
  std::unique_ptr<dds::Reader<msgs::PuckState>> puck_reader_;
  std::unique_ptr<dds::Reader<msgs::EpisodeControl>> control_reader_;
  std::uint64_t saved_revision_ = 0;         // the drift map's revision last written
  std::uint64_t drift_map_write_errors_ = 0;  // main thread only
};

int run(dds::ServiceContext& ctx, const ServiceConfig& cfg) {
  auto node = std::make_unique<ResetNode>(ctx, cfg);
  ctx.heartbeat.set_state(msgs::SERVICE_RUNNING, "phase idle");
  spdlog::info("reset sequencer ready: operator {}, {} attempts per request", cfg.sequencer.operator_mode,
               cfg.sequencer.max_attempts);
  std::printf("READY\n");
  std::fflush(stdout);
  std::int64_t next_heartbeat = 0;
  std::int64_t next_report = runtime::monotonic_ns() + runtime::s_to_ns(cfg.report_period_s);
  while (!ctx.shutdown.wait_for(std::chrono::milliseconds(50))) {
    node->on_wall_clock();
    const std::int64_t now = runtime::monotonic_ns();
    if (now >= next_heartbeat) {
      node->save_drift_map();
      bool degraded = false;
      const std::string d = node->detail(degraded);
      ctx.heartbeat.set_state(degraded ? msgs::SERVICE_DEGRADED : msgs::SERVICE_RUNNING, d);
      next_heartbeat = now + runtime::kNsPerSecond / 2;
      if (now >= next_report) {
        spdlog::info("{}", d);
        next_report = now + runtime::s_to_ns(cfg.report_period_s);
      }
    }
  }
  node->save_drift_map();
  bool degraded = false;
  spdlog::info("final: {}", node->detail(degraded));
  return 0;
}

}  // namespace airhockey::reset_service

int main(int argc, char** argv) {
  namespace rsv = airhockey::reset_service;
  return airhockey::dds::run_service<rsv::ServiceConfig>(
      "reset", argc, argv,
      [](airhockey::dds::ServiceContext& ctx, rsv::ServiceConfig cfg) {
        if (!rsv::g_state_dir.empty()) cfg.state_dir = rsv::g_state_dir;
        return rsv::run(ctx, cfg);
      },
      [](CLI::App& app) {
        app.add_option("--state-dir", rsv::g_state_dir,
                       "folder of drift_map.txt, kept across restarts (overrides the config's state_dir)");
      });
}
