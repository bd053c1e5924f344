#pragma once
// The episodic SAC learner of a fine-tuning campaign, without DDS (services/learner is its shell).
//
// During an episode it only acts: one action per world state (the estimator's 33-number
// observation), from the current policy, stochastic in training and collection episodes,
// deterministic in evaluation ones. Transitions are built from the world states it received:
// (s_k-1, a_k-1, r_k, s_k), the reward from the estimated state with the hitting task's
// reward (hitting_task::HittingReward: the same code as pre-training), r_pg added at an absorbing
// end (the referee's termination in STOP).
//
// At the end of a training or collection episode its transitions go to the crash-safe replay
// file (sac::ReplayBuffer), then, for a training episode, as many gradient steps as it had
// transitions (the paper's episodic scheme), then a checkpoint. Evaluation episodes are not
// stored. Value-function pre-training runs value-only update batches up to a target count.
//
// Crash safety (the state folder):
//   replay.bin       the replay file (one fsync'ed record per stored episode)
//   ledger.txt       one fsync'ed line per stored episode: "pending" before the replay append,
//                    "stored" after it (a pending line without its stored line is settled at
//                    start-up from the replay's transition count)
//   checkpoint.pt    networks, optimisers, counters, and in the same file: processed_seq (every
//                    ledger entry up to it is processed: its update batch is in these networks)
//                    and value_batches_done
// A SIGKILL at any moment loses no stored episode and no checkpointed batch; a training episode
// stored but not yet checkpointed is updated again at start-up (pending_updates()).
//
// Not thread-safe: the service calls it under one mutex.
#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "config/config.hpp"
#include "hitting_task/hitting_env.hpp"
#include "sac/agent.hpp"

namespace airhockey::learner {

struct LearnerConfig {
  /// The hitting task (reward, action scale, constraints file), configs/hitting_task/task.yaml.
  std::string task_file;
  /// SAC settings, configs/sac/finetune.yaml (the paper's Table VI).
  std::string sac_file;
  /// Pre-training checkpoint to start from when the state folder has no checkpoint: its actor,
  /// critics, target critics and temperature (sac::Agent::load_networks), so that the value
  /// function the fine-tuning adapts is the one that goes with the policy (the paper's scheme).
  std::string initial_agent;
  /// With initial_agent: also its Adam states (moments, step counts), not fresh ones.
  bool initial_agent_optimiser_states = false;
  /// With initial_agent: also its critics and target critics. false: its actor and temperature
  /// alone under fresh critics, e.g. critics of another form (the SAC file's critic_layer_norm),
  /// which the value-function pre-training then fits to the collected episodes.
  bool initial_agent_critics = true;
  /// Or an exported policy alone (fresh critics, the SAC file's initial_alpha). At most one of the two.
  std::string initial_policy;
  /// Where the replay file, the ledger and the checkpoint live.
  std::string state_dir = "learner_state";
  bool fsync = true;               ///< fdatasync the replay file and the ledger
  int latency_window = 2000;       ///< action latencies kept for the median / p99
  std::uint64_t seed = 0;          ///< the agent's seed (acting noise, minibatches)
  /// >= 0: replaces the SAC file's initial_replay_size and warmup_transitions (a short campaign's
  /// `warmup_transitions`; not a key of the learner file: the learner service's command line).
  std::int64_t warmup_override = -1;
  /// Relative paths in the YAML file are resolved against its folder.
};
void read_config(config::Node& node, LearnerConfig& c);
/// Loads and validates a learner YAML file (errors name the file and key).
LearnerConfig load_learner_config(const std::string& path);

enum class EpisodeKind { kTrain, kCollect, kEval };
const char* to_string(EpisodeKind k);

/// What the learner sees of one world state.
struct WorldInput {
  std::uint32_t step = 0;                              ///< the estimator's step in the episode (1, 2, ...)
  std::array<double, hitting_task::kObservationSize> observation{};
  double puck_x = 0, puck_y = 0, puck_vx = 0;          ///< estimated puck [m, m/s]
  double mallet_x = 0, mallet_y = 0;                   ///< universal joint [m]
  std::int64_t stamp_ns = 0;                           ///< the world state's stamp (its action carries it) [ns]
};

/// What ending an episode did.
struct EpisodeOutcome {
  std::uint64_t episode_id = 0;
  EpisodeKind kind = EpisodeKind::kTrain;
  std::size_t transitions = 0;   ///< kept (stored unless evaluation)
  std::size_t dropped = 0;       ///< world states after the final step, or a whole aborted episode
  /// Transitions of steps 1..final step not formed because a world state of theirs never arrived
  /// (the world state is best effort): final step - 1 - transitions (0 when all arrived).
  std::size_t lost = 0;
  double episode_return = 0;
  bool stored = false;           ///< in the replay file now
  bool update_due = false;       ///< a training episode: run_update(transitions) next
};

/// One update batch's figures.
struct BatchResult {
  std::int64_t steps = 0;  ///< gradient steps done (0 before the replay's warm-up size)
  double critic_loss = 0;
  double wall_s = 0;
};

class EpisodicLearner {
 public:
  /// Builds the agent (observation bounds and action gains from the hitting task), attaches the
  /// replay file, loads the checkpoint or the initial policy, settles the ledger. Throws
  /// std::runtime_error on unusable files.
  explicit EpisodicLearner(const LearnerConfig& config);
  ~EpisodicLearner();

