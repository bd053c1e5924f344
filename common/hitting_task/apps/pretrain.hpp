#pragma once
// In-process pre-training of SAC on the hitting task (the paper's simulation pre-training,
// Section VII-D/E): collect an episode with the stochastic policy, store it, then as many
// gradient steps as the episode had; evaluate the deterministic policy periodically on fixed
// starts; checkpoint; write metrics; resume after Ctrl-C or a crash.
//
// Run folder (out_dir):
//   replay.bin      the replay file (sac::ReplayBuffer, appended + fsync'ed per episode): the
//                   record of completed episodes
//   agent.ckpt      SAC checkpoint (networks, optimisers, temperature, RNG states)
//   progress.yaml   episodes and environment steps the checkpoint includes
//   metrics.csv     one row per training episode (written before the episode enters the replay)
//   eval.csv        one row per evaluation
//   policy.pt       the exported policy of the latest evaluation (and of the end)
//   curve.gp, curve.png   the learning curve (gnuplot)
// Per episode: rollout -> metrics row (flushed) -> replay record (fsync) -> updates ->
// checkpoint (every checkpoint_every_episodes) -> evaluation when due. On resume the replay
// decides which episodes are complete: metrics rows beyond it are dropped, the updates owed for
// episodes after the checkpoint are done, and the run goes on from the next episode.

#include <cstdint>
#include <functional>
#include <iosfwd>
#include <optional>
#include <string>

#include "config/config.hpp"
#include "hitting_task/task_config.hpp"
#include "sac/config.hpp"

namespace airhockey::hitting_task {

struct PretrainConfig {
  std::string task_file;  ///< hitting task YAML (relative to the pre-training file)
  std::string sac_file;   ///< SAC YAML (relative to the pre-training file)
  HittingTaskConfig task;  ///< loaded from task_file
  sac::SacConfig sac;      ///< loaded from sac_file
  std::int64_t total_steps = 20000;       ///< environment steps of the whole run
  std::int64_t eval_every_steps = 5000;   ///< an evaluation at 0, N, 2N, ... steps and at the end
  int eval_episodes = 10;                 ///< deterministic episodes per evaluation
  std::uint64_t eval_seed = 1000;         ///< seed of the evaluation starts (the same every time)
  int checkpoint_every_episodes = 1;
  int success_window = 100;               ///< training episodes in the rolling success rate
  bool plot = true;                       ///< draw curve.png with gnuplot after each evaluation
  double progress_interval_s = 0.5;       ///< progress refresh (a line per 20 x this when not a tty)
  /// A fresh run starts from this agent checkpoint's networks and temperature
  /// (sac::Agent::load_networks: counters, replay and Adam states its own) instead of random
  /// networks; empty: random. For continuing a pre-trained agent after a change of the task or
  /// the action path. Ignored when the run folder resumes (its own checkpoint wins).
  std::string initial_agent;
};
void read_config(config::Node& node, PretrainConfig& c);
PretrainConfig load_pretrain_config(const std::string& path);

struct PretrainOptions {
  std::string config_path;
  std::string out_dir;
  std::optional<std::int64_t> total_steps;  ///< overrides the config
  bool fresh = false;                       ///< delete an existing run in out_dir first
  bool progress = true;                     ///< progress bar on stderr
};

struct PretrainResult {
  bool resumed = false;
  std::int64_t resumed_episode = 0, resumed_steps = 0;  ///< where it went on from
  std::int64_t episodes = 0, env_steps = 0;             ///< at the end
  bool interrupted = false;
  double last_eval_success = -1;
};

/// Runs (or resumes) the pre-training; `stop` is polled between environment steps. Messages to
/// `log`. Throws on configuration or file errors.
PretrainResult run_pretrain(const PretrainOptions& options, const std::function<bool()>& stop, std::ostream& log);

}  // namespace airhockey::hitting_task
