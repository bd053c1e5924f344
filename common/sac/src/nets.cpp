#include "nets.hpp"

#include <cmath>
#include <stdexcept>

namespace airhockey::sac::detail {

torch::nn::Sequential make_mlp(std::int64_t in, const std::vector<std::int64_t>& hidden,
                               std::int64_t out, const std::string& activation) {
  torch::nn::Sequential seq;
  std::int64_t width = in;
  for (auto h : hidden) {
    seq->push_back(torch::nn::Linear(width, h));
    if (activation == "selu") seq->push_back(torch::nn::SELU());
    else if (activation == "relu") seq->push_back(torch::nn::ReLU());
    else throw std::invalid_argument("unknown activation '" + activation + "'");
    width = h;
  }
  seq->push_back(torch::nn::Linear(width, out));
  return seq;
}

ActorImpl::ActorImpl(std::int64_t obs_dim, std::int64_t act_dim_,
                     const std::vector<std::int64_t>& hidden, const std::string& activation,
                     double log_std_min_, double log_std_max_)
    : act_dim(act_dim_), log_std_min(log_std_min_), log_std_max(log_std_max_) {
  net = register_module("net", make_mlp(obs_dim, hidden, 2 * act_dim_, activation));
}

std::pair<torch::Tensor, torch::Tensor> ActorImpl::forward(const torch::Tensor& obs) {
  auto out = net->forward(obs);
  auto mu = out.narrow(1, 0, act_dim);
  auto log_std = out.narrow(1, act_dim, act_dim).clamp(log_std_min, log_std_max);
  return {mu, log_std};
}

CriticImpl::CriticImpl(std::int64_t obs_dim, std::int64_t act_dim,
                       const std::vector<std::int64_t>& hidden, const std::string& activation) {
  net = register_module("net", make_mlp(obs_dim + act_dim, hidden, 1, activation));
}

torch::Tensor CriticImpl::forward(const torch::Tensor& obs, const torch::Tensor& act) {
  return net->forward(torch::cat({obs, act}, 1)).squeeze(1);
}

torch::Tensor squashed_log_prob(const torch::Tensor& eps, const torch::Tensor& log_std,
                                const torch::Tensor& u) {
  static const double half_log_2pi = 0.5 * std::log(2.0 * M_PI);
  auto gauss = -0.5 * eps.square() - log_std - half_log_2pi;
  auto log_det = 2.0 * (std::log(2.0) - u - torch::softplus(-2.0 * u));
  return (gauss - log_det).sum(1);
}

std::pair<torch::Tensor, torch::Tensor> sample_action(const torch::Tensor& mu,
                                                      const torch::Tensor& log_std,
                                                      const torch::Tensor& eps) {
  auto u = mu + log_std.exp() * eps;
  return {torch::tanh(u), squashed_log_prob(eps, log_std, u)};
}

torch::Tensor huber_loss(const torch::Tensor& q, const torch::Tensor& y, double delta) {
  auto d = (q - y).abs();
  auto quadratic = 0.5 * d.square();
  auto linear = delta * (d - 0.5 * delta);
  return torch::where(d <= delta, quadratic, linear).mean();
}

torch::Tensor mse_loss(const torch::Tensor& q, const torch::Tensor& y) {
  return (q - y).square().mean();
}

void soft_update(torch::nn::Module& target, const torch::nn::Module& online, double tau) {
  torch::NoGradGuard no_grad;
  auto tp = target.parameters();
  auto op = online.parameters();
  if (tp.size() != op.size()) throw std::logic_error("soft_update: architectures differ");
  for (std::size_t i = 0; i < tp.size(); ++i) tp[i].mul_(1.0 - tau).add_(op[i], tau);
}

void hard_update(torch::nn::Module& target, const torch::nn::Module& online) {
  torch::NoGradGuard no_grad;
  auto tp = target.parameters();
  auto op = online.parameters();
  if (tp.size() != op.size()) throw std::logic_error("hard_update: architectures differ");
  for (std::size_t i = 0; i < tp.size(); ++i) tp[i].copy_(op[i]);
}

std::vector<float> flat_parameters(const torch::nn::Module& m) {
  std::vector<float> out;
  for (const auto& p : m.parameters()) {
    auto c = p.detach().contiguous().to(torch::kFloat32);
    const float* d = c.data_ptr<float>();
    out.insert(out.end(), d, d + c.numel());
  }
  return out;
}

}  // namespace airhockey::sac::detail
