// airhockey-safety: ATACOM between the learner and the robot driver. A thin DDS shell around
// safety::SafetyController (common/safety): every joint state, action and episode control goes to
// the controller under one mutex; every command it returns is published on
// joint_velocity_command at once, followed by a SafetyStatus.
//
// The reset interlock: the PA10's state (in_shared_workspace) goes to the controller, which then
// lets no command move the arm (safety_controller.hpp); the status says whether the iiwa is homed
// and holding (what the reset sequencer waits for) and whether the PA10 holds it.
//
// Readers of actions and joint states check only the header here: the controller's guards see
// malformed contents (wrong size, NaN, out of range) so that they get their defined fallback and
// are counted, instead of vanishing in the DDS layer.
//
// On exit the service prints the action-to-publication latency (median / p99: DDS callback entry
// to the command writer's write() returning; the status follows it) and the ATACOM step time it
// measured on its own monotonic clock:
//   LATENCY actions=<n> median_us=<m> p99_us=<p> atacom_median_us=<a> beyond_atacom_median_us=<b>
//     beyond_atacom_p99_us=<b99> lock_median_us=<l> logic_median_us=<c> logic_p99_us=<c99>
//     write_median_us=<w> write_p99_us=<w99>
//   (lock: waiting for the mutex; logic: the controller without the ATACOM step; write: the
//   command writer's write())
// and the command timing the action path predicts with (identified on line, or the assumption):
//   TIMING identified=<0|1> latency_ms=<L> lag_ms=<tau> fit_latency_ms=<..> fit_lag_ms=<..>
//     contrast=<c> informative=<joint states that carried timing information>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <mutex>
#include <vector>

#include "dds/service.hpp"
#include "runtime/time.hpp"
#include "safety/safety_controller.hpp"

namespace airhockey::safety_service {

struct ServiceConfig {
  std::optional<int> domain_id;
  safety::SafetyConfig safety;
  double wall_check_period_s = 0.005;  ///< how often the joint-state watchdog looks [s]
};

void read_config(config::Node& n, ServiceConfig& c) {
  n.optional("domain_id", c.domain_id, config::Range{0, 232});
  n.optional("wall_check_period_s", c.wall_check_period_s, config::Range{1e-4, 1.0});
  safety::read_config(n, c.safety);
}

bool header_ok(const msgs::MessageHeader& h, std::string& why) {
  if (h.stamp_ns() < 0) return why = "header.stamp_ns is negative", false;
  if (h.source().size() == 0) return why = "header.source is empty", false;
  if (h.seq() == 0) return why = "header.seq is 0", false;
  return true;
}

msgs::SafetyMode to_msg(safety::Mode m) {
  switch (m) {
    case safety::Mode::idle: return msgs::SAFETY_IDLE;
    case safety::Mode::episode: return msgs::SAFETY_EPISODE;
    case safety::Mode::homing: return msgs::SAFETY_HOMING;
    case safety::Mode::fault: return msgs::SAFETY_FAULT;
  }
  return msgs::SAFETY_FAULT;
}

msgs::SafetyFallback to_msg(safety::Fallback f) {
  switch (f) {
    case safety::Fallback::none: return msgs::FALLBACK_NONE;
    case safety::Fallback::zero_tangent: return msgs::FALLBACK_ZERO_TANGENT;
    case safety::Fallback::hold: return msgs::FALLBACK_HOLD;
    case safety::Fallback::stop: return msgs::FALLBACK_STOP;
  }
  return msgs::FALLBACK_STOP;
}

class SafetyNode {
 public:
  SafetyNode(dds::ServiceContext& ctx, const ServiceConfig& cfg) : ctx_(ctx), controller_(cfg.safety) {
    cfg_timeout_ = cfg.safety.guards.joint_state_timeout_wall_s;
    // The latency figures of the last kLatencyWindow actions, in rings allocated (and touched) here,
    // so that the service's memory stays flat over a campaign of any length.
    for (auto* v : {&latency_ns_, &atacom_ns_, &lock_ns_, &controller_ns_, &write_ns_}) v->assign(kLatencyWindow, 0);
    command_writer_ = ctx.participant.create_writer(dds::topics::kJointVelocityCommand);
    status_writer_ = ctx.participant.create_writer(dds::topics::kSafetyStatus);
    control_reader_ = ctx.participant.create_reader(dds::topics::kEpisodeControl,
        [this](const msgs::EpisodeControl& m) { on_control(m); });
    joint_reader_ = ctx.participant.create_reader(
        dds::topics::kJointState, [this](const msgs::JointState& m) { on_joint_state(m); },
        [](const msgs::JointState& m, std::string& why) { return header_ok(m.header(), why); });
    action_reader_ = ctx.participant.create_reader(
        dds::topics::kAgentAction, [this](const msgs::AgentAction& m) { on_action(m); },
        [](const msgs::AgentAction& m, std::string& why) { return header_ok(m.header(), why); });
    pa10_reader_ = ctx.participant.create_reader(dds::topics::kPa10State,
        [this](const msgs::Pa10State& m) { on_pa10_state(m); });
  }

