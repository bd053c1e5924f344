// The SAC agent: warm-up rules, value-only mode, soft targets, temperature schedule, actions,
// checkpoints (bit-identical continuation) and the exported policy.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <random>

#include <torch/torch.h>

#include "sac/agent.hpp"
#include "sac/policy.hpp"
#include "test_util.hpp"

namespace sac = airhockey::sac;
using sac::Agent;
using Net = sac::Agent::Net;
using sac_test::TempDir;

namespace {

sac::SacConfig small_config() {
  sac::SacConfig c;
  c.obs_dim = 5;
  c.act_dim = 2;
  c.hidden = {32, 32};
  c.batch_size = 16;
  c.initial_replay_size = 100;
  c.warmup_transitions = 200;
  c.replay_capacity = 1000;
  c.tau = 0.01;
  c.actor_lr = 1e-3;
  c.critic_lr = 1e-3;
  c.alpha_lr = 1e-3;
  c.seed = 42;
  c.num_threads = 1;
  return c;
}

// Random transitions, deterministic in `seed`.
sac::Episode random_episode(const sac::SacConfig& c, std::size_t length, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<float> N(0.0f, 1.0f);
  sac::Episode e(static_cast<std::size_t>(c.obs_dim), static_cast<std::size_t>(c.act_dim));
  std::vector<float> o(e.obs_dim), a(e.act_dim), n(e.obs_dim);
  for (std::size_t t = 0; t < length; ++t) {
    for (auto& x : o) x = N(rng);
    for (auto& x : n) x = N(rng);
    for (auto& x : a) x = std::tanh(N(rng));
    e.add(o, a, N(rng), n, t + 1 == length);
  }
  return e;
}

bool same(const std::vector<float>& a, const std::vector<float>& b) { return a == b; }

}  // namespace

TEST(Agent, WarmupRules) {
  const auto c = small_config();
  Agent agent(c);
  const auto actor0 = agent.parameters(Net::Actor);
  const auto critic0 = agent.parameters(Net::Critic1);
  agent.add_episode(random_episode(c, 99, 1));
  EXPECT_FALSE(agent.ready());
  auto s = agent.update(10);
  EXPECT_EQ(s.critic_steps, 0);
  EXPECT_TRUE(same(agent.parameters(Net::Critic1), critic0));

  agent.add_episode(random_episode(c, 101, 2));  // 200 transitions: ready, still warming up
  EXPECT_TRUE(agent.ready());
  s = agent.update(10);
  EXPECT_EQ(s.critic_steps, 10);
  EXPECT_EQ(s.actor_steps, 0);
  EXPECT_FALSE(same(agent.parameters(Net::Critic1), critic0));
  EXPECT_TRUE(same(agent.parameters(Net::Actor), actor0));
  EXPECT_EQ(agent.alpha(), 1.0);

  agent.add_episode(random_episode(c, 1, 3));  // 201 > warmup_transitions
  s = agent.update(10);
  EXPECT_EQ(s.actor_steps, 10);
  EXPECT_FALSE(same(agent.parameters(Net::Actor), actor0));
  EXPECT_NE(agent.alpha(), 1.0);
  EXPECT_TRUE(std::isfinite(s.critic_loss) && std::isfinite(s.actor_loss));
  const auto k = agent.counters();
  EXPECT_EQ(k.critic_steps, 20);
  EXPECT_EQ(k.actor_steps, 10);
  EXPECT_EQ(k.env_steps, 201);
  EXPECT_EQ(k.episodes, 3);
}

