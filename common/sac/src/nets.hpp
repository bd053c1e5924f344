#pragma once
// Internal: the LibTorch networks and maths of SAC (not a public header: includes torch).

#include <torch/torch.h>

#include <cstdint>
#include <string>
#include <vector>

#include "fused_step.hpp"

namespace airhockey::sac::detail {

/// Linear layers of widths in -> hidden... -> out with `activation` ("selu"/"relu") between them
/// (none after the last).
torch::nn::Sequential make_mlp(std::int64_t in, const std::vector<std::int64_t>& hidden,
                               std::int64_t out, const std::string& activation);

/// Gaussian policy head: obs [B, obs_dim] -> mean and clamped log std, both [B, act_dim].
struct ActorImpl : torch::nn::Module {
  ActorImpl(std::int64_t obs_dim, std::int64_t act_dim, const std::vector<std::int64_t>& hidden,
            const std::string& activation, double log_std_min, double log_std_max);
  std::pair<torch::Tensor, torch::Tensor> forward(const torch::Tensor& obs);

  torch::nn::Sequential net{nullptr};
  std::int64_t act_dim;
  double log_std_min, log_std_max;
};
TORCH_MODULE(Actor);

/// Q network: (obs [B, obs_dim], act [B, act_dim]) -> Q [B].
struct CriticImpl : torch::nn::Module {
  CriticImpl(std::int64_t obs_dim, std::int64_t act_dim, const std::vector<std::int64_t>& hidden,
             const std::string& activation);
  torch::Tensor forward(const torch::Tensor& obs, const torch::Tensor& act);

  torch::nn::Sequential net{nullptr};
};
TORCH_MODULE(Critic);

/// The twin critics as one module: every layer holds both critics' weights, W [2, in, out] and
/// b [2, 1, out], evaluated with one batched matmul (half the tensor ops of two modules).
/// (obs [B, obs_dim], act [B, act_dim]) -> Q [2, B] (row k is critic k). Initialised like
/// torch::nn::Linear: W and b uniform in +-1/sqrt(in). With `layer_norm`, each hidden layer's
/// linear map is followed by a layer normalisation with learned gain g and bias beta
/// ([2, 1, out] each, starting at 1 and 0), before the activation:
///   y = g * (z - mean(z)) / sqrt(var(z) + kLayerNormEps) + beta   (mean, biased var over the row).
/// Parameters in registration order: w0, b0, (g0, beta0,) w1, b1, ... the fused step's layout.
struct TwinCriticImpl : torch::nn::Module {
  TwinCriticImpl(std::int64_t obs_dim, std::int64_t act_dim,
                 const std::vector<std::int64_t>& hidden, const std::string& activation,
                 bool layer_norm = false);
  torch::Tensor forward(const torch::Tensor& obs, const torch::Tensor& act);
  /// Parameters of critic k (0 or 1), flattened layer by layer (W, b, then g and beta if any).
  std::vector<float> member_parameters(int k) const;

  std::vector<torch::Tensor> weights, biases;
  std::vector<torch::Tensor> norm_gains, norm_biases;  // per hidden layer; empty without layer_norm
  bool selu;
};
TORCH_MODULE(TwinCritic);

/// log pi(a|s) of a = tanh(u), u = mu + exp(log_std) * eps, summed over the action dimension:
///   sum_i [ -eps_i^2 / 2 - log_std_i - log(2 pi) / 2 - log(1 - tanh(u_i)^2) ],
/// with log(1 - tanh(u)^2) = 2 (log 2 - u - softplus(-2 u)) for stability. Shapes [B, A] -> [B].
torch::Tensor squashed_log_prob(const torch::Tensor& eps, const torch::Tensor& log_std,
                                const torch::Tensor& u);

/// Reparameterised sample: returns (a = tanh(u), log pi(a|s)) with u = mu + std * eps.
std::pair<torch::Tensor, torch::Tensor> sample_action(const torch::Tensor& mu,
                                                      const torch::Tensor& log_std,
                                                      const torch::Tensor& eps);

/// Mean Huber loss of the paper: 0.5 d^2 if |d| <= delta, else delta (|d| - delta / 2), d = q - y.
torch::Tensor huber_loss(const torch::Tensor& q, const torch::Tensor& y, double delta);
/// Mean squared error.
torch::Tensor mse_loss(const torch::Tensor& q, const torch::Tensor& y);

/// target <- tau * online + (1 - tau) * target, parameter by parameter (same architecture).
void soft_update(torch::nn::Module& target, const torch::nn::Module& online, double tau);
/// target <- online exactly.
void hard_update(torch::nn::Module& target, const torch::nn::Module& online);

/// The parameters of one or more modules made views into one contiguous tensor `data`, with
/// gradients as views into `grad` (so a whole group is zeroed, stepped and blended in a few ops).
/// Backward accumulates in place into those views; never reset the grads to undefined.
struct FlatGroup {
  torch::Tensor data, grad;
  std::vector<torch::Tensor> params;
};
FlatGroup flatten(const std::vector<torch::Tensor>& params, bool with_grad);

/// Adam (Kingma and Ba; PyTorch's formulation, no weight decay) on one flat tensor.
struct FlatAdam {
  double lr = 1e-3, beta1 = 0.9, beta2 = 0.999, eps = 1e-8;
  torch::Tensor m, v;
  std::int64_t t = 0;
  void init(const torch::Tensor& like, double learning_rate);
  void step(torch::Tensor& param, const torch::Tensor& grad);
};

/// Copies `flat` (as from flat_parameters) into the module's parameters, in order.
void load_flat_parameters(torch::nn::Module& m, const torch::Tensor& flat);

/// All parameters of a module, flattened and concatenated.
std::vector<float> flat_parameters(const torch::nn::Module& m);

/// o -> o * scale + offset per entry, the map of SacConfig::observation_low/high onto [-1, 1]
/// (identity when both are empty).
class ObservationScaling {
 public:
  ObservationScaling() = default;
  ObservationScaling(const std::vector<double>& low, const std::vector<double>& high) {
    for (std::size_t i = 0; i < low.size(); ++i) {
      const double s = 2.0 / (high[i] - low[i]);
      scale_.push_back(static_cast<float>(s));
      offset_.push_back(static_cast<float>(-1.0 - low[i] * s));
    }
  }
  /// Scales `rows` observations stored one after another, in place.
  void apply(float* obs, std::size_t rows) const {
    const std::size_t n = scale_.size();
    if (n == 0) return;
    for (std::size_t r = 0; r < rows; ++r)
      for (std::size_t i = 0; i < n; ++i) obs[r * n + i] = obs[r * n + i] * scale_[i] + offset_[i];
  }

 private:
  std::vector<float> scale_, offset_;
};

}  // namespace airhockey::sac::detail
