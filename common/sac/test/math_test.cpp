// The maths of SAC against independent references: squashed-Gaussian log-density, Huber loss,
// soft update, target-entropy schedule.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>

#include "fused_step.hpp"
#include "nets.hpp"
#include "sac/config.hpp"

namespace sac = airhockey::sac;
namespace sd = airhockey::sac::detail;

namespace {
double normal_cdf(double x) { return 0.5 * std::erfc(-x / std::sqrt(2.0)); }
}  // namespace

// log pi(a) of a = tanh(u), u ~ N(mu, sigma^2), against the probability of a small interval
// [a - h, a + h] computed from the Gaussian CDF of its preimage, divided by its width.
TEST(SquashedGaussian, LogProbMatchesNumericalDensity) {
  torch::manual_seed(3);
  const int B = 6, A = 4;
  auto opts = torch::TensorOptions().dtype(torch::kFloat64);
  auto mu = torch::randn({B, A}, opts) * 0.8;
  auto log_std = torch::rand({B, A}, opts) * 2.0 - 1.5;  // sigma in [0.22, 1.65]
  auto eps = torch::randn({B, A}, opts).clamp(-2.0, 2.0);
  auto [a, lp] = sd::sample_action(mu, log_std, eps);
  const double h = 1e-7;
  for (int b = 0; b < B; ++b) {
    double ref = 0;
    for (int i = 0; i < A; ++i) {
      const double m = mu[b][i].item<double>(), s = std::exp(log_std[b][i].item<double>());
      const double ai = a[b][i].item<double>();
      const double lo = std::atanh(ai - h), hi = std::atanh(ai + h);
      const double mass = normal_cdf((hi - m) / s) - normal_cdf((lo - m) / s);
      ref += std::log(mass / (2 * h));
    }
    EXPECT_NEAR(lp[b].item<double>(), ref, 1e-5 * std::max(1.0, std::abs(ref))) << "row " << b;
  }
}

// Far in the tails (|u| ~ 10) the stable form must stay finite and agree with the direct formula
// evaluated in long double.
TEST(SquashedGaussian, LogProbStableForLargePreActivations) {
  auto opts = torch::TensorOptions().dtype(torch::kFloat64);
  auto mu = torch::tensor({{10.0, -9.0}}, opts);
  auto log_std = torch::tensor({{-1.0, 0.5}}, opts);
  auto eps = torch::tensor({{0.3, -0.7}}, opts);
  auto u = mu + log_std.exp() * eps;
  auto lp = sd::squashed_log_prob(eps, log_std, u).item<double>();
  long double ref = 0;
  for (int i = 0; i < 2; ++i) {
    const long double ui = u[0][i].item<double>(), e = eps[0][i].item<double>();
    const long double ls = log_std[0][i].item<double>();
    const long double sech2 = 1.0L / (std::cosh(ui) * std::cosh(ui));
    ref += -0.5L * e * e - ls - 0.5L * std::log(2.0L * static_cast<long double>(M_PI)) -
           std::log(sech2);
  }
  ASSERT_TRUE(std::isfinite(lp));
  EXPECT_NEAR(lp, static_cast<double>(ref), 1e-8);
}

TEST(HuberLoss, MatchesPaperFormulaAndGradient) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> U(-4.0, 4.0);
  for (double delta : {0.3, 1.0, 2.5}) {
    const int n = 200;
    std::vector<double> qv(n), yv(n);
    for (int i = 0; i < n; ++i) qv[static_cast<std::size_t>(i)] = U(rng), yv[static_cast<std::size_t>(i)] = U(rng);
    auto q = torch::tensor(qv, torch::kFloat64).set_requires_grad(true);
    auto y = torch::tensor(yv, torch::kFloat64);
    auto loss = sd::huber_loss(q, y, delta);
    loss.backward();
    double ref = 0;
    int quadratic = 0;
    for (int i = 0; i < n; ++i) {
      const double d = qv[static_cast<std::size_t>(i)] - yv[static_cast<std::size_t>(i)];
      const bool small = std::abs(d) <= delta;
      quadratic += small;
      ref += small ? 0.5 * d * d : delta * std::abs(d) - 0.5 * delta * delta;
      const double g = (small ? d : delta * (d > 0 ? 1.0 : -1.0)) / n;
      EXPECT_NEAR(q.grad()[i].item<double>(), g, 1e-12);
    }
    ref /= n;
    EXPECT_NEAR(loss.item<double>(), ref, 1e-12) << "delta " << delta;
    EXPECT_GT(quadratic, 0);
    EXPECT_LT(quadratic, n);  // both branches exercised
  }
}

