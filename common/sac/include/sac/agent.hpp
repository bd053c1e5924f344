#pragma once
// Soft Actor-Critic (Haarnoja et al. 2018, with the learned temperature) on LibTorch, CPU.
//
//  - policy: tanh-squashed diagonal Gaussian, a = tanh(mu + sigma * eps), actions in [-1, 1]^A;
//    log pi(a|s) includes the tanh change-of-variables correction;
//  - twin critics Q1, Q2 with target copies updated softly (target <- tau * online + (1-tau) *
//    target) after every gradient step; the TD target uses min(Q1', Q2') - alpha * log pi;
//  - temperature alpha = exp(log_alpha) learned towards the target entropy (constant or linear);
//  - critic loss MSE or Huber(delta); separate Adam optimisers for actor, critics, temperature;
//  - fine-tuning settings (config.hpp): several critic steps per actor step, n-step targets, and
//    a decaying pull of the actor towards an anchor policy (set_anchor_policy).
//
// Warm-up (MushroomRL's rules, as in the paper's tables): update(n) does nothing until the replay
// holds initial_replay_size transitions; until it holds more than warmup_transitions, only the
// critics (and their targets) are trained. UpdateMode::ValueOnly always trains only the critics.
//
// Determinism: with num_threads = 1, two agents with the same config, the same data and the same
// calls produce bit-identical parameters; save_checkpoint + load_checkpoint preserves that.
// LibTorch is hidden behind a pimpl: this header does not include torch.

#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "sac/config.hpp"
#include "sac/replay_buffer.hpp"

namespace airhockey::sac {

enum class UpdateMode {
  Full,       // critics, then actor and temperature (subject to the warm-up rules)
  ValueOnly,  // critics and targets only: the paper's value-function pre-training
};

/// Averages over the gradient steps of one update(n) call (zeros where nothing was trained).
struct UpdateStats {
  std::int64_t critic_steps = 0;  // gradient steps that trained the critics
  std::int64_t actor_steps = 0;   // ... that also trained actor and temperature
  double critic_loss = 0;         // loss(Q1, y) + loss(Q2, y)
  double actor_loss = 0;          // mean(alpha * log pi - min Q)
  double alpha_loss = 0;
  double mean_q = 0;              // mean of Q1 on the batch
  double entropy = 0;             // -mean(log pi) of the actor's fresh actions
  double alpha = 0;               // temperature after the call
  double target_entropy = 0;      // H* after the call
  double anchor_distance = 0;     // mean ||a - a_anchor||^2 / act_dim on the actor's batches
  double anchor_weight = 0;       // the anchor's weight after the call (0: none)
};

/// Counters saved in checkpoints.
struct AgentCounters {
  std::int64_t critic_steps = 0;  // gradient steps with a critic update
  std::int64_t actor_steps = 0;   // gradient steps with an actor update
  std::int64_t env_steps = 0;     // transitions passed to add_episode
  std::int64_t episodes = 0;      // episodes passed to add_episode
};

class Agent {
 public:
  /// Builds networks (initialised from cfg.seed), optimisers and an empty replay buffer of
  /// cfg.replay_capacity. Sets LibTorch's intra-op threads to cfg.num_threads (process-wide).
  explicit Agent(const SacConfig& cfg);
  ~Agent();
  Agent(Agent&&) noexcept;
  Agent& operator=(Agent&&) noexcept;

  const SacConfig& config() const;

  /// Action for one observation (obs_dim numbers) into `action` (act_dim numbers in [-1, 1]).
  /// deterministic: tanh(mu) (evaluation); otherwise a sample, drawn with the agent's acting RNG.
  void act(const float* obs, float* action, bool deterministic);
  std::vector<float> act(const std::vector<float>& obs, bool deterministic);

  /// Stores a finished episode in the replay buffer (and its file, if attached).
  void add_episode(const Episode& episode);
  ReplayBuffer& replay();
  const ReplayBuffer& replay() const;

  /// True once the replay holds initial_replay_size transitions (updates then do something).
  bool ready() const;
  /// Performs n gradient steps (fewer: none before ready()).
  UpdateStats update(std::int64_t n, UpdateMode mode = UpdateMode::Full);

  double alpha() const;
  /// Target entropy for the current counters.
  double target_entropy() const;
  AgentCounters counters() const;

  /// Writes networks, targets, optimiser states, log_alpha, counters and RNG states (the replay
  /// buffer has its own file). Written to path + ".tmp" and renamed, so a crash leaves the old
  /// checkpoint intact. LibTorch archive format (zip).
  /// `extra`: the caller's own counters, saved in the same file (so that they and the networks
  /// are replaced together, atomically).
  void save_checkpoint(const std::string& path,
                       const std::map<std::string, std::int64_t>& extra = {}) const;
  /// Restores what save_checkpoint wrote (and its extra counters into *extra, when given).
  /// Throws std::runtime_error if the file is unreadable or was written for other dimensions,
  /// hidden layers or activation.
  void load_checkpoint(const std::string& path, std::map<std::string, std::int64_t>* extra = nullptr);
  /// Replaces the actor's parameters by those of an exported policy (export_policy), e.g. to
  /// fine-tune a pre-trained policy with fresh critics. Throws std::runtime_error if the file
  /// is unreadable or was exported for other dimensions, layers, activation or scaling.
  void load_policy(const std::string& path);
  /// Replaces actor, critics, target critics and the temperature by those of a checkpoint
  /// (save_checkpoint), e.g. to fine-tune a pre-trained agent whose value function goes with its
  /// policy. With `optimiser_states` also the three Adam states (moments and step counts), so that
  /// the first steps are scaled by the pre-training's gradient statistics rather than Adam's
  /// sign-like first steps. Counters, RNG states and the replay buffer stay this agent's own (a new
  /// run, with this agent's learning rates). With `critics` false only the actor and the
  /// temperature (and with `optimiser_states` their Adam states): the critics and targets stay
  /// this agent's own, e.g. fresh critics of another form (SacConfig::critic_layer_norm) under a
  /// pre-trained policy. Throws std::runtime_error if the file is unreadable or was written for
  /// other dimensions, layers, activation or scaling, or, with `critics`, for critics of another
  /// form; then nothing changed.
  void load_networks(const std::string& checkpoint_path, bool optimiser_states = false,
                     bool critics = true);
  /// Writes the policy alone (for inference with sac::Policy): dimensions, layers, activation,
  /// actor parameters. Atomic like save_checkpoint.
  void export_policy(const std::string& path) const;

  /// min(Q1, Q2)(s, a) of the online critics for one raw observation and action.
  double q_value(const float* obs, const float* action) const;

  /// Makes the current actor the anchor policy that config().policy_anchor pulls towards (e.g.
  /// the pre-trained policy, right after load_networks). Saved in and restored from checkpoints;
  /// a checkpoint without one clears it.
  void set_anchor_policy();
  bool has_anchor_policy() const;
  /// The anchor's weight at the current counters (0 without an anchor).
  double anchor_weight() const;

  /// Flat copies of parameters, for tests and diagnostics.
  enum class Net { Actor, Critic1, Critic2, Target1, Target2 };
  std::vector<float> parameters(Net net) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace airhockey::sac
