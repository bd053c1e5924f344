// airhockey-learner: the episodic SAC learner (learner::EpisodicLearner, common/learner) over DDS.
//
//   airhockey-learner --config configs/learner/learner.yaml [--state-dir DIR] [common options]
//
// Subscribes to the world state (the estimator), the episode control (START / STOP / ABORT from the
// coordinator) and the learner command (value-function pre-training); publishes one AgentAction per
// world state of the running episode, stamped with the world state's stamp, and the LearnerStatus
// (latched; on every change and once per second).
//  - During an episode it only acts, in the DDS callback: world state arrival to action write is
//    measured (act_latency_median_us / p99 in the status; bench/learner).
//  - STOP: the transitions up to the STOP's final step go to the replay file, then, for a training
//    episode, an update batch of as many gradient steps in the worker thread (the reset runs
//    meanwhile), then the checkpoint; the status says when (last_updated_episode_id).
//  - ABORT: the episode's transitions are dropped and counted.
//  - At start-up: the state folder's checkpoint (or the initial policy), the replay file, the
//    update batches a crash left undone, and a world state received, the episode control reader
//    and the action writer matched, before it reports READY.
//  - A world state that never arrives (best effort) costs the transitions touching it: counted
//    as lost (log, heartbeat, the ledger's pending line), never bridged.
#include <algorithm>
#include <atomic>
#include <cstdio>
#include <condition_variable>
#include <deque>
#include <mutex>
#include <thread>

#include "dds/service.hpp"
#include "learner/episodic_learner.hpp"
#include "runtime/time.hpp"

namespace airhockey::learner_service {

using config::Range;

struct ServiceConfig {
  std::optional<int> domain_id;
  learner::LearnerConfig learner;
  double status_period_s = 1.0;  ///< the status at least this often [wall s]
};

void read_config(config::Node& n, ServiceConfig& c) {
  n.optional("domain_id", c.domain_id, Range{0, 232});
  n.optional("status_period_s", c.status_period_s, Range{0.05, 60.0});
  learner::read_config(n, c.learner);
}

learner::EpisodeKind kind_of(msgs::EpisodeKind k) {
  switch (k) {
    case msgs::EPISODE_TRAIN: return learner::EpisodeKind::kTrain;
    case msgs::EPISODE_COLLECT: return learner::EpisodeKind::kCollect;
    case msgs::EPISODE_EVAL: return learner::EpisodeKind::kEval;
  }
  return learner::EpisodeKind::kEval;
}

bool absorbing(msgs::Termination t) {
  return t != msgs::TERMINATION_NONE && t != msgs::TERMINATION_HORIZON && t != msgs::TERMINATION_FAULT;
}

class LearnerService {
 public:
  LearnerService(dds::ServiceContext& ctx, const ServiceConfig& cfg) : ctx_(ctx), cfg_(cfg) {
    status_writer_ = ctx.participant.create_writer(dds::topics::kLearnerStatus);
    publish_status_locked(msgs::LEARNER_STARTING, "loading " + cfg.learner.state_dir);
    learner_ = std::make_unique<learner::EpisodicLearner>(cfg.learner);
    spdlog::info("state {}: {} episodes / {} transitions in the replay, {} value batches done, {} update batches to redo",
                 cfg.learner.state_dir, learner_->episodes_stored(), learner_->transitions_stored(),
                 learner_->value_batches_done(), learner_->pending_updates().size());
    action_writer_ = ctx.participant.create_writer(dds::topics::kAgentAction);
    control_reader_ = ctx.participant.create_reader(dds::topics::kEpisodeControl,
                                                    [this](const msgs::EpisodeControl& m) { on_control(m); });
    command_reader_ = ctx.participant.create_reader(dds::topics::kLearnerCommand, [this](const msgs::LearnerCommand& m) {
      std::lock_guard<std::mutex> lock(mutex_);
      value_target_ = std::max<std::int64_t>(value_target_, m.value_batches_target());
      value_steps_ = m.steps_per_batch();
      wake_.notify_all();
    });
    world_reader_ = ctx.participant.create_reader(dds::topics::kWorldState,
                                                  [this](const msgs::WorldState& m) { on_world(m); });
    worker_ = std::thread([this] { work(); });
  }