TEST(MseLoss, IsMeanSquare) {
  auto q = torch::tensor({1.0, 2.0, -3.0}, torch::kFloat64);
  auto y = torch::tensor({0.5, 2.0, 1.0}, torch::kFloat64);
  EXPECT_NEAR(sd::mse_loss(q, y).item<double>(), (0.25 + 0.0 + 16.0) / 3.0, 1e-12);
}

TEST(SoftUpdate, BlendsEveryParameterByTau) {
  torch::manual_seed(1);
  const std::vector<std::int64_t> hidden = {16, 16};
  sd::Critic online(5, 2, hidden, "selu"), target(5, 2, hidden, "selu");
  const auto before = sd::flat_parameters(*target);
  const auto on = sd::flat_parameters(*online);
  ASSERT_EQ(before.size(), on.size());
  const double tau = 0.05;
  sd::soft_update(*target, *online, tau);
  const auto after = sd::flat_parameters(*target);
  std::size_t moved = 0;
  for (std::size_t i = 0; i < after.size(); ++i) {
    const double expect = tau * on[i] + (1 - tau) * before[i];
    EXPECT_NEAR(after[i], expect, 1e-6);
    moved += after[i] != before[i];
  }
  EXPECT_GT(moved, after.size() / 2);
  sd::hard_update(*target, *online);
  EXPECT_EQ(sd::flat_parameters(*target), on);
}

TEST(EntropySchedule, ConstantAndLinear) {
  sac::EntropyScheduleConfig c;
  c.type = "constant";
  c.start = -2;
  EXPECT_EQ(c.at(0), -2);
  EXPECT_EQ(c.at(1000000), -2);
  c.type = "linear";
  c.start = -2;
  c.end = -7;
  c.steps = 1000;
  EXPECT_DOUBLE_EQ(c.at(0), -2.0);
  EXPECT_DOUBLE_EQ(c.at(500), -4.5);
  EXPECT_DOUBLE_EQ(c.at(250), -3.25);
  EXPECT_DOUBLE_EQ(c.at(1000), -7.0);
  EXPECT_DOUBLE_EQ(c.at(5000), -7.0);
  EXPECT_DOUBLE_EQ(c.at(-3), -2.0);
}

// The flat Adam must match torch::optim::Adam step for step: the same formula, to within 1e-6
// relative after 20 steps (asserted). Whether it is also bit for bit depends on how the compiler
// fuses the arithmetic (FMA) against LibTorch's own kernels; that is printed, not asserted.
TEST(FlatAdam, MatchesTorchAdam) {
  torch::manual_seed(9);
  auto p_ref = torch::randn({50}).set_requires_grad(true);
  auto p_flat = p_ref.detach().clone();
  torch::optim::Adam adam({p_ref}, torch::optim::AdamOptions(3e-3));
  sd::FlatAdam flat;
  flat.init(p_flat, 3e-3);
  for (int i = 0; i < 20; ++i) {
    auto g = torch::randn({50});
    adam.zero_grad();
    p_ref.mutable_grad() = g.clone();
    adam.step();
    flat.step(p_flat, g);
  }
  const double largest = (p_ref.detach() - p_flat).abs().max().item<double>();
  std::printf("flat Adam vs torch::optim::Adam, 20 steps: largest difference %.3e (%s)\n", largest,
              torch::equal(p_ref.detach(), p_flat) ? "bit for bit" : "not bit for bit");
  EXPECT_TRUE(torch::allclose(p_ref.detach(), p_flat, 1e-6, 1e-7));
  EXPECT_EQ(flat.t, 20);
}

