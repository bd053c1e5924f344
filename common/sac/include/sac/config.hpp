#pragma once
// Configuration of the SAC learner. Defaults are the paper's simulation pre-training
// (Table V of the ATACOM paper), except the replay capacity (150 000, Table VI).
// Loaded from YAML with airhockey::config::load_config_file<SacConfig>(path).

#include <cstdint>
#include <string>
#include <vector>

#include "config/config.hpp"

namespace airhockey::sac {

/// A number that follows a counter: constant, or linear from `start` to `end` over `steps`
/// counts of `unit`, then `end`.
///  unit "updates":  counter = actor updates done so far;
///  unit "episodes": counter = episodes added to the agent's replay buffer.
struct ScheduleConfig {
  std::string type = "constant";  // "constant" or "linear"
  double start = 0.0;
  double end = 0.0;
  std::int64_t steps = 1;
  std::string unit = "updates";

  /// The value at counter value `count` (count >= 0).
  double at(std::int64_t count) const;
};

/// Target entropy H* for the temperature loss (Table VI: linear -2 -> -7).
struct EntropyScheduleConfig : ScheduleConfig {
  EntropyScheduleConfig() {
    start = -2.0;
    end = -7.0;
  }
};

struct SacConfig {
  // Dimensions of the observation and of the action. Actions are in [-1, 1]^act_dim (tanh).
  std::int64_t obs_dim = 33;
  std::int64_t act_dim = 7;
  /// Observation scaling inside the agent: every network (and the exported policy) sees
  /// 2 (o - low) / (high - low) - 1, so that the task's fixed bounds map to [-1, 1]; the replay
  /// keeps the raw observations. Empty (both): no scaling. Otherwise obs_dim entries each,
  /// high > low. Set by the task (hitting_task::HittingEnv::observation_bounds), not YAML;
  /// saved in checkpoints and exported policies.
  std::vector<double> observation_low, observation_high;

  // Networks: hidden layer widths and activation, shared by actor and critics.
  std::vector<std::int64_t> hidden = {128, 128, 128};
  std::string activation = "selu";  // "selu" or "relu"
  double log_std_min = -20.0;       // clamp of the policy's log standard deviation
  double log_std_max = 2.0;

  // Learning.
  double gamma = 0.99;       // discount; not in the paper's tables, the usual SAC value
  double tau = 0.001;        // soft target update ratio ("target network update ratio")
  double actor_lr = 3e-4;    // Adam learning rates
  double critic_lr = 3e-4;
  double alpha_lr = 5e-5;
  double initial_alpha = 1.0;  // temperature at start (log_alpha = log(initial_alpha))
  std::int64_t batch_size = 64;
  std::string critic_loss = "mse";  // "mse" or "huber"
  double huber_delta = 1.0;         // delta of the Huber loss (paper's L_delta)
  EntropyScheduleConfig target_entropy;

  // Fine-tuning mechanisms (docs/sac.md, "Fine-tuning settings"); the defaults are plain SAC.
  /// Critic gradient steps per actor step: update(n) makes n * critic_steps_per_update critic
  /// steps and n actor steps (each actor step after its group of critic steps).
  std::int64_t critic_steps_per_update = 1;
  /// n-step TD targets: y = sum_{j<m} gamma^j r_{t+j} + gamma^m (Q' - alpha log pi)(s_{t+m}),
  /// m = n_step or fewer where the episode (or the stored run of consecutive transitions) ends.
  std::int64_t n_step = 1;
  /// Weight w of the pull towards the anchor policy (set_anchor_policy): the actor's loss gains
  /// w * mean|min Q| * mean_b ||a - tanh(mu_anchor(s))||^2 / act_dim (a: policy_anchor_action),
  /// with |min Q| taken on the
  /// batch and not differentiated (so that w is free of the returns' scale, as in TD3+BC).
  /// 0 (the default): no pull.
  ScheduleConfig policy_anchor;
  /// Which action the anchor pulls: "sampled", a = tanh(mu + sigma eps) (the loss above; it
  /// also shrinks sigma, so that the temperature climbs to hold the entropy), or "mean",
  /// tanh(mu) alone (the log-std left to the entropy term).
  std::string policy_anchor_action = "sampled";
  /// Layer normalisation (learned gain and bias) after each hidden linear map of the critics,
  /// before the activation (RLPD's critics: bounded values away from the data). Part of the
  /// networks' form: a checkpoint of critics without it gives its actor and temperature only
  /// (Agent::load_networks with critics false; the learner's initial_agent_critics).
  bool critic_layer_norm = false;

  // Warm-up: no gradient step until the replay holds initial_replay_size transitions; only
  // the critics are trained until it holds more than warmup_transitions (MushroomRL's rule).
  std::int64_t initial_replay_size = 10000;
  std::int64_t warmup_transitions = 10000;
  std::int64_t replay_capacity = 150000;

  // Reproducibility and threads. num_threads sets LibTorch's intra-op threads (process-wide).
  std::uint64_t seed = 0;
  std::int64_t num_threads = 1;
  // Threads of OpenBLAS's own pool (process-wide, set through openblas_set_num_threads when the
  // loaded BLAS is OpenBLAS); 0 leaves it alone. 1 avoids oversubscription: LibTorch's OpenMP
  // threads plus OpenBLAS's pthreads made two threads ~3x slower than one (docs/sac.md).
  std::int64_t blas_threads = 1;

  /// Throws std::invalid_argument if fields are inconsistent (checked also by read_config).
  void validate() const;
};

void read_config(config::Node& node, ScheduleConfig& c);
void read_config(config::Node& node, SacConfig& c);

}  // namespace airhockey::sac
