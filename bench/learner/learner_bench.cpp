// The learner service's two costs, on its own code path (learner::EpisodicLearner, the object the
// service calls in its DDS callback and its worker):
//  - act: one world state -> one action (observation copy, policy forward pass, the tangent
//    action), per world state of a 500-step episode; medians and percentiles of 5 episodes;
//  - the update batch after a 500-step training episode (499 gradient steps, full SAC, the paper's
//    Table VI settings, then the checkpoint), against the replay warm-up size filled first.
// The service adds the DDS read and write around act; its own arrival-to-write figures are in its
// LearnerStatus (act_latency_median_us / p99) and in its log at exit.
//   build/bin/learner_bench [--episodes 5] [--steps 500]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <vector>

#include <CLI/CLI.hpp>

#include "learner/episodic_learner.hpp"

namespace {
namespace fs = std::filesystem;
double pct(std::vector<double> v, double p) {
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<std::size_t>(p * static_cast<double>(v.size())))];
}
}  // namespace

int main(int argc, char** argv) {
  using namespace airhockey;
  int episodes = 5, steps = 500;
  CLI::App app{"learner act latency and update batch time"};
  app.add_option("--episodes", episodes)->check(CLI::Range(1, 1000));
  app.add_option("--steps", steps)->check(CLI::Range(10, 10000));
  CLI11_PARSE(app, argc, argv);
  std::string dir = (fs::temp_directory_path() / "learner_bench_XXXXXX").string();
  if (!mkdtemp(dir.data())) return 1;
  const std::string src = AIRHOCKEY_SOURCE_DIR;
  learner::LearnerConfig c;
  c.task_file = src + "/configs/hitting_task/task.yaml";
  c.sac_file = src + "/configs/sac/finetune.yaml";
  c.initial_policy = src + "/configs/policy/pretrained_nominal.pt";
  c.state_dir = dir + "/state";
  c.fsync = true;
  learner::EpisodicLearner l(c);
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<double> u(-0.5, 0.5);
  std::vector<double> act_us, update_s, store_ms;
  std::array<double, 7> a{}, t{};
  // Collection episodes first, to pass the replay's warm-up size (4096 in finetune.yaml).
  const int warm = 4096 / (steps - 1) + 1;
  for (int e = 0; e < warm + episodes; ++e) {
    const bool train = e >= warm;
    l.start_episode(static_cast<std::uint64_t>(e + 1), train ? learner::EpisodeKind::kTrain : learner::EpisodeKind::kCollect);
    for (int k = 1; k <= steps; ++k) {
      learner::WorldInput w;
      w.step = static_cast<std::uint32_t>(k);
      for (auto& o : w.observation) o = u(rng);
      w.puck_x = -0.5 + 0.001 * k;
      w.mallet_x = -0.8;
      const auto t0 = std::chrono::steady_clock::now();
      l.act(w, a, t);
      const auto t1 = std::chrono::steady_clock::now();
      if (train) act_us.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count());
    }
    const auto s0 = std::chrono::steady_clock::now();
    const auto out = l.end_episode(static_cast<std::uint32_t>(steps), false);
    const auto s1 = std::chrono::steady_clock::now();
    if (train) store_ms.push_back(std::chrono::duration<double, std::milli>(s1 - s0).count());
    if (out.update_due) {
      const auto b = l.run_update(static_cast<std::int64_t>(out.transitions));
      update_s.push_back(b.wall_s);
      std::printf("episode %d: %zu transitions stored in %.2f ms (fsync), update batch of %lld gradient steps + checkpoint in %.3f s\n",
                  e + 1, out.transitions, store_ms.back(), static_cast<long long>(b.steps), b.wall_s);
    }
  }
  std::printf("act (world state -> action, %zu samples): median %.1f us, p90 %.1f us, p99 %.1f us, max %.1f us\n",
              act_us.size(), pct(act_us, 0.5), pct(act_us, 0.9), pct(act_us, 0.99), pct(act_us, 1.0));
  std::printf("update batch after a %d-step episode (%d batches): median %.3f s, max %.3f s\n", steps,
              static_cast<int>(update_s.size()), pct(update_s, 0.5), pct(update_s, 1.0));
  std::printf("storing the episode (replay record + ledger, fsync): median %.2f ms, max %.2f ms\n", pct(store_ms, 0.5),
              pct(store_ms, 1.0));
  fs::remove_all(dir);
  return 0;
}