  void on_pa10_state(const msgs::Pa10State& m) {
    std::lock_guard<std::mutex> lock(mutex_);
    const bool before = controller_.status().pa10_in_workspace;
    controller_.on_pa10_state(m.in_shared_workspace());
    if (before != m.in_shared_workspace()) {
      spdlog::info("PA10 {} the shared workspace{}", m.in_shared_workspace() ? "in" : "out of",
                   m.in_shared_workspace() ? ": the arm is held" : "");
      publish_status();
    }
  }

  void on_joint_state(const msgs::JointState& m) {
    safety::JointStateInput js;
    js.stamp_ns = m.header().stamp_ns();
    js.position = m.position_rad();
    js.velocity = m.velocity_rad_s();
    std::lock_guard<std::mutex> lock(mutex_);
    publish(controller_.on_joint_state(js, runtime::monotonic_ns()));
  }

  void on_action(const msgs::AgentAction& m) {
    const std::int64_t arrival = runtime::monotonic_ns();
    safety::ActionInput a;
    a.stamp_ns = m.header().stamp_ns();
    a.episode_id = m.episode_id();
    a.step = m.step();
    a.data = m.action().data();
    a.size = m.action().size();
    std::lock_guard<std::mutex> lock(mutex_);
    const std::int64_t locked = runtime::monotonic_ns();
    const safety::Command c = controller_.on_action(a, arrival);
    const std::int64_t computed = runtime::monotonic_ns();
    std::int64_t published = 0;
    if (publish(c, &published)) {
      const std::size_t at = latency_count_++ % kLatencyWindow;
      latency_ns_[at] = published - arrival;
      atacom_ns_[at] = controller_.status().compute_ns;
      lock_ns_[at] = locked - arrival;
      controller_ns_[at] = computed - locked;
      write_ns_[at] = published - computed;
    }
  }

  void on_control(const msgs::EpisodeControl& m) {
    safety::EpisodeCommand c = safety::EpisodeCommand::start;
    switch (m.command()) {
      case msgs::EPISODE_START: c = safety::EpisodeCommand::start; break;
      case msgs::EPISODE_STOP: c = safety::EpisodeCommand::stop; break;
      case msgs::EPISODE_ABORT: c = safety::EpisodeCommand::abort; break;
      case msgs::EPISODE_HOME: c = safety::EpisodeCommand::home; break;
      case msgs::EPISODE_CLEAR_FAULT: c = safety::EpisodeCommand::clear_fault; break;
    }
    std::lock_guard<std::mutex> lock(mutex_);
    const auto before = controller_.status().mode;
    publish(controller_.on_episode_control(c, m.episode_id()));
    spdlog::info("episode control {} for episode {}: {} -> {}", static_cast<int>(m.command()), m.episode_id(),
                 safety::to_string(before), safety::to_string(controller_.status().mode));
    publish_status();  // the mode change is visible at once
  }

  void on_wall_clock() {
    std::lock_guard<std::mutex> lock(mutex_);
    const auto c = controller_.on_wall_clock(runtime::monotonic_ns());
    if (c.publish) spdlog::debug("no joint state for {} s: hold", cfg_timeout_);
    publish(c);
    const auto& st = controller_.status();
    if (st.mode == safety::Mode::fault && !fault_logged_) {
      spdlog::error("fault latched: {}", st.fault_reason);
      fault_logged_ = true;
    }
    if (st.mode != safety::Mode::fault) fault_logged_ = false;
  }

