// airhockey-test-agent: a stand-in for the learner in tests and demos. Follows the episode
// protocol (START / STOP / ABORT on episode control) and, while an episode runs, publishes one
// AgentAction per control period of the observed stamps (joint states or world states, as
// configured): random (each component uniform in +-scale x the velocity limit), zero, or a
// scripted list of actions played in a loop. The action's stamp is the observation's stamp.
#include <mutex>
#include <random>

#include "dds/service.hpp"
#include "runtime/time.hpp"

namespace airhockey::test_agent {

struct AgentConfig {
  std::optional<int> domain_id;
  std::string mode = "random";           ///< random | zero | scripted
  std::string react_to = "joint_state";  ///< joint_state | world_state
  double control_period_s = 0.02;
  double action_scale = 1.0;             ///< random: fraction of the velocity limits
  std::vector<double> velocity_limit{1.48353, 1.48353, 1.74533, 1.30900, 2.26893, 2.35619, 2.35619};
  std::vector<std::vector<double>> script;  ///< scripted: actions played in a loop
  std::int64_t seed = 1;
};

void read_config(config::Node& n, AgentConfig& c) {
  n.optional("domain_id", c.domain_id, config::Range{0, 232});
  n.optional("mode", c.mode, config::OneOf{{"random", "zero", "scripted"}});
  n.optional("react_to", c.react_to, config::OneOf{{"joint_state", "world_state"}});
  n.optional("control_period_s", c.control_period_s, config::Range{1e-3, 1.0});
  n.optional("action_scale", c.action_scale, config::Range{0.0, 10.0});
  n.optional("velocity_limit", c.velocity_limit, config::Range{0.0, 10.0});
  n.optional("script", c.script);
  n.optional("seed", c.seed);
  if (c.mode == "scripted" && c.script.empty()) n.fail("script", "mode scripted needs a non-empty script");
  for (const auto& a : c.script)
    if (a.size() != c.velocity_limit.size()) n.fail("script", "every scripted action needs as many values as velocity_limit");
}

class Agent {
 public:
  Agent(dds::ServiceContext& ctx, const AgentConfig& cfg) : cfg_(cfg), rng_(static_cast<std::uint64_t>(cfg.seed)) {
    period_ns_ = runtime::s_to_ns(cfg.control_period_s);
    writer_ = ctx.participant.create_writer(dds::topics::kAgentAction);
    control_ = ctx.participant.create_reader(dds::topics::kEpisodeControl, [this](const msgs::EpisodeControl& m) {
      std::lock_guard<std::mutex> lock(mutex_);
      if (m.command() == msgs::EPISODE_START) {
        running_ = true;
        episode_ = m.episode_id();
        step_ = 0;
        next_ns_ = -1;
        spdlog::info("episode {} started", episode_);
      } else if (m.episode_id() == episode_ &&
                 (m.command() == msgs::EPISODE_STOP || m.command() == msgs::EPISODE_ABORT)) {
        running_ = false;
        spdlog::info("episode {} ended after {} actions", episode_, step_);
      }
    });
    if (cfg.react_to == "joint_state")
      joints_ = ctx.participant.create_reader(dds::topics::kJointState,
                                              [this](const msgs::JointState& m) { observe(m.header().stamp_ns()); });
    else
      world_ = ctx.participant.create_reader(dds::topics::kWorldState,
                                             [this](const msgs::WorldState& m) { observe(m.header().stamp_ns()); });
  }

  std::uint64_t actions() const { return writer_->counters().messages.load(); }

 private:
  void observe(std::int64_t stamp) {
    std::lock_guard<std::mutex> lock(mutex_);
    if (!running_) return;
    // One action per control period, on the period's boundary stamps (a lock-step simulator
    // publishes a period's joint states in one burst ending on a boundary).
    if (next_ns_ < 0) next_ns_ = (stamp + period_ns_ - 1) / period_ns_ * period_ns_;
    if (stamp < next_ns_) return;
    next_ns_ = (stamp / period_ns_ + 1) * period_ns_;
    msg_.header().stamp_ns(stamp);
    msg_.episode_id(episode_);
    msg_.step(++step_);
    auto& a = msg_.action();
    a.assign(cfg_.velocity_limit.size(), 0.0);
    if (cfg_.mode == "random") {
      std::uniform_real_distribution<double> u(-1.0, 1.0);
      for (std::size_t i = 0; i < a.size(); ++i) a[i] = cfg_.action_scale * cfg_.velocity_limit[i] * u(rng_);
    } else if (cfg_.mode == "scripted") {
      a = cfg_.script[(step_ - 1) % cfg_.script.size()];
    }
    writer_->write(msg_);
  }

  AgentConfig cfg_;
  std::mt19937_64 rng_;
  std::mutex mutex_;
  bool running_ = false;
  std::uint64_t episode_ = 0;
  std::uint32_t step_ = 0;
  std::int64_t next_ns_ = -1, period_ns_ = 20000000;
  msgs::AgentAction msg_;
  std::unique_ptr<dds::Writer<msgs::AgentAction>> writer_;
  std::unique_ptr<dds::Reader<msgs::EpisodeControl>> control_;
  std::unique_ptr<dds::Reader<msgs::JointState>> joints_;
  std::unique_ptr<dds::Reader<msgs::WorldState>> world_;
};

int run(dds::ServiceContext& ctx, const AgentConfig& cfg) {
  Agent agent(ctx, cfg);
  ctx.heartbeat.set_state(msgs::SERVICE_RUNNING, "mode " + cfg.mode);
  while (!ctx.shutdown.wait_for(std::chrono::milliseconds(500)))
    ctx.heartbeat.set_state(msgs::SERVICE_RUNNING, "mode " + cfg.mode + ", actions " + std::to_string(agent.actions()));
  return 0;
}

}  // namespace airhockey::test_agent

int main(int argc, char** argv) {
  return airhockey::dds::run_service<airhockey::test_agent::AgentConfig>("test_agent", argc, argv,
                                                                       airhockey::test_agent::run, {}, false);
}