TEST(Agent, ValueOnlyModeLeavesActorAndTemperatureUnchanged) {
  auto c = small_config();
  c.critic_loss = "huber";
  Agent agent(c);
  agent.add_episode(random_episode(c, 400, 4));
  const auto actor0 = agent.parameters(Net::Actor);
  const auto critic0 = agent.parameters(Net::Critic2);
  const auto target0 = agent.parameters(Net::Target2);
  const double alpha0 = agent.alpha();
  const auto s = agent.update(25, sac::UpdateMode::ValueOnly);
  EXPECT_EQ(s.critic_steps, 25);
  EXPECT_EQ(s.actor_steps, 0);
  EXPECT_TRUE(same(agent.parameters(Net::Actor), actor0));
  EXPECT_EQ(agent.alpha(), alpha0);
  EXPECT_FALSE(same(agent.parameters(Net::Critic2), critic0));
  EXPECT_FALSE(same(agent.parameters(Net::Target2), target0));
  // Then a full update does move the actor.
  agent.update(1);
  EXPECT_FALSE(same(agent.parameters(Net::Actor), actor0));
}

TEST(Agent, TargetsStartEqualAndFollowSoftly) {
  auto c = small_config();
  c.tau = 0.2;
  Agent agent(c);
  EXPECT_TRUE(same(agent.parameters(Net::Target1), agent.parameters(Net::Critic1)));
  agent.add_episode(random_episode(c, 300, 5));
  const auto t0 = agent.parameters(Net::Target1);
  agent.update(1);
  const auto t1 = agent.parameters(Net::Target1);
  const auto q1 = agent.parameters(Net::Critic1);
  for (std::size_t i = 0; i < t1.size(); ++i)
    ASSERT_NEAR(t1[i], 0.2 * q1[i] + 0.8 * t0[i], 1e-6) << i;
  EXPECT_FALSE(same(t1, q1));
}

TEST(Agent, TemperatureMovesTowardsTargetEntropyAndScheduleFollowsCounters) {
  auto c = small_config();
  c.target_entropy.type = "linear";
  c.target_entropy.start = -2;
  c.target_entropy.end = -7;
  c.target_entropy.steps = 10;
  Agent agent(c);
  agent.add_episode(random_episode(c, 300, 6));
  EXPECT_DOUBLE_EQ(agent.target_entropy(), -2.0);
  agent.update(5);
  EXPECT_DOUBLE_EQ(agent.target_entropy(), -4.5);
  agent.update(20);
  EXPECT_DOUBLE_EQ(agent.target_entropy(), -7.0);

  // Entropy far above the target (a wide initial policy, H* = -7): alpha must decrease.
  const double a0 = agent.alpha();
  const auto s = agent.update(20);
  EXPECT_GT(s.entropy, -7.0);
  EXPECT_LT(agent.alpha(), a0);

  auto ce = c;
  ce.target_entropy.unit = "episodes";
  ce.target_entropy.steps = 4;
  Agent by_episode(ce);
  for (int i = 0; i < 2; ++i) by_episode.add_episode(random_episode(ce, 10, 7 + static_cast<std::uint64_t>(i)));
  EXPECT_DOUBLE_EQ(by_episode.target_entropy(), -4.5);
}

TEST(Agent, ActionsAreBoundedDeterministicModeIsRepeatable) {
  const auto c = small_config();
  Agent agent(c);
  const std::vector<float> obs = {0.5f, -1.0f, 2.0f, 0.0f, 3.0f};
  const auto d1 = agent.act(obs, true), d2 = agent.act(obs, true);
  EXPECT_EQ(d1, d2);
  bool differs = false;
  for (int i = 0; i < 20; ++i) {
    const auto s = agent.act(obs, false);
    for (float x : s) EXPECT_TRUE(x >= -1.0f && x <= 1.0f);
    differs |= s != d1;
  }
  EXPECT_TRUE(differs);
  EXPECT_THROW(agent.act(std::vector<float>(4), true), std::invalid_argument);
}