  /// Blocks until a world state has arrived (the estimator publishes one every control period,
  /// between episodes too), the episode control reader has matched a writer and the action writer
  /// a reader (checked every 10 ms), then lets the learner report READY; false if `stop` came
  /// first. Before, a START (volatile), the episode's world states (best effort) or its actions
  /// would be lost: a restarted learner that reported READY at once got STARTs of episodes whose
  /// world states had not yet found it (discovery took 2 s), and the coordinator aborted them.
  template <typename Stop>
  bool wait_for_inputs(Stop&& stop) {
    // Outside mutex_: the match status takes the endpoint's own lock, which the DDS thread holds
    // while it delivers a sample to a callback that takes mutex_.
    const std::int64_t t0 = runtime::monotonic_ns();
    while (world_states_seen_.load() == 0 || control_reader_->matched_writers() == 0 ||
           action_writer_->matched_readers() == 0) {
      if (stop(std::chrono::milliseconds(10))) return false;
    }
    std::lock_guard<std::mutex> lock(mutex_);
    inputs_matched_ = true;
    spdlog::info("world states arriving, episode control and action readers matched after {:.2f} s",
                 static_cast<double>(runtime::monotonic_ns() - t0) * 1e-9);
    if (state_ == msgs::LEARNER_STARTING) publish_status_locked(next_state_locked(), "ready");
    return true;
  }

