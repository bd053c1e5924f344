#pragma once
// Configuration of the SAC learner. Defaults are the paper's simulation pre-training
// (Table V of the ATACOM paper), except the replay capacity (150 000, Table VI).
// Loaded from YAML with airhockey::config::load_config_file<SacConfig>(path).

#include <cstdint>
#include <string>
#include <vector>

#include "config/config.hpp"

namespace airhockey::sac {

/// Target entropy H* for the temperature loss, as a function of a counter.
///  type "constant": H* = start.
///  type "linear":   H* goes linearly from `start` to `end` over `steps` counts of `unit`
///                   and stays at `end` afterwards (Table VI: -2 -> -7).
///  unit "updates":  counter = actor updates done so far;
///  unit "episodes": counter = episodes added to the agent's replay buffer.
struct EntropyScheduleConfig {
  std::string type = "constant";
  double start = -2.0;
  double end = -7.0;
  std::int64_t steps = 1;
  std::string unit = "updates";

  /// H* at counter value `count` (count >= 0).
  double at(std::int64_t count) const;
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

void read_config(config::Node& node, EntropyScheduleConfig& c);
void read_config(config::Node& node, SacConfig& c);

}  // namespace airhockey::sac