// Train, checkpoint, train more; a fresh agent that loads the checkpoint and the replay file
// and gets the same later episodes ends bit-identical: every network, target, temperature,
// counter and RNG (the next stochastic action).
TEST(Agent, CheckpointContinuationIsBitIdentical) {
  TempDir dir;
  const auto c = small_config();
  const auto replay = dir.file("replay.bin"), ckpt = dir.file("agent.pt");

  Agent a(c);
  a.replay().attach_file(replay, {});
  for (std::uint64_t e = 0; e < 5; ++e) a.add_episode(random_episode(c, 50, 100 + e));
  a.update(60);
  a.act(std::vector<float>(5, 0.1f), false);
  a.save_checkpoint(ckpt);
  a.replay().detach_file();

  Agent b(c);  // same seed, but everything comes from the files
  b.replay().attach_file(replay, {});
  b.load_checkpoint(ckpt);
  EXPECT_EQ(b.replay().size(), a.replay().size());

  for (Agent* x : {&a, &b}) {
    x->add_episode(random_episode(c, 40, 999));
    x->update(40);
    x->add_episode(random_episode(c, 30, 1000));
    x->update(30, sac::UpdateMode::ValueOnly);
    x->update(10);
  }
  for (Net n : {Net::Actor, Net::Critic1, Net::Critic2, Net::Target1, Net::Target2})
    EXPECT_TRUE(same(a.parameters(n), b.parameters(n))) << "net " << static_cast<int>(n);
  EXPECT_EQ(a.alpha(), b.alpha());
  EXPECT_EQ(a.counters().actor_steps, b.counters().actor_steps);
  EXPECT_EQ(a.counters().episodes, b.counters().episodes);
  const std::vector<float> obs(5, 0.3f);
  EXPECT_EQ(a.act(obs, false), b.act(obs, false));

  // And an agent that did not load the checkpoint is different (the test can fail).
  Agent fresh(c);
  fresh.replay().attach_file(replay, {});
  fresh.update(80);
  EXPECT_FALSE(same(fresh.parameters(Net::Actor), a.parameters(Net::Actor)));
}

TEST(Agent, CheckpointErrors) {
  TempDir dir;
  const auto c = small_config();
  Agent a(c);
  a.save_checkpoint(dir.file("a.pt"));
  auto other = c;
  other.hidden = {16, 16};
  Agent b(other);
  EXPECT_THROW(b.load_checkpoint(dir.file("a.pt")), std::runtime_error);
  EXPECT_THROW(b.load_checkpoint(dir.file("missing.pt")), std::runtime_error);
  std::ofstream(dir.file("junk.pt")) << "not a checkpoint";
  EXPECT_THROW(a.load_checkpoint(dir.file("junk.pt")), std::runtime_error);
  a.export_policy(dir.file("policy.pt"));
  EXPECT_THROW(a.load_checkpoint(dir.file("policy.pt")), std::runtime_error);
}

