#include "learner/episodic_learner.hpp"

#include <algorithm>

#include <fcntl.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "sac/config.hpp"

namespace airhockey::learner {

namespace fs = std::filesystem;

void read_config(config::Node& n, LearnerConfig& c) {
  const auto resolve = [&](std::string& p) {
    if (!p.empty() && fs::path(p).is_relative()) p = (fs::path(n.file()).parent_path() / p).lexically_normal().string();
  };
  n.required("task_file", c.task_file);
  n.required("sac_file", c.sac_file);
  n.optional("initial_agent", c.initial_agent);
  n.optional("initial_agent_optimiser_states", c.initial_agent_optimiser_states);
  n.optional("initial_agent_critics", c.initial_agent_critics);
  n.optional("initial_policy", c.initial_policy);
  n.optional("state_dir", c.state_dir);
  n.optional("fsync", c.fsync);
  n.optional("latency_window", c.latency_window, config::Range{10, 1000000});
  n.optional("seed", c.seed);
  resolve(c.task_file);
  resolve(c.sac_file);
  resolve(c.initial_agent);
  resolve(c.initial_policy);
  if (!fs::exists(c.task_file)) n.fail("task_file", "no such file: " + c.task_file);
  if (!fs::exists(c.sac_file)) n.fail("sac_file", "no such file: " + c.sac_file);
  if (!c.initial_agent.empty() && !fs::exists(c.initial_agent)) n.fail("initial_agent", "no such file: " + c.initial_agent);
  if (!c.initial_policy.empty() && !fs::exists(c.initial_policy)) n.fail("initial_policy", "no such file: " + c.initial_policy);
  if (!c.initial_agent.empty() && !c.initial_policy.empty())
    n.fail("initial_policy", "give at most one of initial_agent and initial_policy");
  if (c.state_dir.empty()) n.fail("state_dir", "must not be empty");
}

LearnerConfig load_learner_config(const std::string& path) { return config::load_config_file<LearnerConfig>(path); }

const char* to_string(EpisodeKind k) {
  switch (k) {
    case EpisodeKind::kTrain: return "train";
    case EpisodeKind::kCollect: return "collect";
    case EpisodeKind::kEval: return "eval";
  }
  return "?";
}

namespace {
void sync_fd(int fd) {
#if defined(__linux__)
  ::fdatasync(fd);
#else
  ::fsync(fd);
#endif
}
}  // namespace

EpisodicLearner::EpisodicLearner(const LearnerConfig& config) : config_(config) {
  task_ = hitting_task::load_task_config(config.task_file);
  sac::SacConfig sc = config::load_config_file<sac::SacConfig>(config.sac_file);
  sc.seed = config.seed;
  if (config.warmup_override >= 0) sc.initial_replay_size = sc.warmup_transitions = config.warmup_override;
  sc.obs_dim = static_cast<std::int64_t>(hitting_task::kObservationSize);
  sc.act_dim = static_cast<std::int64_t>(hitting_task::kActionSize);
  task_.reward.gamma = sc.gamma;
  {
    // The task's own observation bounds and action gains (the code pre-training ran).
    hitting_task::HittingEnv env(task_);
    env.observation_bounds(sc.observation_low, sc.observation_high);
    for (std::size_t i = 0; i < 7; ++i) gain_[i] = env.action_gain()[i];
  }
  reward_ = hitting_task::HittingReward(task_.reward);
  agent_ = std::make_unique<sac::Agent>(sc);

  std::error_code ec;
  fs::create_directories(config.state_dir, ec);
  if (ec) throw std::runtime_error("learner: cannot create state folder " + config.state_dir + ": " + ec.message());
  sac::ReplayFileOptions ro;
  ro.fsync = config.fsync;
  agent_->replay().attach_file(replay_path(), ro);

  if (fs::exists(checkpoint_path())) {
    std::map<std::string, std::int64_t> extra;
    agent_->load_checkpoint(checkpoint_path(), &extra);
    processed_seq_ = extra.count("processed_seq") ? extra["processed_seq"] : 0;
    value_batches_done_ = extra.count("value_batches_done") ? extra["value_batches_done"] : 0;
  } else if (!config.initial_agent.empty()) {
    agent_->load_networks(config.initial_agent, config.initial_agent_optimiser_states,
                          config.initial_agent_critics);
    agent_->set_anchor_policy();  // the pre-trained policy: what policy_anchor pulls towards
  } else if (!config.initial_policy.empty()) {
    agent_->load_policy(config.initial_policy);
    agent_->set_anchor_policy();
  }
  load_ledger();
}

EpisodicLearner::~EpisodicLearner() {
  if (ledger_fd_ >= 0) ::close(ledger_fd_);
}

std::string EpisodicLearner::checkpoint_path() const { return (fs::path(config_.state_dir) / "checkpoint.pt").string(); }
std::string EpisodicLearner::replay_path() const { return (fs::path(config_.state_dir) / "replay.bin").string(); }
std::string EpisodicLearner::ledger_path() const { return (fs::path(config_.state_dir) / "ledger.txt").string(); }
std::uint64_t EpisodicLearner::transitions_stored() const { return agent_->replay().total_added(); }

struct EpisodicLearner::LedgerEntry {
  std::int64_t seq = 0;
  std::uint64_t id = 0;
  std::string kind;
  std::int64_t n = 0;
  std::uint64_t total_before = 0;
  bool stored = false, dropped = false;
};

void EpisodicLearner::load_ledger() {
  // Read the complete lines; a torn last line (no newline) is cut off.
  std::string text;
  {
    std::ifstream in(ledger_path(), std::ios::binary);
    std::ostringstream ss;
    ss << in.rdbuf();
    text = ss.str();
  }
  const std::size_t keep = text.rfind('\n') == std::string::npos ? 0 : text.rfind('\n') + 1;
  if (keep < text.size()) {
    text.resize(keep);
    fs::resize_file(ledger_path(), keep);
  }
  ledger_fd_ = ::open(ledger_path().c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
  if (ledger_fd_ < 0) throw std::runtime_error("learner: cannot open " + ledger_path());

  std::vector<LedgerEntry> entries;
  std::istringstream in(text);
  std::string line;
  int line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    std::istringstream ls(line);
    std::string what;
    ls >> what;
    if (what == "pending") {
      LedgerEntry e;
      ls >> e.seq >> e.id >> e.kind >> e.n >> e.total_before;
      if (!ls) throw std::runtime_error(ledger_path() + ":" + std::to_string(line_no) + ": malformed pending line");
      entries.push_back(e);
    } else if (what == "stored" || what == "dropped") {
      std::int64_t seq = 0;
      ls >> seq;
      if (!ls || entries.empty() || entries.back().seq != seq)
        throw std::runtime_error(ledger_path() + ":" + std::to_string(line_no) + ": " + what + " line without its pending line");
      (what == "stored" ? entries.back().stored : entries.back().dropped) = true;
    } else {
      throw std::runtime_error(ledger_path() + ":" + std::to_string(line_no) + ": unknown line '" + line + "'");
    }
  }
  // A pending line without an outcome: the replay's transition count says whether its record
  // made it into the file before the crash.
  if (!entries.empty() && !entries.back().stored && !entries.back().dropped) {
    auto& e = entries.back();
    if (agent_->replay().total_added() == e.total_before + static_cast<std::uint64_t>(e.n)) {
      e.stored = true;
      append_ledger("stored " + std::to_string(e.seq));
    } else {
      e.dropped = true;
      ++aborted_;
      dropped_ += static_cast<std::uint64_t>(e.n);
      append_ledger("dropped " + std::to_string(e.seq));
    }
  }
  for (const auto& e : entries) {
    ledger_seq_ = std::max(ledger_seq_, e.seq);
    if (!e.stored) continue;
    ++episodes_stored_;
    last_stored_id_ = e.id;
    if (e.seq <= processed_seq_) {
      last_updated_id_ = e.id;
    } else if (e.kind == "train") {
      pending_updates_.push_back(e.n);
      pending_update_ids_.emplace_back(e.seq, e.id);
    } else if (pending_updates_.empty()) {
      last_updated_id_ = e.id;  // a collection episode: nothing to update
    }
  }
  if (pending_updates_.empty()) processed_seq_ = std::max(processed_seq_, ledger_seq_);
}

void EpisodicLearner::append_ledger(const std::string& line) {
  const std::string text = line + "\n";
  if (::write(ledger_fd_, text.data(), text.size()) != static_cast<ssize_t>(text.size()))
    throw std::runtime_error("learner: cannot append to " + ledger_path());
  if (config_.fsync) sync_fd(ledger_fd_);
}

void EpisodicLearner::keep_early(std::uint64_t episode_id, const WorldInput& in) {
  if (episode_id <= highest_started_ || episode_id < early_episode_) return;
  if (episode_id != early_episode_) {
    early_episode_ = episode_id;
    early_.clear();
  }
  for (const auto& e : early_)
    if (e.step == in.step) return;
  if (early_.size() < kMaxEarlyWorldStates) early_.push_back(in);
}

std::vector<WorldInput> EpisodicLearner::take_early() {
  std::vector<WorldInput> out;
  if (in_episode_ && early_episode_ == episode_id_) out.swap(early_);
  early_.clear();
  std::sort(out.begin(), out.end(), [](const WorldInput& a, const WorldInput& b) { return a.step < b.step; });
  early_total_ += out.size();
  return out;
}

void EpisodicLearner::start_episode(std::uint64_t episode_id, EpisodeKind kind) {
  highest_started_ = std::max(highest_started_, episode_id);
  if (in_episode_) abort_episode();
  in_episode_ = true;
  episode_id_ = episode_id;
  kind_ = kind;
  last_step_ = 0;
  obs_.clear();
  actions_.clear();
  rewards_.clear();
  steps_.clear();
  inputs_.clear();
}

bool EpisodicLearner::act(const WorldInput& in, std::array<double, 7>& agent_action,
                          std::array<double, 7>& tangent_action) {
  if (!in_episode_ || in.step <= last_step_) return false;
  last_step_ = in.step;
  const std::size_t O = hitting_task::kObservationSize;
  const std::size_t base = obs_.size();
  obs_.resize(base + O);
  for (std::size_t i = 0; i < O; ++i) obs_[base + i] = static_cast<float>(in.observation[i]);
  float a[7];
  agent_->act(&obs_[base], a, kind_ == EpisodeKind::kEval);
  for (std::size_t i = 0; i < 7; ++i) {
    actions_.push_back(a[i]);
    agent_action[i] = a[i];
    tangent_action[i] = static_cast<double>(a[i]) * gain_[i];
  }
  steps_.push_back(in.step);
  inputs_.push_back(in);
  return true;
}

EpisodeOutcome EpisodicLearner::end_episode(std::uint32_t final_step, bool absorbing) {
  EpisodeOutcome out;
  out.episode_id = episode_id_;
  out.kind = kind_;
  if (!in_episode_) return out;
  in_episode_ = false;
  // The world states of the episode: those up to final_step.
  std::size_t m = steps_.size();
  if (final_step > 0)
    while (m > 0 && steps_[m - 1] > final_step) --m;
  out.dropped = steps_.size() - m;
  const bool reached_final = final_step == 0 || (m > 0 && steps_[m - 1] == final_step);
  const std::size_t O = hitting_task::kObservationSize, A = 7;
  sac::Episode ep(O, A);
  if (m >= 2) {
    const auto dist = [&](const WorldInput& w) { return std::hypot(w.puck_x - w.mallet_x, w.puck_y - w.mallet_y); };
    reward_.reset(dist(inputs_[0]));
    for (std::size_t i = 1; i < m; ++i) {
      const WorldInput& w = inputs_[i];
      // r_pg only when the referee ended it at this very state.
      const bool last = i == m - 1 && absorbing && reached_final;
      const auto r = reward_.step(w.puck_x, w.puck_y, w.puck_vx, w.mallet_x, w.mallet_y, last);
      // Consecutive steps only (a world state between them never arrived: see end_episode).
      if (steps_[i] != steps_[i - 1] + 1) continue;
      ep.add(&obs_[(i - 1) * O], &actions_[(i - 1) * A], static_cast<float>(r.total()), &obs_[i * O], last);
      out.episode_return += r.total();
    }
  }
  out.transitions = ep.size();
  // Steps 1..final step make final step - 1 transitions; those not formed were lost.
  const std::size_t last_step = final_step > 0 ? final_step : (m > 0 ? steps_[m - 1] : 0);
  out.lost = last_step > 1 + ep.size() ? last_step - 1 - ep.size() : 0;
  lost_ += out.lost;
  dropped_ += out.dropped;
  last_return_ = out.episode_return;
  last_transitions_ = out.transitions;
  if (kind_ == EpisodeKind::kEval || ep.size() == 0) return out;

  // Durable before anything else: pending line, replay record, stored line.
  const std::int64_t seq = ++ledger_seq_;
  const char* kind = kind_ == EpisodeKind::kTrain ? "train" : "collect";
  append_ledger("pending " + std::to_string(seq) + " " + std::to_string(episode_id_) + " " + kind + " " +
                std::to_string(ep.size()) + " " + std::to_string(agent_->replay().total_added()) + " " +
                std::to_string(out.lost));
  agent_->add_episode(ep);
  append_ledger("stored " + std::to_string(seq));
  out.stored = true;
  ++episodes_stored_;
  last_stored_id_ = episode_id_;
  if (kind_ == EpisodeKind::kTrain) {
    pending_updates_.push_back(static_cast<std::int64_t>(ep.size()));
    pending_update_ids_.emplace_back(seq, episode_id_);
    out.update_due = true;
  } else if (pending_updates_.empty()) {
    processed_seq_ = seq;
    last_updated_id_ = episode_id_;
  }
  return out;
}

EpisodeOutcome EpisodicLearner::abort_episode() {
  EpisodeOutcome out;
  out.episode_id = episode_id_;
  out.kind = kind_;
  if (!in_episode_) return out;
  in_episode_ = false;
  out.dropped = steps_.size() > 0 ? steps_.size() - 1 : 0;
  ++aborted_;
  dropped_ += out.dropped;
  return out;
}

BatchResult EpisodicLearner::run_update(std::int64_t n) {
  if (pending_update_ids_.empty()) throw std::logic_error("EpisodicLearner::run_update: no stored episode waits for its update");
  BatchResult b;
  const auto t0 = std::chrono::steady_clock::now();
  const sac::UpdateStats s = agent_->update(n, sac::UpdateMode::Full);
  b.steps = s.critic_steps;
  b.critic_loss = s.critic_loss;
  last_critic_loss_ = s.critic_loss;
  const auto [seq, id] = pending_update_ids_.front();
  pending_update_ids_.erase(pending_update_ids_.begin());
  pending_updates_.erase(pending_updates_.begin());
  processed_seq_ = pending_update_ids_.empty() ? ledger_seq_ : seq;
  checkpoint();
  last_updated_id_ = pending_update_ids_.empty() ? last_stored_id_ : id;
  b.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return b;
}

BatchResult EpisodicLearner::run_value_batch(std::int64_t n) {
  BatchResult b;
  const auto t0 = std::chrono::steady_clock::now();
  const sac::UpdateStats s = agent_->update(n, sac::UpdateMode::ValueOnly);
  b.steps = s.critic_steps;
  b.critic_loss = s.critic_loss;
  last_critic_loss_ = s.critic_loss;
  ++value_batches_done_;
  checkpoint();
  b.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return b;
}

void EpisodicLearner::checkpoint() {
  agent_->save_checkpoint(checkpoint_path(), {{"processed_seq", processed_seq_}, {"value_batches_done", value_batches_done_}});
  ++checkpoints_;
}

}  // namespace airhockey::learner
