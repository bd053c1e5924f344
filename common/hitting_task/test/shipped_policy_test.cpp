// The shipped pre-trained policy (configs/policy/pretrained_nominal.pt, provenance in
// configs/policy/pretrained_nominal.yaml) loads with its observation scaling and scores on
// nominal evaluation starts in process, through the safety action path, within the bounds.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include <yaml-cpp/yaml.h>

#include "hitting_task/hitting_env.hpp"
#include "hitting_task/task_config.hpp"
#include "sac/policy.hpp"

namespace ht = airhockey::hitting_task;

namespace {
std::string policy_dir() { return std::string(AIRHOCKEY_SOURCE_DIR) + "/configs/policy"; }
}  // namespace

TEST(ShippedPolicy, ScoresOnNominalEvaluationStarts) {
  const YAML::Node provenance = YAML::LoadFile(policy_dir() + "/pretrained_nominal.yaml");
  const int episodes = 50;
  const double expected = provenance["evaluation"]["nominal_success"].as<double>();
  const airhockey::sac::Policy policy = airhockey::sac::Policy::load(policy_dir() + "/pretrained_nominal.pt");
  ASSERT_EQ(policy.obs_dim(), static_cast<std::int64_t>(ht::kObservationSize));
  ASSERT_EQ(policy.act_dim(), static_cast<std::int64_t>(ht::kActionSize));
  ht::HittingEnv env(ht::load_task_config(ht::default_config_dir() + "/task.yaml"));
  std::mt19937_64 rng(1000);  // the pre-training evaluation's starts
  std::array<float, ht::kObservationSize> obs{};
  std::array<float, ht::kActionSize> act{};
  int successes = 0, hits = 0;
  double worst = -1e9;
  std::vector<double> hit_speed;
  for (int e = 0; e < episodes; ++e) {
    const auto start = env.sample_start(rng);
    ht::Observation o = env.reset(start[0], start[1]);
    while (!env.done()) {
      for (std::size_t i = 0; i < obs.size(); ++i) obs[i] = static_cast<float>(o[i]);
      policy.act(obs.data(), act.data());
      ht::Action a{};
      for (std::size_t i = 0; i < a.size(); ++i) a[i] = act[i];
      o = env.step(a).observation;
    }
    successes += env.episode_stats().success ? 1 : 0;
    hits += env.episode_stats().mallet_hits > 0 ? 1 : 0;
    worst = std::max(worst, env.episode_stats().max_constraint);
    if (env.episode_stats().mallet_speed_at_hit >= 0) hit_speed.push_back(env.episode_stats().mallet_speed_at_hit);
  }
  std::sort(hit_speed.begin(), hit_speed.end());
  const double median_speed = hit_speed.empty() ? -1.0 : hit_speed[hit_speed.size() / 2];
  const double rate = static_cast<double>(successes) / episodes;
  std::printf("shipped policy: success %.2f over %d nominal starts (provenance: %.2f over 100), %d hits, mallet at "
              "the hit %.3f m/s median, largest constraint %+.3e\n",
              rate, episodes, expected, hits, median_speed, worst);
  // A deterministic policy on a deterministic simulator: the evaluation has one answer, recorded
  // in the provenance (evaluation.test_first_50). Only a change of the policy or of the path moves
  // it; such a change updates the record with the command's new figures.
  const YAML::Node exact = provenance["evaluation"]["test_first_50"];
  ASSERT_TRUE(exact) << "pretrained_nominal.yaml: evaluation.test_first_50 missing";
  EXPECT_EQ(successes, exact["successes"].as<int>());
  EXPECT_EQ(hits, exact["hits"].as<int>());
  // Printed with 3 decimals in the record.
  EXPECT_NEAR(median_speed, exact["mallet_speed_at_hit_median_m_s"].as<double>(), 5e-4);
  EXPECT_GE(rate, expected - 0.1) << "against the 100-start figure of the provenance";
  // The README's figure for the learned policy: 1.63 m/s median at the hit (goal >= 1.5 m/s).
  EXPECT_GE(median_speed, 1.5);
  // The project's 1 mm goal (measured -2.4e-3: the residual margin keeps it inside).
  EXPECT_LT(worst, 1e-3);
}
