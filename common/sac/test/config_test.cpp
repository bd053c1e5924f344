// SacConfig from YAML: the shipped files, and clear errors for bad ones.
#include <gtest/gtest.h>

#include <cstdlib>

#include "config/config.hpp"
#include "sac/config.hpp"

namespace sac = airhockey::sac;
namespace cfg = airhockey::config;

namespace {
std::string source_dir() {
  const char* s = std::getenv("AIRHOCKEY_SOURCE_DIR");
  return s ? s : AIRHOCKEY_SOURCE_DIR_FALLBACK;
}
}  // namespace

TEST(SacConfig, DefaultYamlEqualsStructDefaults) {
  const auto c = cfg::load_config_file<sac::SacConfig>(source_dir() + "/configs/sac/default.yaml");
  const sac::SacConfig d;
  EXPECT_EQ(c.obs_dim, d.obs_dim);
  EXPECT_EQ(c.act_dim, d.act_dim);
  EXPECT_EQ(c.hidden, d.hidden);
  EXPECT_EQ(c.activation, d.activation);
  EXPECT_EQ(c.actor_lr, d.actor_lr);
  EXPECT_EQ(c.critic_lr, d.critic_lr);
  EXPECT_EQ(c.alpha_lr, d.alpha_lr);
  EXPECT_EQ(c.tau, d.tau);
  EXPECT_EQ(c.batch_size, d.batch_size);
  EXPECT_EQ(c.replay_capacity, 150000);
  EXPECT_EQ(c.initial_replay_size, d.initial_replay_size);
  EXPECT_EQ(c.warmup_transitions, d.warmup_transitions);
  EXPECT_EQ(c.critic_loss, d.critic_loss);
  EXPECT_EQ(c.target_entropy.type, "constant");
  EXPECT_EQ(c.target_entropy.start, -2.0);
}

TEST(SacConfig, FinetuneYamlHasTableSix) {
  const auto c = cfg::load_config_file<sac::SacConfig>(source_dir() + "/configs/sac/finetune.yaml");
  EXPECT_EQ(c.initial_replay_size, 4096);
  EXPECT_EQ(c.warmup_transitions, 4096);
  EXPECT_EQ(c.replay_capacity, 150000);
  EXPECT_EQ(c.actor_lr, 1e-4);
  EXPECT_EQ(c.critic_lr, 1e-4);
  EXPECT_EQ(c.critic_loss, "huber");
  EXPECT_EQ(c.target_entropy.type, "linear");
  EXPECT_EQ(c.target_entropy.start, -2.0);
  EXPECT_EQ(c.target_entropy.end, -7.0);
  // The fine-tuning settings measured in docs/campaign.md.
  EXPECT_EQ(c.n_step, 3);
  EXPECT_EQ(c.critic_steps_per_update, 1);
  EXPECT_EQ(c.policy_anchor.type, "constant");
  EXPECT_DOUBLE_EQ(c.policy_anchor.at(0), 1.0);
  EXPECT_DOUBLE_EQ(c.policy_anchor.at(5000), 1.0);
}

TEST(SacConfig, PretrainYamlHasTableFive) {
  const auto c = cfg::load_config_file<sac::SacConfig>(source_dir() + "/configs/sac/pretrain.yaml");
  EXPECT_EQ(c.replay_capacity, 200000);
  EXPECT_EQ(c.actor_lr, 3e-4);
  EXPECT_EQ(c.alpha_lr, 5e-5);
  EXPECT_EQ(c.activation, "selu");
  EXPECT_EQ(c.hidden, (std::vector<std::int64_t>{128, 128, 128}));
}

TEST(SacConfig, ErrorsNameTheKey) {
  auto expect_error = [](const std::string& yaml, const std::string& key) {
    try {
      cfg::load_config_string<sac::SacConfig>(yaml, "test.yaml");
      ADD_FAILURE() << "accepted: " << yaml;
    } catch (const cfg::ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find(key), std::string::npos) << e.what();
    }
  };
  expect_error("activation: tanh\n", "activation");
  expect_error("batch_size: 0\n", "batch_size");
  expect_error("bogus: 1\n", "bogus");
  expect_error("target_entropy: {type: cosine}\n", "target_entropy.type");
  expect_error("target_entropy: {tpye: linear}\n", "target_entropy.tpye");
  expect_error("hidden: [128, 0]\n", "hidden");
  expect_error("initial_replay_size: 300000\n", "initial_replay_size must be <= replay_capacity");
}

TEST(SacConfig, ParsesNestedSchedule) {
  const auto c = cfg::load_config_string<sac::SacConfig>(
      "hidden: [64, 32]\nactivation: relu\ncritic_loss: huber\nhuber_delta: 2.5\n"
      "target_entropy: {type: linear, start: -1, end: -3, steps: 10, unit: episodes}\n",
      "inline.yaml");
  EXPECT_EQ(c.hidden, (std::vector<std::int64_t>{64, 32}));
  EXPECT_EQ(c.activation, "relu");
  EXPECT_EQ(c.huber_delta, 2.5);
  EXPECT_EQ(c.target_entropy.unit, "episodes");
  EXPECT_DOUBLE_EQ(c.target_entropy.at(5), -2.0);
}

TEST(SacConfig, ParsesTheFineTuningSettingsAndNamesTheirErrors) {
  const auto c = cfg::load_config_string<sac::SacConfig>(
      "critic_steps_per_update: 4\nn_step: 3\n"
      "policy_anchor: {type: linear, start: 2.0, end: 0.0, steps: 400, unit: episodes}\n",
      "inline.yaml");
  EXPECT_EQ(c.critic_steps_per_update, 4);
  EXPECT_EQ(c.n_step, 3);
  EXPECT_EQ(c.policy_anchor.unit, "episodes");
  EXPECT_DOUBLE_EQ(c.policy_anchor.at(100), 1.5);
  EXPECT_DOUBLE_EQ(c.policy_anchor.at(1000), 0.0);
  const sac::SacConfig plain;  // defaults: plain SAC
  EXPECT_EQ(plain.critic_steps_per_update, 1);
  EXPECT_EQ(plain.n_step, 1);
  EXPECT_DOUBLE_EQ(plain.policy_anchor.at(0), 0.0);
  EXPECT_DOUBLE_EQ(plain.target_entropy.start, -2.0);
  for (const auto& [yaml, key] : std::vector<std::pair<std::string, std::string>>{
           {"critic_steps_per_update: 0\n", "critic_steps_per_update"},
           {"n_step: 0\n", "n_step"},
           {"policy_anchor: {start: -1}\n", "policy_anchor.start"},
           {"policy_anchor: {unit: minutes}\n", "policy_anchor.unit"}}) {
    try {
      cfg::load_config_string<sac::SacConfig>(yaml, "test.yaml");
      ADD_FAILURE() << "accepted: " << yaml;
    } catch (const cfg::ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find(key), std::string::npos) << e.what();
    }
  }
}