// A new agent that starts from a trained agent's networks: every network and the temperature are
// the trained one's, counters and optimiser states are its own (fresh), and a file of other
// dimensions, a policy file or junk is refused without changing the agent.
TEST(Agent, LoadNetworksTakesNetworksAndTemperatureOnly) {
  TempDir dir;
  auto c = small_config();
  c.initial_alpha = 0.5;
  Agent trained(c);
  for (std::uint64_t e = 0; e < 6; ++e) trained.add_episode(random_episode(c, 50, 300 + e));
  trained.update(80);
  ASSERT_NE(trained.alpha(), 0.5) << "the temperature moved in training";
  trained.save_checkpoint(dir.file("trained.pt"));

  auto fine = c;
  fine.initial_alpha = 1.0;
  fine.seed = 7;
  Agent b(fine);
  const auto actor_before = b.parameters(Net::Actor);
  b.load_networks(dir.file("trained.pt"));
  for (Net n : {Net::Actor, Net::Critic1, Net::Critic2, Net::Target1, Net::Target2})
    EXPECT_TRUE(same(trained.parameters(n), b.parameters(n))) << "net " << static_cast<int>(n);
  EXPECT_FALSE(same(actor_before, b.parameters(Net::Actor)));
  EXPECT_DOUBLE_EQ(b.alpha(), trained.alpha());
  EXPECT_EQ(b.counters().critic_steps, 0);
  EXPECT_EQ(b.counters().actor_steps, 0);
  EXPECT_EQ(b.counters().env_steps, 0);
  EXPECT_EQ(b.replay().size(), 0u);

  // Refusals leave the agent as it was.
  auto other = c;
  other.hidden = {16, 16};
  Agent small(other);
  small.save_checkpoint(dir.file("other.pt"));
  const auto critic = b.parameters(Net::Critic1);
  EXPECT_THROW(b.load_networks(dir.file("other.pt")), std::runtime_error);
  trained.export_policy(dir.file("policy.pt"));
  EXPECT_THROW(b.load_networks(dir.file("policy.pt")), std::runtime_error);
  std::ofstream(dir.file("junk.pt")) << "not a checkpoint";
  EXPECT_THROW(b.load_networks(dir.file("junk.pt")), std::runtime_error);
  EXPECT_THROW(b.load_networks(dir.file("missing.pt")), std::runtime_error);
  EXPECT_TRUE(same(critic, b.parameters(Net::Critic1)));
  EXPECT_DOUBLE_EQ(b.alpha(), trained.alpha());

  // The optimiser states: fresh by default, the checkpoint's when asked for (read back from each
  // agent's own checkpoint file).
  const auto adam = [](const std::string& file, const char* name) {
    torch::serialize::InputArchive ar, sub;
    ar.load_from(file);
    ar.read(name, sub);
    torch::Tensor m, v;
    c10::IValue t;
    sub.read("m", m);
    sub.read("v", v);
    sub.read("t", t);
    return std::make_tuple(m, v, t.toInt());
  };
  b.save_checkpoint(dir.file("b_fresh.pt"));
  Agent d(fine);
  d.load_networks(dir.file("trained.pt"), true);
  d.save_checkpoint(dir.file("d_adam.pt"));
  for (const char* name : {"actor_adam", "critic_adam", "alpha_adam"}) {
    const auto [tm, tv, tt] = adam(dir.file("trained.pt"), name);
    const auto [bm, bv, bt] = adam(dir.file("b_fresh.pt"), name);
    const auto [dm, dv, dt] = adam(dir.file("d_adam.pt"), name);
    EXPECT_GT(tt, 0) << name;
    EXPECT_EQ(bt, 0) << name << ": fresh";
    EXPECT_EQ(bv.abs().max().item<float>(), 0.0f) << name << ": fresh";
    EXPECT_EQ(dt, tt) << name;
    EXPECT_TRUE(torch::equal(dm, tm)) << name;
    EXPECT_TRUE(torch::equal(dv, tv)) << name;
  }
  for (Net n : {Net::Actor, Net::Critic1, Net::Target2})
    EXPECT_TRUE(same(trained.parameters(n), d.parameters(n))) << "net " << static_cast<int>(n);
}

TEST(Policy, ExportedPolicyActsLikeTheAgent) {
  TempDir dir;
  const auto c = small_config();
  Agent agent(c);
  agent.add_episode(random_episode(c, 300, 8));
  agent.update(20);
  agent.export_policy(dir.file("policy.pt"));
  const auto policy = sac::Policy::load(dir.file("policy.pt"));
  EXPECT_EQ(policy.obs_dim(), 5);
  EXPECT_EQ(policy.act_dim(), 2);
  std::mt19937 rng(1);
  std::normal_distribution<float> N;
  for (int i = 0; i < 10; ++i) {
    std::vector<float> obs(5);
    for (auto& x : obs) x = N(rng);
    EXPECT_EQ(policy.act(obs), agent.act(obs, true));
  }
  EXPECT_THROW(sac::Policy::load(dir.file("nope.pt")), std::runtime_error);
}

// critic_steps_per_update: update(n) makes n * K critic steps and n actor steps.
TEST(Agent, SeveralCriticStepsPerActorStep) {
  auto c = small_config();
  c.critic_steps_per_update = 3;
  Agent a(c);
  for (std::uint64_t e = 0; e < 5; ++e) a.add_episode(random_episode(c, 50, 200 + e));
  const auto s = a.update(10);
  EXPECT_EQ(s.critic_steps, 30);
  EXPECT_EQ(s.actor_steps, 10);
  EXPECT_EQ(a.counters().critic_steps, 30);
  EXPECT_EQ(a.counters().actor_steps, 10);
  const auto v = a.update(4, sac::UpdateMode::ValueOnly);
  EXPECT_EQ(v.critic_steps, 12);
  EXPECT_EQ(v.actor_steps, 0);
}