  ~LearnerService() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      stopping_ = true;
      wake_.notify_all();
    }
    if (worker_.joinable()) worker_.join();
  }

  void publish_periodic() {
    std::lock_guard<std::mutex> lock(mutex_);
    publish_status_locked(state_, detail_);
  }
  /// World state arrival to action write over the recent window, for the log.
  std::string latency_summary() {
    std::lock_guard<std::mutex> lock(mutex_);
    if (latency_us_.empty()) return "no actions";
    std::vector<double> v(latency_us_.begin(), latency_us_.end());
    std::sort(v.begin(), v.end());
    const auto at = [&](double p) { return v[std::min(v.size() - 1, static_cast<std::size_t>(p * static_cast<double>(v.size())))]; };
    char buf[200];
    std::snprintf(buf, sizeof(buf), "world state arrival to action write over the last %zu actions: median %.1f us, p99 %.1f us, max %.1f us",
                  v.size(), at(0.5), at(0.99), v.back());
    return buf;
  }

  std::string heartbeat_detail() {
    std::lock_guard<std::mutex> lock(mutex_);
    return detail_ + "; episodes stored " + std::to_string(learner_->episodes_stored()) + ", transitions " +
           std::to_string(learner_->transitions_stored()) + ", aborted " + std::to_string(learner_->aborted_episodes()) +
           ", lost (world states not received) " + std::to_string(learner_->lost_transitions()) +
           ", actions " + std::to_string(actions_);
  }

 private:
  void on_world(const msgs::WorldState& m) {
    const std::int64_t arrival = runtime::monotonic_ns();
    world_states_seen_.fetch_add(1);
    std::lock_guard<std::mutex> lock(mutex_);
    learner::WorldInput in;
    in.step = m.step();
    std::copy(m.observation().begin(), m.observation().end(), in.observation.begin());
    in.puck_x = m.puck().x_m();
    in.puck_y = m.puck().y_m();
    in.puck_vx = m.puck().vx_m_s();
    in.mallet_x = m.mallet_position_m().x();
    in.mallet_y = m.mallet_position_m().y();
    in.stamp_ns = m.header().stamp_ns();
    // A world state before its episode's START (they race): kept, acted on at the START.
    if (!learner_->in_episode() || m.episode_id() != learner_->episode_id()) {
      learner_->keep_early(m.episode_id(), in);
      return;
    }
    act_locked(in, arrival);
  }

  void act_locked(const learner::WorldInput& in, std::int64_t arrival) {
    std::array<double, 7> agent{}, tangent{};
    if (!learner_->act(in, agent, tangent)) return;
    action_.header().stamp_ns(in.stamp_ns);
    action_.episode_id(learner_->episode_id());
    action_.step(in.step);
    action_.action().assign(tangent.begin(), tangent.end());
    action_writer_->write(action_);
    ++actions_;
    const double us = static_cast<double>(runtime::monotonic_ns() - arrival) * 1e-3;
    if (latency_us_.size() >= static_cast<std::size_t>(cfg_.learner.latency_window)) latency_us_.pop_front();
    latency_us_.push_back(us);
  }

  void on_control(const msgs::EpisodeControl& m) {
    std::lock_guard<std::mutex> lock(mutex_);
    switch (m.command()) {
      case msgs::EPISODE_START: {
        learner_->start_episode(m.episode_id(), kind_of(m.kind()));
        const auto early = learner_->take_early();
        spdlog::info("episode {} ({}) started{}", m.episode_id(), learner::to_string(kind_of(m.kind())),
                     early.empty() ? "" : "; acting on " + std::to_string(early.size()) + " world states that came before it");
        publish_status_locked(msgs::LEARNER_ACTING, "episode " + std::to_string(m.episode_id()));
        const std::int64_t now = runtime::monotonic_ns();
        for (const auto& in : early) act_locked(in, now);
        break;
      }
      case msgs::EPISODE_STOP: {
        if (!learner_->in_episode() || m.episode_id() != learner_->episode_id()) return;
        const auto out = learner_->end_episode(m.final_step(), absorbing(m.termination()));
        spdlog::info("episode {} stopped at step {}: {} transitions{}, return {:.1f}, {} dropped, {} lost", out.episode_id,
                     m.final_step(), out.transitions, out.stored ? " stored" : "", out.episode_return, out.dropped,
                     out.lost);
        if (out.update_due) wake_.notify_all();
        publish_status_locked(out.update_due ? msgs::LEARNER_UPDATING : msgs::LEARNER_READY,
                              "episode " + std::to_string(out.episode_id) + " ended");
        break;
      }
      case msgs::EPISODE_ABORT: {
        if (!learner_->in_episode() || m.episode_id() != learner_->episode_id()) return;
        const auto out = learner_->abort_episode();
        spdlog::warn("episode {} aborted: {} transitions dropped", out.episode_id, out.dropped);
        publish_status_locked(next_state_locked(), "episode " + std::to_string(out.episode_id) + " aborted");
        break;
      }
      default: break;
    }
  }

  msgs::LearnerState next_state_locked() const {
    if (learner_->in_episode()) return msgs::LEARNER_ACTING;
    if (!inputs_matched_) return msgs::LEARNER_STARTING;
    if (!learner_->pending_updates().empty() || learner_->value_batches_done() < value_target_) return msgs::LEARNER_UPDATING;
    return msgs::LEARNER_READY;
  }

  // The worker: update batches of stored training episodes, then value batches up to the target.
  void work() {
    std::unique_lock<std::mutex> lock(mutex_);
    if (!learner_->pending_updates().empty())
      spdlog::info("redoing {} update batches left by a crash", learner_->pending_updates().size());
    publish_status_locked(next_state_locked(), inputs_matched_ ? "ready" : "waiting for world states and the episode control");
    while (!stopping_) {
      if (!learner_->pending_updates().empty()) {
        publish_status_locked(msgs::LEARNER_UPDATING, "update batch");
        const auto n = learner_->pending_updates().front();
        const auto b = learner_->run_update(n);
        last_update_ns_ = static_cast<std::int64_t>(b.wall_s * 1e9);
        spdlog::info("update batch after episode {}: {} gradient steps in {:.3f} s, critic loss {:.4f}",
                     learner_->last_updated_episode_id(), b.steps, b.wall_s, b.critic_loss);
        publish_status_locked(next_state_locked(), "updated episode " + std::to_string(learner_->last_updated_episode_id()));
        continue;
      }
      if (!learner_->in_episode() && learner_->value_batches_done() < value_target_) {
        const auto b = learner_->run_value_batch(value_steps_);
        last_update_ns_ = static_cast<std::int64_t>(b.wall_s * 1e9);
        spdlog::info("value batch {}/{}: {} gradient steps in {:.3f} s, critic loss {:.4f}", learner_->value_batches_done(),
                     value_target_, b.steps, b.wall_s, b.critic_loss);
        publish_status_locked(next_state_locked(), "value batch " + std::to_string(learner_->value_batches_done()));
        continue;
      }
      wake_.wait_for(lock, std::chrono::milliseconds(200));
    }
  }

  void publish_status_locked(msgs::LearnerState state, const std::string& detail) {
    state_ = state;
    detail_ = detail;
    msgs::LearnerStatus s;
    s.header().stamp_ns(runtime::monotonic_ns());
    s.state(state);
    s.detail(detail.substr(0, 255));
    if (learner_) {
      const sac::AgentCounters c = learner_->agent().counters();
      s.episode_id(learner_->episode_id());
      s.last_stored_episode_id(learner_->last_stored_episode_id());
      s.last_updated_episode_id(learner_->last_updated_episode_id());
      s.episodes_stored(learner_->episodes_stored());
      s.transitions_stored(learner_->transitions_stored());
      s.aborted_episodes(learner_->aborted_episodes());
      s.dropped_transitions(learner_->dropped_transitions());
      s.value_batches_done(static_cast<std::uint32_t>(learner_->value_batches_done()));
      s.critic_steps(static_cast<std::uint64_t>(c.critic_steps));
      s.actor_steps(static_cast<std::uint64_t>(c.actor_steps));
      s.alpha(learner_->agent().alpha());
      s.target_entropy(learner_->agent().target_entropy());
      s.critic_loss(std::isfinite(learner_->last_critic_loss()) ? learner_->last_critic_loss() : 0.0);
      s.last_episode_return(learner_->last_episode_return());
      s.last_episode_transitions(static_cast<std::uint32_t>(learner_->last_episode_transitions()));
      s.last_update_wall_ns(last_update_ns_);
      s.checkpoints_written(learner_->checkpoints_written());
      if (!latency_us_.empty()) {
        std::vector<double> v(latency_us_.begin(), latency_us_.end());
        std::sort(v.begin(), v.end());
        s.act_latency_median_us(v[v.size() / 2]);
        s.act_latency_p99_us(v[std::min(v.size() - 1, static_cast<std::size_t>(0.99 * static_cast<double>(v.size())))]);
      }
    }
    status_writer_->write(s);
  }

  dds::ServiceContext& ctx_;
  ServiceConfig cfg_;
  std::mutex mutex_;
  std::condition_variable wake_;
  std::unique_ptr<learner::EpisodicLearner> learner_;
  std::thread worker_;
  bool stopping_ = false;
  bool inputs_matched_ = false;  // wait_for_inputs: READY only after it
  std::atomic<std::uint64_t> world_states_seen_{0};
  std::int64_t value_target_ = 0, value_steps_ = 150;
  msgs::LearnerState state_ = msgs::LEARNER_STARTING;
  std::string detail_;
  std::int64_t last_update_ns_ = 0;
  std::uint64_t actions_ = 0;
  std::deque<double> latency_us_;
  msgs::AgentAction action_;
  std::unique_ptr<dds::Writer<msgs::LearnerStatus>> status_writer_;
  std::unique_ptr<dds::Writer<msgs::AgentAction>> action_writer_;
  std::unique_ptr<dds::Reader<msgs::EpisodeControl>> control_reader_;
  std::unique_ptr<dds::Reader<msgs::LearnerCommand>> command_reader_;
  std::unique_ptr<dds::Reader<msgs::WorldState>> world_reader_;
};

