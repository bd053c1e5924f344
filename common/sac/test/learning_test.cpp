// Learning works: SAC (this library, episodic updates as in the paper: after each episode as
// many gradient steps as it had) swings up and balances the pendulum of pendulum.hpp.
// Claim: with seed 1, the deterministic policy's mean return over 10 fixed evaluation starts
// reaches >= -200 within 50 episodes (10 000 environment steps, as many gradient steps), in a
// few seconds on one thread. The untrained policy scores about -1280 on these starts; a good
// swing-up controller about -150. (Seeds 1-7 all reach it within 20 episodes.)
#include <gtest/gtest.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "pendulum.hpp"
#include "sac/agent.hpp"

namespace sac = airhockey::sac;
using sac_test::Pendulum;

namespace {

double evaluate(sac::Agent& agent, int episodes) {
  std::mt19937_64 rng(12345);  // the same starts every evaluation
  double total = 0;
  for (int e = 0; e < episodes; ++e) {
    Pendulum p;
    auto obs = p.reset(rng);
    for (int t = 0; t < Pendulum::kHorizon; ++t) {
      float u = 0;
      agent.act(obs.data(), &u, true);
      total += p.step(u);
      obs = p.observe();
    }
  }
  return total / episodes;
}

}  // namespace

TEST(SacLearning, SolvesPendulumSwingUp) {
  sac::SacConfig c;
  c.obs_dim = Pendulum::kObs;
  c.act_dim = Pendulum::kAct;
  c.hidden = {64, 64};
  c.activation = "relu";
  c.gamma = 0.99;
  c.tau = 0.01;
  c.actor_lr = 1e-3;
  c.critic_lr = 1e-3;
  c.alpha_lr = 1e-3;
  c.initial_alpha = 0.2;
  c.batch_size = 64;
  c.initial_replay_size = 1000;
  c.warmup_transitions = 1000;
  c.replay_capacity = 50000;
  c.target_entropy.start = -1.0;
  c.seed = 1;
  // SAC_LEARNING_SEED=N reruns the claim with another seed (docs/sac.md quotes seeds 2-7).
  if (const char* seed = std::getenv("SAC_LEARNING_SEED")) c.seed = std::stoull(seed);
  c.num_threads = 1;
  sac::Agent agent(c);

  const double threshold = -200.0;
  const int max_episodes = 50, eval_every = 5;
  std::mt19937_64 env_rng(777);
  const auto t0 = std::chrono::steady_clock::now();
  double best = -1e9, initial = evaluate(agent, 10);
  int solved_at = -1;
  std::printf("[ pendulum ] untrained policy: mean eval return %.1f\n", initial);
  for (int ep = 1; ep <= max_episodes && solved_at < 0; ++ep) {
    Pendulum p;
    auto obs = p.reset(env_rng);
    sac::Episode episode(Pendulum::kObs, Pendulum::kAct);
    double ret = 0;
    for (int t = 0; t < Pendulum::kHorizon; ++t) {
      float u = 0;
      agent.act(obs.data(), &u, false);
      const float r = p.step(u);
      const auto next = p.observe();
      episode.add(obs.data(), &u, r, next.data(), false);
      obs = next;
      ret += r;
    }
    agent.add_episode(episode);
    const auto s = agent.update(static_cast<std::int64_t>(episode.size()));
    if (ep % eval_every == 0) {
      const double score = evaluate(agent, 10);
      best = std::max(best, score);
      std::printf("[ pendulum ] episode %3d steps %5d train return %8.1f eval %8.1f alpha %.3f "
                  "entropy %.2f\n",
                  ep, ep * Pendulum::kHorizon, ret, score, s.alpha, s.entropy);
      if (score >= threshold) solved_at = ep;
    }
  }
  const double secs =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("[ pendulum ] %s: best eval %.1f, %lld updates in %.1f s\n",
              solved_at > 0 ? "solved" : "NOT solved", best,
              static_cast<long long>(agent.counters().critic_steps), secs);
  EXPECT_GT(solved_at, 0) << "mean eval return stayed below " << threshold << " (best " << best
                          << ")";
}