// Row k of the twin critic equals an MLP evaluated by hand with critic k's weights.
TEST(TwinCritic, EachRowIsItsOwnMlp) {
  torch::manual_seed(4);
  const std::vector<std::int64_t> hidden = {8, 6};
  sd::TwinCritic twin(3, 2, hidden, "selu");
  auto obs = torch::randn({5, 3}), act = torch::randn({5, 2});
  auto q = twin->forward(obs, act);
  ASSERT_EQ(q.sizes(), (std::vector<std::int64_t>{2, 5}));
  for (int k = 0; k < 2; ++k) {
    auto x = torch::cat({obs, act}, 1);
    for (std::size_t l = 0; l < twin->weights.size(); ++l) {
      x = torch::matmul(x, twin->weights[l][k]) + twin->biases[l][k];
      if (l + 1 < twin->weights.size()) x = torch::selu(x);
    }
    EXPECT_TRUE(torch::allclose(q[k], x.squeeze(1), 1e-5, 1e-6)) << "critic " << k;
  }
  EXPECT_FALSE(torch::allclose(q[0], q[1]));  // independently initialised
}

// With critic_layer_norm each hidden layer of each member is torch's layer_norm (gain, bias)
// of its linear map, before the activation; the gain and bias are the member's own.
TEST(TwinCritic, LayerNormRowsAreNormalisedMlps) {
  torch::manual_seed(5);
  const std::vector<std::int64_t> hidden = {8, 6};
  sd::TwinCritic twin(3, 2, hidden, "relu", true);
  ASSERT_EQ(twin->norm_gains.size(), hidden.size());
  {
    torch::NoGradGuard no_grad;
    for (std::size_t l = 0; l < hidden.size(); ++l) {
      twin->norm_gains[l].uniform_(0.5, 1.5);
      twin->norm_biases[l].uniform_(-0.5, 0.5);
    }
  }
  auto obs = torch::randn({5, 3}) * 3.0, act = torch::randn({5, 2});
  auto q = twin->forward(obs, act);
  for (int k = 0; k < 2; ++k) {
    auto x = torch::cat({obs, act}, 1);
    for (std::size_t l = 0; l < twin->weights.size(); ++l) {
      x = torch::matmul(x, twin->weights[l][k]) + twin->biases[l][k];
      if (l + 1 < twin->weights.size()) {
        const auto w = x.size(1);
        x = torch::layer_norm(x, {w}, twin->norm_gains[l][k].reshape({w}),
                              twin->norm_biases[l][k].reshape({w}), sd::kLayerNormEps);
        x = torch::relu(x);
      }
    }
    EXPECT_TRUE(torch::allclose(q[k], x.squeeze(1), 1e-5, 1e-6)) << "critic " << k;
  }
  // The parameter count: the plain critics' plus a gain and a bias per hidden unit and member.
  sd::TwinCritic plain(3, 2, hidden, "relu", false);
  EXPECT_EQ(sd::flat_parameters(*twin).size(), sd::flat_parameters(*plain).size() + 2 * 2 * (8 + 6));
  EXPECT_EQ(twin->member_parameters(0).size(), sd::flat_parameters(*twin).size() / 2);
}

// The hand-written gradient step (fused_step.cpp, what Agent::update runs) against LibTorch
// autograd on the same parameters, batch and noise: the critic and the actor gradients, both
// activations, both critic losses, with the log-std clamp active on part of the batch.
namespace {
struct FusedCase {
  std::int64_t O = 5, A = 3, B = 9;
  std::vector<std::int64_t> hidden = {16, 12};
  std::string activation;
  double ls_min, ls_max;
  sd::Actor actor{nullptr};
  sd::TwinCritic critics{nullptr}, targets{nullptr};
  sd::FlatGroup ag, cg, tg;
  torch::Tensor obs, act, rew, next, term, eps_next, eps;

  bool layer_norm;

