// The maths of SAC against independent references: squashed-Gaussian log-density, Huber loss,
// soft update, target-entropy schedule.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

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

// The flat Adam must match torch::optim::Adam step for step (same formula, same rounding).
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