namespace {
// A chain of `len` states, one-hot in the steps to go, reward 1 per step, absorbing at the end:
// Q(s with k steps to go) = (1 - gamma^k) / (1 - gamma) for any action.
sac::Episode countdown_episode(const sac::SacConfig& c, std::size_t len, std::mt19937_64& rng) {
  std::uniform_real_distribution<float> U(-1.0f, 1.0f);
  sac::Episode e(static_cast<std::size_t>(c.obs_dim), static_cast<std::size_t>(c.act_dim));
  auto state = [&](std::size_t to_go) {
    std::vector<float> o(e.obs_dim, 0.0f);
    o[to_go % e.obs_dim] = 1.0f;
    return o;
  };
  std::vector<float> a(e.act_dim);
  for (std::size_t t = 0; t < len; ++t) {
    for (auto& x : a) x = U(rng);
    e.add(state(len - t), a, 1.0f, state(len - t - 1), t + 1 == len);
  }
  return e;
}

// Mean |Q - Q*| over the chain's states after `steps` value-only steps with n-step targets.
double countdown_error(std::int64_t n_step, std::int64_t steps, bool layer_norm = false) {
  auto c = small_config();
  c.critic_layer_norm = layer_norm;
  c.obs_dim = 12;
  c.gamma = 0.95;
  c.initial_alpha = 1e-8;  // the entropy term out of the targets
  c.n_step = n_step;
  c.initial_replay_size = 64;
  Agent a(c);
  std::mt19937_64 rng(3);
  for (int e = 0; e < 20; ++e) a.add_episode(countdown_episode(c, 11, rng));
  a.update(steps, sac::UpdateMode::ValueOnly);
  // Read Q through the replay: the critic's value at each stored (s, a) against Q*.
  double err = 0;
  std::size_t count = 0;
  for (std::size_t i = 0; i < a.replay().size(); ++i) {
    const float* o = a.replay().obs_at(i);
    const std::size_t to_go = static_cast<std::size_t>(std::max_element(o, o + c.obs_dim) - o);
    const double q_star = (1.0 - std::pow(c.gamma, static_cast<double>(to_go))) / (1.0 - c.gamma);
    err += std::abs(a.q_value(o, a.replay().action_at(i)) - q_star);
    ++count;
  }
  return err / static_cast<double>(count);
}
}  // namespace

// n-step targets carry the returns back n steps per backup: on a chain of 11 steps the critic is
// nearer its fixed point after the same number of value steps with n = 5 than with n = 1.
TEST(Agent, NStepTargetsPropagateTheReturnFaster) {
  const double e1 = countdown_error(1, 600), e5 = countdown_error(5, 600);
  std::printf("mean |Q - Q*| after 600 value steps on an 11-step chain: n=1 %.3f, n=5 %.3f\n", e1, e5);
  EXPECT_LT(e5, 0.25 * e1);
  EXPECT_LT(e5, 0.3);
}

// Critics with layer normalisation fit values too: on the same chain, the same n-step value steps
// bring them as near Q* as the plain critics (within 2x), far nearer than where they start.
TEST(Agent, LayerNormCriticsFitTheCountdownChain) {
  const double plain = countdown_error(5, 600), norm = countdown_error(5, 600, true);
  const double start = countdown_error(5, 0, true);
  std::printf("mean |Q - Q*| on the 11-step chain, n=5: start %.3f, after 600 value steps plain %.3f, "
              "layer norm %.3f\n", start, plain, norm);
  EXPECT_LT(norm, 2.0 * plain + 0.05);
  EXPECT_LT(norm, 0.1 * start);
}