std::string g_state_dir;
std::int64_t g_warmup_transitions = -1;

int run(dds::ServiceContext& ctx, ServiceConfig cfg) {
  if (!g_state_dir.empty()) cfg.learner.state_dir = g_state_dir;
  if (g_warmup_transitions >= 0) cfg.learner.warmup_override = g_warmup_transitions;
  LearnerService service(ctx, cfg);
  ctx.heartbeat.set_state(msgs::SERVICE_RUNNING, service.heartbeat_detail());
  if (!service.wait_for_inputs([&](std::chrono::milliseconds d) { return ctx.shutdown.wait_for(d); })) return 0;
  const auto period = std::chrono::milliseconds(static_cast<int>(cfg.status_period_s * 1000));
  while (!ctx.shutdown.wait_for(period)) {
    service.publish_periodic();
    ctx.heartbeat.set_state(msgs::SERVICE_RUNNING, service.heartbeat_detail());
  }
  spdlog::info("{}", service.latency_summary());
  return 0;
}

}  // namespace airhockey::learner_service

int main(int argc, char** argv) {
  namespace ls = airhockey::learner_service;
  return airhockey::dds::run_service<ls::ServiceConfig>(
      "learner", argc, argv, [](airhockey::dds::ServiceContext& ctx, const ls::ServiceConfig& cfg) {
        return ls::run(ctx, cfg);
      },
      [](CLI::App& app) {
        app.add_option("--state-dir", ls::g_state_dir,
                       "folder of the replay file, ledger and checkpoint (overrides the config's state_dir)");
        app.add_option("--warmup-transitions", ls::g_warmup_transitions,
                       "replay warm-up: replaces the SAC file's initial_replay_size and warmup_transitions")
            ->check(CLI::Range(std::int64_t{64}, std::int64_t{10000000}));
      });
}