  void update_heartbeat() {
    std::lock_guard<std::mutex> lock(mutex_);
    const auto& st = controller_.status();
    std::string detail = std::string("mode ") + safety::to_string(st.mode) + ", violations " +
                         std::to_string(st.violations_total) + ", commands " + std::to_string(st.commands);
    if (st.pa10_in_workspace) detail += ", PA10 in the workspace: held";
    if (const auto rejected = pa10_reader_->counters().rejected.load()) detail += ", PA10 states rejected " + std::to_string(rejected);
    if (st.mode == safety::Mode::fault) detail += ", fault: " + st.fault_reason;
    ctx_.heartbeat.set_state(st.mode == safety::Mode::fault ? msgs::SERVICE_DEGRADED : msgs::SERVICE_RUNNING,
                             detail.substr(0, 250));
  }

  void print_latency() {
    std::lock_guard<std::mutex> lock(mutex_);
    auto pct = [](std::vector<std::int64_t> v, double p) {
      if (v.empty()) return 0.0;
      std::sort(v.begin(), v.end());
      return static_cast<double>(v[std::min(v.size() - 1, static_cast<std::size_t>(p * static_cast<double>(v.size())))]) * 1e-3;
    };
    // The filled part of the rings: the last min(count, window) actions.
    const auto n = static_cast<std::ptrdiff_t>(std::min<std::size_t>(latency_count_, kLatencyWindow));
    const std::vector<std::int64_t> latency(latency_ns_.begin(), latency_ns_.begin() + n),
        atacom(atacom_ns_.begin(), atacom_ns_.begin() + n), lock_wait(lock_ns_.begin(), lock_ns_.begin() + n),
        controller(controller_ns_.begin(), controller_ns_.begin() + n), write(write_ns_.begin(), write_ns_.begin() + n);
    std::vector<std::int64_t> beyond(latency.size());
    for (std::size_t i = 0; i < latency.size(); ++i) beyond[i] = latency[i] - atacom[i];
    std::vector<std::int64_t> logic(controller.size());
    for (std::size_t i = 0; i < controller.size(); ++i) logic[i] = controller[i] - atacom[i];
    std::printf("LATENCY actions=%zu actions_total=%llu median_us=%.2f p99_us=%.2f atacom_median_us=%.2f beyond_atacom_median_us=%.2f "
                "beyond_atacom_p99_us=%.2f lock_median_us=%.2f logic_median_us=%.2f logic_p99_us=%.2f "
                "write_median_us=%.2f write_p99_us=%.2f\n",
                latency.size(), static_cast<unsigned long long>(latency_count_), pct(latency, 0.5), pct(latency, 0.99),
                pct(atacom, 0.5), pct(beyond, 0.5), pct(beyond, 0.99), pct(lock_wait, 0.5), pct(logic, 0.5),
                pct(logic, 0.99), pct(write, 0.5), pct(write, 0.99));
    const auto& g = controller_.status().guards;
    std::printf("GUARDS");
    for (int i = 0; i < safety::kNumGuards; ++i)
      std::printf(" %s=%llu", safety::to_string(static_cast<safety::Guard>(i)), static_cast<unsigned long long>(g[static_cast<std::size_t>(i)]));
    std::printf(" pa10_interlock_holds=%llu actions_expired=%llu stop_commands_at_once=%llu\n",
                static_cast<unsigned long long>(controller_.status().pa10_interlock_holds),
                static_cast<unsigned long long>(controller_.status().actions_expired),
                static_cast<unsigned long long>(controller_.status().stop_commands_at_once));
    const auto& st = controller_.status();
    std::printf("TIMING identified=%d latency_ms=%.3f lag_ms=%.3f fit_latency_ms=%.3f fit_lag_ms=%.3f contrast=%.3f "
                "informative=%llu\n",
                st.timing_identified ? 1 : 0, st.command_latency_s * 1e3, st.tracking_lag_s * 1e3,
                st.timing.latency_s * 1e3, st.timing.tracking_lag_s * 1e3, st.timing.contrast,
                static_cast<unsigned long long>(st.timing.informative_samples));
    std::fflush(stdout);
  }

 private:
  /// Publishes the command, then the status; `published` gets the time the command's write()
  /// returned.
  bool publish(const safety::Command& c, std::int64_t* published = nullptr) {
    if (!c.publish) return false;
    cmd_.header().stamp_ns(c.stamp_ns);
    cmd_.episode_id(c.episode_id);
    cmd_.step(c.step);
    cmd_.velocity_rad_s(c.velocity);
    cmd_.period_s(c.period_s);
    command_writer_->write(cmd_);
    if (published) *published = runtime::monotonic_ns();
    publish_status();
    return true;
  }

