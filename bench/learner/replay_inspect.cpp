// What the learner stored, file by file: the replay files of campaigns (RUN/learner/replay.bin)
// and of finetune_probe (RUN/learner/replay.bin with --run-dir) side by side, to tell the DDS
// pipeline's transitions from the in-process ones.
//   build/bin/replay_inspect FILE [FILE...]
// Per file:
//  - the previous-action block: next_obs's u_prev against r_u * gain * a + (1 - r_u) * u_prev of
//    the transition (the action filter of the observation); the share of transitions off by more
//    than 0.02 (an action the estimator had not received when it assembled the next world state);
//  - the goal ends (absorbing transitions with r_pg > 50): their final reward and the puck's
//    position in the last world state, median and 10th / 90th percentiles;
//  - the reward of every transition, median and 99th percentile.
// r_u and the gains are the task's (configs/hitting_task/task.yaml with the safety config it
// names), as the learner computes them.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "hitting_task/hitting_env.hpp"
#include "hitting_task/task_config.hpp"
#include "observation/observation.hpp"
#include "sac/replay_buffer.hpp"

namespace {
using namespace airhockey;

double quantile(std::vector<double> v, double q) {
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  return v[static_cast<std::size_t>(q * static_cast<double>(v.size() - 1))];
}
}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: replay_inspect REPLAY_FILE [REPLAY_FILE...]\n");
    return 2;
  }
  const hitting_task::HittingTaskConfig task =
      hitting_task::load_task_config(std::string(AIRHOCKEY_SOURCE_DIR) + "/configs/hitting_task/task.yaml");
  const hitting_task::HittingEnv env(task);
  const auto& gain = env.action_gain();
  const double r = env.config().safety.action_filter_ratio;
  namespace ob = observation::obs;
  const std::size_t O = observation::kObservationSize, A = observation::kActionSize;
  for (int f = 1; f < argc; ++f) {
    std::size_t episodes = 0, transitions = 0, off = 0;
    std::vector<double> rewards, goal_reward, goal_x, goal_y;
    try {
      const auto report = sac::ReplayBuffer::read_file(argv[f], [&](const sac::Episode& e) {
        if (e.obs_dim != O || e.act_dim != A) throw std::runtime_error("not a hitting-task replay (dimensions)");
        ++episodes;
        for (std::size_t k = 0; k < e.size(); ++k) {
          ++transitions;
          const float* o = &e.obs[k * O];
          const float* n = &e.next_obs[k * O];
          const float* a = &e.actions[k * A];
          double worst = 0;
          for (std::size_t j = 0; j < A; ++j) {
            const double expected = r * gain[j] * a[j] + (1.0 - r) * o[ob::kPreviousAction + j];
            worst = std::max(worst, std::abs(n[ob::kPreviousAction + j] - expected));
          }
          off += worst > 0.02 ? 1 : 0;
          rewards.push_back(e.rewards[k]);
          if (e.terminals[k] && e.rewards[k] > 50) {
            goal_reward.push_back(e.rewards[k]);
            goal_x.push_back(n[ob::kPuckPose + 0]);
            goal_y.push_back(std::abs(n[ob::kPuckPose + 1]));
          }
        }
      });
      std::printf("%s: %zu episodes, %zu transitions%s\n", argv[f], episodes, transitions,
                  report.torn_tail() ? " (a torn tail left out)" : "");
    } catch (const std::exception& e) {
      std::fprintf(stderr, "%s: %s\n", argv[f], e.what());
      return 1;
    }
    std::printf("  previous action off by > 0.02: %zu of %zu (%.2f %%)\n", off, transitions,
                transitions ? 100.0 * static_cast<double>(off) / static_cast<double>(transitions) : 0.0);
    std::printf("  goal ends: %zu; final reward p10 / p50 / p90 %.1f / %.1f / %.1f; puck x %.3f / %.3f / %.3f m, "
                "|y| p50 / p90 %.3f / %.3f m\n",
                goal_reward.size(), quantile(goal_reward, 0.1), quantile(goal_reward, 0.5), quantile(goal_reward, 0.9),
                quantile(goal_x, 0.1), quantile(goal_x, 0.5), quantile(goal_x, 0.9), quantile(goal_y, 0.5),
                quantile(goal_y, 0.9));
    std::printf("  reward per transition p50 / p99 %.2f / %.2f\n", quantile(rewards, 0.5), quantile(rewards, 0.99));
  }
  return 0;
}
