// airhockey-pretrain (also `airhockey pretrain`): SAC pre-training on the in-process hitting task.
//   airhockey pretrain [--config FILE] [--out DIR] [--steps N] [--fresh] [--no-progress]
// Ctrl-C (SIGINT) or SIGTERM stops after the current environment step, drops the unfinished
// episode, checkpoints and exits 0; the same command resumes. After a crash or SIGKILL the same
// command resumes from the last checkpoint and the replay file, losing no completed episode.
#include <cstdio>
#include <exception>
#include <iostream>
#include <string>

#include <CLI/CLI.hpp>

#include "hitting_task/task_config.hpp"
#include "pretrain.hpp"
#include "runtime/shutdown.hpp"

int main(int argc, char** argv) {
  // Before any thread: SIGINT/SIGTERM are waited for on a thread of their own.
  airhockey::runtime::ShutdownSignal shutdown;
  std::cout << std::unitbuf;  // messages reach a redirected log at once
  airhockey::hitting_task::PretrainOptions opt;
  opt.config_path = airhockey::hitting_task::default_config_dir() + "/pretrain.yaml";
  opt.out_dir = "runs/pretrain";
  std::int64_t steps = 0;
  bool no_progress = false;
  CLI::App app{"SAC pre-training of the air hockey hitting task in simulation (resumable)"};
  app.add_option("--config", opt.config_path, "pre-training YAML (configs/hitting_task/*.yaml)");
  app.add_option("--out", opt.out_dir, "run folder: checkpoint, replay, metrics, curve (resumed if present)");
  app.add_option("--steps", steps, "total environment steps (overrides the config)")->check(CLI::PositiveNumber);
  app.add_flag("--fresh", opt.fresh, "discard an existing run in the folder instead of resuming it");
  app.add_flag("--no-progress", no_progress, "no progress bar");
  CLI11_PARSE(app, argc, argv);
  if (steps > 0) opt.total_steps = steps;
  opt.progress = !no_progress;
  try {
    const auto r = airhockey::hitting_task::run_pretrain(
        opt, [&shutdown] { return shutdown.requested(); }, std::cout);
    std::cout << "pretrain: run folder " << opt.out_dir << " (metrics.csv, eval.csv, curve.png, policy.pt)"
              << std::endl;
    return r.interrupted && !shutdown.requested() ? 1 : 0;
  } catch (const std::exception& e) {
    std::cerr << "airhockey-pretrain: " << e.what() << std::endl;
    return 2;
  }
}