  /// A new episode (drops any unfinished one, counted as aborted).
  void start_episode(std::uint64_t episode_id, EpisodeKind kind);
  bool in_episode() const { return in_episode_; }
  std::uint64_t episode_id() const { return episode_id_; }
  EpisodeKind episode_kind() const { return kind_; }

  /// A world state of an episode that has not started here: the estimator's world state and the
  /// coordinator's START race, and the START can come second. Kept, at most kMaxEarlyWorldStates,
  /// for the newest such episode above every episode started so far (an older one's, or one of an
  /// episode already begun, is dropped); start_episode of that episode hands them over.
  void keep_early(std::uint64_t episode_id, const WorldInput& in);
  /// After start_episode: the kept world states of the episode now running, in step order, to be
  /// acted on at once; forgets every kept one.
  std::vector<WorldInput> take_early();
  static constexpr std::size_t kMaxEarlyWorldStates = 8;
  std::uint64_t early_world_states() const { return early_total_; }  ///< kept and handed over

  /// The action for one world state of the running episode: agent action in [-1, 1]^7 into
  /// `agent_action`, the tangent-space action ATACOM takes (agent action x action gain, rad/s)
  /// into `tangent_action`. Returns false (nothing written) for a world state that is not newer
  /// than the last one or when no episode runs.
  bool act(const WorldInput& in, std::array<double, 7>& agent_action, std::array<double, 7>& tangent_action);

  /// STOP: keeps the transitions up to world state final_step (absorbing: the referee ended it;
  /// r_pg is added to the last one), stores them unless evaluation. final_step 0: all received.
  /// A transition joins two consecutive steps only: across a world state that never arrived, s'
  /// would be two control periods after s, and the step between ran without the agent's action
  /// (the safety service's fallback), so both transitions touching it are left out and counted
  /// (EpisodeOutcome::lost, lost_transitions(), the ledger's pending line).
  EpisodeOutcome end_episode(std::uint32_t final_step, bool absorbing);
  /// ABORT: drops the episode's transitions.
  EpisodeOutcome abort_episode();

  /// One training update batch for the stored episode (n gradient steps, full SAC), then the
  /// checkpoint that makes it durable.
  BatchResult run_update(std::int64_t n);
  /// One value-only batch of n gradient steps (value-function pre-training), checkpointed.
  BatchResult run_value_batch(std::int64_t n);

  /// Training episodes stored whose update batch is not in the checkpoint (after a crash), oldest
  /// first: their transition counts. The service runs run_update for each before acting.
  const std::vector<std::int64_t>& pending_updates() const { return pending_updates_; }

  // Progress.
  std::uint64_t last_stored_episode_id() const { return last_stored_id_; }
  std::uint64_t last_updated_episode_id() const { return last_updated_id_; }
  std::uint64_t episodes_stored() const { return episodes_stored_; }
  std::uint64_t transitions_stored() const;
  std::uint64_t aborted_episodes() const { return aborted_; }
  std::uint64_t dropped_transitions() const { return dropped_; }
  std::uint64_t lost_transitions() const { return lost_; }  ///< EpisodeOutcome::lost, summed
  std::int64_t value_batches_done() const { return value_batches_done_; }
  std::uint64_t checkpoints_written() const { return checkpoints_; }
  double last_critic_loss() const { return last_critic_loss_; }
  double last_episode_return() const { return last_return_; }
  std::size_t last_episode_transitions() const { return last_transitions_; }
  sac::Agent& agent() { return *agent_; }
  const std::array<double, 7>& action_gain() const { return gain_; }
  const LearnerConfig& config() const { return config_; }
  std::string checkpoint_path() const;
  std::string replay_path() const;
  std::string ledger_path() const;

 private:
  struct LedgerEntry;
  void load_ledger();
  void append_ledger(const std::string& line);
  void checkpoint();

  LearnerConfig config_;
  hitting_task::HittingTaskConfig task_;
  std::unique_ptr<sac::Agent> agent_;
  hitting_task::HittingReward reward_;
  std::array<double, 7> gain_{};
  int ledger_fd_ = -1;

  // The running episode.
  bool in_episode_ = false;
  std::uint64_t episode_id_ = 0;
  EpisodeKind kind_ = EpisodeKind::kTrain;
  std::uint32_t last_step_ = 0;
  std::vector<float> obs_, actions_, rewards_;   // per received world state / action
  std::vector<std::uint32_t> steps_;
  std::vector<WorldInput> inputs_;               // puck and mallet per world state (reward)
  // World states before their episode's START (keep_early).
  std::uint64_t highest_started_ = 0;
  std::uint64_t early_episode_ = 0;
  std::vector<WorldInput> early_;
  std::uint64_t early_total_ = 0;

  // Progress (the ledger and the checkpoint's extra counters).
  std::int64_t ledger_seq_ = 0;          // last ledger sequence number used
  std::int64_t processed_seq_ = 0;       // in the checkpoint
  std::int64_t value_batches_done_ = 0;  // in the checkpoint
  std::uint64_t last_stored_id_ = 0, last_updated_id_ = 0, episodes_stored_ = 0;
  std::uint64_t aborted_ = 0, dropped_ = 0, lost_ = 0, checkpoints_ = 0;
  std::vector<std::int64_t> pending_updates_;
  std::vector<std::pair<std::int64_t, std::uint64_t>> pending_update_ids_;  // (seq, episode id)
  double last_critic_loss_ = 0, last_return_ = 0;
  std::size_t last_transitions_ = 0;
};

}  // namespace airhockey::learner