  FusedCase(const std::string& act_name, double lo, double hi, bool norm = false)
      : activation(act_name), ls_min(lo), ls_max(hi), layer_norm(norm) {
    torch::manual_seed(21);
    actor = sd::Actor(O, A, hidden, activation, ls_min, ls_max);
    critics = sd::TwinCritic(O, A, hidden, activation, layer_norm);
    targets = sd::TwinCritic(O, A, hidden, activation, layer_norm);  // not equal to the critics: harder
    if (layer_norm) {
      // Gains and biases away from their initial 1 and 0, so that their gradients are tested.
      torch::NoGradGuard no_grad;
      for (auto* net : {&critics, &targets})
        for (std::size_t l = 0; l < (*net)->norm_gains.size(); ++l) {
          (*net)->norm_gains[l].uniform_(0.5, 1.5);
          (*net)->norm_biases[l].uniform_(-0.5, 0.5);
        }
    }
    ag = sd::flatten(actor->parameters(), true);
    cg = sd::flatten(critics->parameters(), true);
    auto tp = targets->parameters();
    for (auto& p : tp) p.set_requires_grad(false);
    tg = sd::flatten(tp, false);
    obs = torch::randn({B, O});
    act = torch::tanh(torch::randn({B, A}));
    rew = torch::randn({B}) * 2.0;
    next = torch::randn({B, O});
    term = (torch::rand({B}) < 0.3).to(torch::kFloat32);
    eps_next = torch::randn({B, A});
    eps = torch::randn({B, A});
  }
  sd::FusedSac fused() const {
    return sd::FusedSac(O, A, hidden, activation, B, ls_min, ls_max, layer_norm);
  }
};

void expect_close(const torch::Tensor& got, const torch::Tensor& ref, const char* what) {
  const double scale = std::max(1e-3, ref.abs().max().item<double>());
  const double err = (got - ref).abs().max().item<double>();
  EXPECT_LT(err, 2e-5 * scale) << what << ": max |diff| " << err << ", max |ref| " << scale;
}
}  // namespace

TEST(FusedSac, CriticGradientMatchesAutograd) {
  for (const bool norm : {false, true})
  for (const std::string act : {"selu", "relu"})
    for (const bool huber : {false, true}) {
      SCOPED_TRACE(act + (huber ? " huber" : " mse") + (norm ? " layer norm" : ""));
      FusedCase c(act, -20.0, 2.0, norm);
      const float alpha = 0.7f, gamma = 0.99f, delta = 0.5f;
      torch::Tensor y;
      {
        torch::NoGradGuard no_grad;
        auto [mu2, ls2] = c.actor->forward(c.next);
        auto [a2, lp2] = sd::sample_action(mu2, ls2, c.eps_next);
        auto qn = std::get<0>(c.targets->forward(c.next, a2).min(0)) - alpha * lp2;
        y = c.rew + gamma * (1.0 - c.term) * qn;
      }
      auto q = c.critics->forward(c.obs, c.act);
      auto ye = y.unsqueeze(0).expand({2, c.B});
      auto loss = 2.0 * (huber ? sd::huber_loss(q, ye, delta) : sd::mse_loss(q, ye));
      c.cg.grad.zero_();
      loss.backward();

      auto fused = c.fused();
      ASSERT_EQ(fused.critic_size(), c.cg.data.numel());
      ASSERT_EQ(fused.actor_size(), c.ag.data.numel());
      auto grad = torch::full_like(c.cg.grad, 123.0f);  // written, not accumulated
      const auto r = fused.critic_gradient(
          c.ag.data.data_ptr<float>(), c.cg.data.data_ptr<float>(), c.tg.data.data_ptr<float>(),
          {c.obs.data_ptr<float>(), c.act.data_ptr<float>(), c.rew.data_ptr<float>(),
           c.next.data_ptr<float>(), c.term.data_ptr<float>()},
          c.eps_next.data_ptr<float>(), alpha, gamma, huber, delta, grad.data_ptr<float>());
      EXPECT_NEAR(r.loss, loss.item<double>(), 1e-5 * std::max(1.0, std::abs(loss.item<double>())));
      EXPECT_NEAR(r.mean_q1, q[0].mean().item<double>(), 1e-5);
      expect_close(grad, c.cg.grad, "critic gradient");
    }
}