  void publish_status() {
    const auto& st = controller_.status();
    status_.header().stamp_ns(std::max<std::int64_t>(0, controller_.status().have_joint_state ? last_stamp() : 0));
    status_.mode(to_msg(st.mode));
    status_.fallback(to_msg(st.fallback));
    status_.episode_id(st.episode_id);
    status_.step(st.step);
    status_.constraint_values().assign(st.constraint_values.begin(), st.constraint_values.end());
    status_.max_constraint_value(st.max_constraint_episode > -1e8 ? st.max_constraint_episode : st.max_constraint_current);
    status_.violations_episode(st.violations_episode);
    status_.violations_total(st.violations_total);
    auto& g = status_.guards();
    g.late_action(st.guards[0]);
    g.malformed_action(st.guards[1]);
    g.unknown_episode(st.guards[2]);
    g.out_of_order(st.guards[3]);
    g.stale_joint_state(st.guards[4]);
    g.malformed_joint_state(st.guards[5]);
    g.constraint_violation(st.guards[6]);
    g.rank_deficient(st.guards[7]);
    status_.compute_ns(st.compute_ns);
    status_.fault_reason(st.fault_reason.substr(0, 250));
    status_.iiwa_homed(controller_.homed_and_holding());
    status_.pa10_in_workspace(st.pa10_in_workspace);
    status_.pa10_interlock_holds(st.pa10_interlock_holds);
    status_.command_latency_s(st.command_latency_s);
    status_.tracking_lag_s(st.tracking_lag_s);
    status_.timing_identified(st.timing_identified);
    status_.timing_contrast(std::isfinite(st.timing.contrast) ? std::min(st.timing.contrast, 1e6) : 1e6);
    status_writer_->write(status_);
  }
  std::int64_t last_stamp() const { return cmd_.header().stamp_ns(); }

  dds::ServiceContext& ctx_;
  std::mutex mutex_;
  safety::SafetyController controller_;
  msgs::JointVelocityCommand cmd_;
  msgs::SafetyStatus status_;
  static constexpr std::size_t kLatencyWindow = 1 << 16;  ///< actions in the LATENCY figures
  std::vector<std::int64_t> latency_ns_, atacom_ns_, lock_ns_, controller_ns_, write_ns_;
  std::uint64_t latency_count_ = 0;  ///< actions published since start
  bool fault_logged_ = false;
  double cfg_timeout_ = 0.0;
  std::unique_ptr<dds::Writer<msgs::JointVelocityCommand>> command_writer_;
  std::unique_ptr<dds::Writer<msgs::SafetyStatus>> status_writer_;
  std::unique_ptr<dds::Reader<msgs::EpisodeControl>> control_reader_;
  std::unique_ptr<dds::Reader<msgs::JointState>> joint_reader_;
  std::unique_ptr<dds::Reader<msgs::AgentAction>> action_reader_;
  std::unique_ptr<dds::Reader<msgs::Pa10State>> pa10_reader_;
};

int run(dds::ServiceContext& ctx, const ServiceConfig& cfg) {
  auto node = std::make_unique<SafetyNode>(ctx, cfg);
  ctx.heartbeat.set_state(msgs::SERVICE_RUNNING, "mode idle");
  spdlog::info("safety ready: nominal velocity limit x{}, r_u {}, action timeout {} s",
               cfg.safety.nominal.velocity_limit_scale, cfg.safety.action_filter_ratio,
               cfg.safety.guards.action_timeout_s);
  std::printf("READY\n");
  std::fflush(stdout);
  const auto period = std::chrono::nanoseconds(runtime::s_to_ns(cfg.wall_check_period_s));
  std::int64_t next_heartbeat = 0;
  while (!ctx.shutdown.wait_for(period)) {
    node->on_wall_clock();
    const std::int64_t now = runtime::monotonic_ns();
    if (now >= next_heartbeat) {
      node->update_heartbeat();
      next_heartbeat = now + runtime::kNsPerSecond / 2;
    }
  }
  node->print_latency();
  return 0;
}

}  // namespace airhockey::safety_service

int main(int argc, char** argv) {
  return airhockey::dds::run_service<airhockey::safety_service::ServiceConfig>("safety", argc, argv,
                                                                             airhockey::safety_service::run);
}