// An agent with layer-norm critics takes a plain agent's actor and temperature alone (its own
// fresh critics stay); asked for the critics too it refuses and changes nothing; its own
// checkpoints round-trip and a plain agent refuses them.
TEST(Agent, LayerNormCriticsTakeAPlainAgentsActorAlone) {
  TempDir dir;
  auto c = small_config();
  Agent trained(c);
  for (std::uint64_t e = 0; e < 6; ++e) trained.add_episode(random_episode(c, 50, 300 + e));
  trained.update(80);
  trained.save_checkpoint(dir.file("plain.pt"));

  auto ln = c;
  ln.critic_layer_norm = true;
  ln.seed = 9;
  Agent b(ln);
  const auto actor0 = b.parameters(Net::Actor), critic0 = b.parameters(Net::Critic1);
  const auto target0 = b.parameters(Net::Target2);
  const double alpha0 = b.alpha();
  EXPECT_GT(critic0.size(), trained.parameters(Net::Critic1).size());
  EXPECT_THROW(b.load_networks(dir.file("plain.pt")), std::runtime_error);
  EXPECT_TRUE(same(actor0, b.parameters(Net::Actor)));
  EXPECT_DOUBLE_EQ(alpha0, b.alpha());
  b.load_networks(dir.file("plain.pt"), true, false);
  EXPECT_TRUE(same(trained.parameters(Net::Actor), b.parameters(Net::Actor)));
  EXPECT_DOUBLE_EQ(trained.alpha(), b.alpha());
  EXPECT_TRUE(same(critic0, b.parameters(Net::Critic1)));
  EXPECT_TRUE(same(target0, b.parameters(Net::Target2)));

  // Training moves the gains and biases too, and a checkpoint continues exactly.
  for (std::uint64_t e = 0; e < 5; ++e) b.add_episode(random_episode(ln, 50, 400 + e));
  b.update(50);
  EXPECT_FALSE(same(critic0, b.parameters(Net::Critic1)));
  b.save_checkpoint(dir.file("ln.pt"));
  Agent r(ln);
  r.load_checkpoint(dir.file("ln.pt"));
  for (Net n : {Net::Actor, Net::Critic1, Net::Critic2, Net::Target1, Net::Target2})
    EXPECT_TRUE(same(b.parameters(n), r.parameters(n))) << "net " << static_cast<int>(n);
  Agent plain(c);
  EXPECT_THROW(plain.load_checkpoint(dir.file("ln.pt")), std::runtime_error);
  EXPECT_THROW(plain.load_networks(dir.file("ln.pt")), std::runtime_error);
  plain.load_networks(dir.file("ln.pt"), false, false);
  EXPECT_TRUE(same(b.parameters(Net::Actor), plain.parameters(Net::Actor)));
}