TEST(FusedSac, ActorGradientMatchesAutograd) {
  // Clamp bounds inside the initial log-std spread: rows on both sides of both bounds.
  for (const bool norm : {false, true})
  for (const std::string act : {"selu", "relu"})
    for (const auto& [lo, hi] : {std::pair{-20.0, 2.0}, std::pair{-0.05, 0.05}}) {
      SCOPED_TRACE(act + " clamp " + std::to_string(lo) + " " + std::to_string(hi) +
                   (norm ? " layer norm" : ""));
      FusedCase c(act, lo, hi, norm);
      const float alpha = 0.3f;
      for (auto& p : c.critics->parameters()) p.set_requires_grad(false);
      auto [mu, ls] = c.actor->forward(c.obs);
      auto [a, lp] = sd::sample_action(mu, ls, c.eps);
      auto q_pi = std::get<0>(c.critics->forward(c.obs, a).min(0));
      auto loss = (alpha * lp - q_pi).mean();
      c.ag.grad.zero_();
      loss.backward();
      if (lo > -1.0) {  // the narrow clamp must really cut some gradients
        auto raw = c.actor->net->forward(c.obs).narrow(1, c.A, c.A);
        EXPECT_GT((raw > hi).sum().item<int>(), 0);
        EXPECT_GT((raw < lo).sum().item<int>(), 0);
      }

      auto fused = c.fused();
      auto grad = torch::full_like(c.ag.grad, -7.0f);
      const auto r = fused.actor_gradient(c.ag.data.data_ptr<float>(),
                                          c.cg.data.data_ptr<float>(), c.obs.data_ptr<float>(),
                                          c.eps.data_ptr<float>(), alpha, grad.data_ptr<float>());
      EXPECT_NEAR(r.loss, loss.item<double>(), 1e-5 * std::max(1.0, std::abs(loss.item<double>())));
      EXPECT_NEAR(r.mean_log_prob, lp.mean().item<double>(), 1e-5);
      expect_close(grad, c.ag.grad, "actor gradient");
    }
}

// The anchor's pull (policy_anchor) in the fused actor step against autograd: the loss gains
// w * S * mean((a - tanh(mu_anchor))^2), S = mean |min Q| held constant.
TEST(FusedSac, AnchorPullMatchesAutograd) {
  for (const bool on_mean : {false, true})
  for (const std::string act : {"selu", "relu"})
    for (const float w : {0.5f, 4.0f}) {
      SCOPED_TRACE(act + " w " + std::to_string(w) + (on_mean ? " on the mean" : " on the sample"));
      FusedCase c(act, -20.0, 2.0);
      torch::manual_seed(77);
      sd::Actor anchor(c.O, c.A, c.hidden, act, c.ls_min, c.ls_max);  // another policy
      auto anchor_g = sd::flatten(anchor->parameters(), false);
      const float alpha = 0.3f;
      for (auto& p : c.critics->parameters()) p.set_requires_grad(false);
      auto [mu, ls] = c.actor->forward(c.obs);
      auto [a, lp] = sd::sample_action(mu, ls, c.eps);
      auto q_pi = std::get<0>(c.critics->forward(c.obs, a).min(0));
      torch::Tensor a_anchor;
      {
        torch::NoGradGuard no_grad;
        a_anchor = torch::tanh(std::get<0>(anchor->forward(c.obs)));
      }
      const auto scale = q_pi.abs().mean().detach();
      const auto pulled = on_mean ? torch::tanh(mu) : a;
      auto loss = (alpha * lp - q_pi).mean() + w * scale * (pulled - a_anchor).pow(2).mean();
      c.ag.grad.zero_();
      loss.backward();

      auto fused = c.fused();
      auto grad = torch::full_like(c.ag.grad, -7.0f);
      const sd::FusedSac::Anchor pull{anchor_g.data.data_ptr<float>(), w, on_mean};
      const auto r = fused.actor_gradient(c.ag.data.data_ptr<float>(), c.cg.data.data_ptr<float>(),
                                          c.obs.data_ptr<float>(), c.eps.data_ptr<float>(), alpha,
                                          grad.data_ptr<float>(), &pull);
      EXPECT_NEAR(r.loss, loss.item<double>(), 1e-5 * std::max(1.0, std::abs(loss.item<double>())));
      EXPECT_NEAR(r.anchor_distance, (pulled - a_anchor).pow(2).mean().item<double>(), 1e-6);
      EXPECT_GT(r.anchor_distance, 1e-3);  // the two policies differ: the term is really there
      expect_close(grad, c.ag.grad, "actor gradient with the anchor");
    }
}
