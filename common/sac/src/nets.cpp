#include "nets.hpp"

#include <cmath>
#include <stdexcept>

#include "fused_step.hpp"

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

TwinCriticImpl::TwinCriticImpl(std::int64_t obs_dim, std::int64_t act_dim,
                               const std::vector<std::int64_t>& hidden,
                               const std::string& activation, bool layer_norm)
    : selu(activation == "selu") {
  if (activation != "selu" && activation != "relu")
    throw std::invalid_argument("unknown activation '" + activation + "'");
  std::vector<std::int64_t> widths = {obs_dim + act_dim};
  widths.insert(widths.end(), hidden.begin(), hidden.end());
  widths.push_back(1);
  torch::NoGradGuard no_grad;
  for (std::size_t l = 0; l + 1 < widths.size(); ++l) {
    const double bound = 1.0 / std::sqrt(static_cast<double>(widths[l]));
    auto w = torch::empty({2, widths[l], widths[l + 1]}).uniform_(-bound, bound);
    auto b = torch::empty({2, 1, widths[l + 1]}).uniform_(-bound, bound);
    weights.push_back(register_parameter("w" + std::to_string(l), w));
    biases.push_back(register_parameter("b" + std::to_string(l), b));
    if (layer_norm && l + 2 < widths.size()) {
      norm_gains.push_back(register_parameter("g" + std::to_string(l), torch::ones({2, 1, widths[l + 1]})));
      norm_biases.push_back(register_parameter("beta" + std::to_string(l), torch::zeros({2, 1, widths[l + 1]})));
    }
  }
}

torch::Tensor TwinCriticImpl::forward(const torch::Tensor& obs, const torch::Tensor& act) {
  auto x = torch::cat({obs, act}, 1).unsqueeze(0).expand({2, obs.size(0), obs.size(1) + act.size(1)});
  for (std::size_t l = 0; l < weights.size(); ++l) {
    x = torch::baddbmm(biases[l], x, weights[l]);
    if (l + 1 < weights.size()) {
      if (!norm_gains.empty()) {
        auto mean = x.mean(-1, true);
        auto var = (x - mean).square().mean(-1, true);
        x = (x - mean) * torch::rsqrt(var + kLayerNormEps) * norm_gains[l] + norm_biases[l];
      }
      x = selu ? torch::selu(x) : torch::relu(x);
    }
  }
  return x.squeeze(2);
}

std::vector<float> TwinCriticImpl::member_parameters(int k) const {
  std::vector<float> out;
  auto append = [&](const torch::Tensor& t) {
    auto c = t[k].detach().contiguous();
    out.insert(out.end(), c.data_ptr<float>(), c.data_ptr<float>() + c.numel());
  };
  for (std::size_t l = 0; l < weights.size(); ++l) {
    append(weights[l]);
    append(biases[l]);
    if (l < norm_gains.size()) {
      append(norm_gains[l]);
      append(norm_biases[l]);
    }
  }
  return out;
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

FlatGroup flatten(const std::vector<torch::Tensor>& params, bool with_grad) {
  torch::NoGradGuard no_grad;
  FlatGroup g;
  std::int64_t total = 0;
  for (const auto& p : params) total += p.numel();
  g.data = torch::empty({total}, torch::kFloat32);
  if (with_grad) g.grad = torch::zeros({total}, torch::kFloat32);
  std::int64_t at = 0;
  for (auto p : params) {
    const auto n = p.numel();
    auto slice = g.data.narrow(0, at, n);
    slice.copy_(p.detach().reshape({n}));
    p.set_data(slice.view(p.sizes()));
    if (with_grad) p.mutable_grad() = g.grad.narrow(0, at, n).view(p.sizes());
    g.params.push_back(p);
    at += n;
  }
  return g;
}

void FlatAdam::init(const torch::Tensor& like, double learning_rate) {
  lr = learning_rate;
  m = torch::zeros_like(like);
  v = torch::zeros_like(like);
  t = 0;
}

void FlatAdam::step(torch::Tensor& param, const torch::Tensor& grad) {
  torch::NoGradGuard no_grad;
  ++t;
  const double bc1 = 1.0 - std::pow(beta1, static_cast<double>(t));
  const double bc2 = 1.0 - std::pow(beta2, static_cast<double>(t));
  const bool flat = param.scalar_type() == torch::kFloat32 && grad.scalar_type() == torch::kFloat32 &&
                    param.is_contiguous() && grad.is_contiguous() && m.is_contiguous() &&
                    v.is_contiguous() && param.numel() == grad.numel() &&
                    param.numel() == m.numel();
  if (flat) {  // one fused pass instead of eight tensor ops
    adam_update(param.data_ptr<float>(), grad.data_ptr<float>(), m.data_ptr<float>(),
                v.data_ptr<float>(), param.numel(), static_cast<float>(beta1),
                static_cast<float>(1.0 - beta1), static_cast<float>(beta2),
                static_cast<float>(1.0 - beta2), static_cast<float>(lr / bc1),
                static_cast<float>(std::sqrt(bc2)), static_cast<float>(eps));
    return;
  }
  m.mul_(beta1).add_(grad, 1.0 - beta1);
  v.mul_(beta2).addcmul_(grad, grad, 1.0 - beta2);
  auto denom = (v.sqrt() / std::sqrt(bc2)).add_(eps);
  param.addcdiv_(m, denom, -lr / bc1);
}

void load_flat_parameters(torch::nn::Module& m, const torch::Tensor& flat) {
  torch::NoGradGuard no_grad;
  std::int64_t at = 0, total = 0;
  auto params = m.parameters();
  for (const auto& p : params) total += p.numel();
  if (flat.dim() != 1 || flat.numel() != total)
    throw std::runtime_error("parameter count " + std::to_string(flat.numel()) +
                             " does not match the network's " + std::to_string(total));
  for (auto& p : params) {
    p.copy_(flat.narrow(0, at, p.numel()).view(p.sizes()));
    at += p.numel();
  }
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