// The anchor pull keeps the fine-tuned actor near the pre-trained one: after the same updates
// on the same data, the actor's actions differ less from the anchor's with a large weight; the
// weight follows its schedule and the anchor survives a checkpoint.
TEST(Agent, AnchorPullKeepsTheActorNearTheAnchor) {
  TempDir dir;
  auto deviation = [&](double weight, Agent* keep) {
    auto c = small_config();
    c.policy_anchor.type = "linear";
    c.policy_anchor.start = weight;
    c.policy_anchor.end = 0.0;
    c.policy_anchor.steps = 1000;
    Agent a(c);
    a.set_anchor_policy();
    std::vector<std::vector<float>> probes;
    std::mt19937_64 rng(9);
    std::normal_distribution<float> N(0.0f, 1.0f);
    for (int i = 0; i < 50; ++i) {
      std::vector<float> o(5);
      for (auto& x : o) x = N(rng);
      probes.push_back(o);
    }
    std::vector<std::vector<float>> before;
    for (const auto& o : probes) before.push_back(a.act(o, true));
    for (std::uint64_t e = 0; e < 6; ++e) a.add_episode(random_episode(c, 50, 300 + e));
    a.update(300);
    double d = 0;
    for (std::size_t i = 0; i < probes.size(); ++i) {
      const auto after = a.act(probes[i], true);
      for (std::size_t k = 0; k < after.size(); ++k) d += std::abs(after[k] - before[i][k]);
    }
    if (weight > 0) {
      EXPECT_TRUE(a.has_anchor_policy());
      // 300 - 100 actor steps (the warm-up of 200 transitions trained the critics only).
      EXPECT_NEAR(a.anchor_weight(), weight * (1.0 - a.counters().actor_steps / 1000.0), 1e-9);
    }
    if (keep) *keep = std::move(a);
    return d / static_cast<double>(probes.size());
  };
  auto c = small_config();
  Agent pulled(c);
  const double free = deviation(0.0, nullptr), held = deviation(20.0, &pulled);
  std::printf("mean |a - a_anchor| over 50 probes after 300 updates: weight 0 %.4f, weight 20 %.4f\n",
              free, held);
  EXPECT_LT(held, 0.3 * free);

  const auto ckpt = dir.file("anchored.pt");
  pulled.save_checkpoint(ckpt);
  auto c2 = small_config();
  c2.policy_anchor = pulled.config().policy_anchor;
  Agent restored(c2);
  EXPECT_FALSE(restored.has_anchor_policy());
  restored.load_checkpoint(ckpt);
  EXPECT_TRUE(restored.has_anchor_policy());
  EXPECT_DOUBLE_EQ(restored.anchor_weight(), pulled.anchor_weight());
  // A checkpoint written without an anchor clears it.
  Agent plain(small_config());
  plain.save_checkpoint(dir.file("plain.pt"));
  restored.load_checkpoint(dir.file("plain.pt"));
  EXPECT_FALSE(restored.has_anchor_policy());
}

// The anchor on the sampled action also pulls the policy's spread towards 0, which the temperature
// then fights; on the mean (policy_anchor_action: mean) it holds the mean action as well and leaves
// the spread to the entropy term: the same updates on the same data end with more entropy and a
// lower temperature.
TEST(Agent, AnchorOnTheMeanLeavesTheSpreadToTheTemperature) {
  struct Result {
    double entropy, alpha, deviation;
  };
  auto run = [](const std::string& on, double weight) {
    auto c = small_config();
    c.policy_anchor.start = weight;
    c.policy_anchor_action = on;
    c.initial_alpha = 0.05;
    Agent a(c);
    a.set_anchor_policy();
    std::mt19937_64 rng(9);
    std::normal_distribution<float> N(0.0f, 1.0f);
    std::vector<std::vector<float>> probes(50, std::vector<float>(5));
    for (auto& o : probes)
      for (auto& x : o) x = N(rng);
    std::vector<std::vector<float>> before;
    for (const auto& o : probes) before.push_back(a.act(o, true));
    for (std::uint64_t e = 0; e < 6; ++e) a.add_episode(random_episode(c, 50, 300 + e));
    a.update(500);
    const auto s = a.update(50);
    double d = 0;
    for (std::size_t i = 0; i < probes.size(); ++i) {
      const auto after = a.act(probes[i], true);
      for (std::size_t k = 0; k < after.size(); ++k) d += std::abs(after[k] - before[i][k]);
    }
    return Result{s.entropy, a.alpha(), d / static_cast<double>(probes.size())};
  };
  const Result free = run("sampled", 0.0), sampled = run("sampled", 20.0), mean = run("mean", 20.0);
  std::printf("after 550 updates: free entropy %.3f alpha %.4f |a - a0| %.4f; on the sample %.3f %.4f %.4f; "
              "on the mean %.3f %.4f %.4f\n", free.entropy, free.alpha, free.deviation, sampled.entropy,
              sampled.alpha, sampled.deviation, mean.entropy, mean.alpha, mean.deviation);
  EXPECT_LT(mean.deviation, 0.3 * free.deviation);
  EXPECT_LT(sampled.deviation, 0.3 * free.deviation);
  EXPECT_GT(mean.entropy, sampled.entropy + 0.5);
  EXPECT_LT(mean.alpha, sampled.alpha);
}
