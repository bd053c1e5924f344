#pragma once
// Internal: the SAC gradient step's maths written out by hand (forward and backward of the MLPs,
// squashed Gaussian, losses) on raw float buffers, with every matrix product one BLAS sgemm_ call
// (the BLAS LibTorch itself uses, found at run time) and the element-wise work in fused loops.
//
// Why: at batch 64 and 128-wide layers one LibTorch op costs about as much in dispatch,
// allocation and autograd bookkeeping as its arithmetic; a full step is ~600 such ops, so only
// about a quarter of a LibTorch-autograd step was BLAS time (perf). The maths is exactly the
// autograd step's (the tests compare both gradients, math_test.cpp `FusedSac.*`).
//
// Parameter layouts are those of the flat groups in agent.cpp: the actor as torch::nn::Linear
// layers (W [out, in], b [out], layer by layer), the twin critics as TwinCritic
// (W [2, in, out], b [2, 1, out], layer by layer). Not thread-safe (scratch buffers are members).

#include <cstdint>
#include <string>
#include <vector>

namespace airhockey::sac::detail {

/// The epsilon of the critics' layer normalisation (torch::nn::LayerNorm's default).
constexpr double kLayerNormEps = 1e-5;

/// One Adam step (PyTorch's formulation, no weight decay) on n floats in one pass:
/// m <- b1 m + c1 g; v <- b2 v + c2 g^2; p <- p - step_size m / (sqrt(v) / sqrt_bc2 + eps)
/// with c1 = 1 - b1, c2 = 1 - b2 (rounded from double, as LibTorch's scalars), step_size = lr / bc1.
void adam_update(float* p, const float* g, float* m, float* v, std::int64_t n, float beta1,
                 float c1, float beta2, float c2, float step_size, float sqrt_bc2, float eps);

/// target <- keep target + tau online, n floats (keep = 1 - tau, rounded from double).
void blend(float* target, const float* online, std::int64_t n, float tau, float keep);

class FusedSac {
 public:
  FusedSac(std::int64_t obs_dim, std::int64_t act_dim, const std::vector<std::int64_t>& hidden,
           const std::string& activation, std::int64_t batch, double log_std_min,
           double log_std_max, bool critic_layer_norm = false);

  struct Batch {
    const float *obs, *act, *rew, *next, *term;  // [B, O], [B, A], [B], [B, O], [B]
  };
  struct CriticResult {
    double loss = 0;     // sum of both critics' mean losses
    double mean_q1 = 0;  // mean of critic 1's Q on the batch
  };
  struct ActorResult {
    double loss = 0;           // mean(alpha log pi - min(Q1, Q2)) (+ the anchor's term)
    double mean_log_prob = 0;  // mean(log pi)
    double anchor_distance = 0;  // mean_b ||a - a_anchor||^2 / A (0 without an anchor)
  };
  /// The pull towards an anchor policy: parameters in the actor's layout, weight w (w > 0), on
  /// the sampled action a or (mean) on tanh(mu) alone.
  struct Anchor {
    const float* actor = nullptr;
    float weight = 0.0f;
    bool mean = false;
  };

  /// TD target y = r + gamma (1 - term) (min(Q1', Q2')(s', a') - alpha log pi(a'|s')), a' from
  /// the actor with noise eps_next [B, A]; then the gradient of
  /// sum_k mean_b loss(Q_k(s, a) - y) w.r.t. the critic parameters, written (not accumulated)
  /// into `critic_grad`.
  CriticResult critic_gradient(const float* actor, const float* critics, const float* targets,
                               const Batch& batch, const float* eps_next, float alpha, float gamma,
                               bool huber, float huber_delta, float* critic_grad);

  /// Gradient of mean_b(alpha log pi(a|s) - min_k Q_k(s, a)), a = tanh(mu + sigma eps), w.r.t.
  /// the actor parameters (critics frozen), written into `actor_grad`. With an anchor (non-null,
  /// weight w > 0) the loss gains w * S * mean_b ||a - tanh(mu_anchor(s))||^2 / A, S =
  /// mean_b |min_k Q_k| held constant, a the sampled action or (Anchor::mean) tanh(mu).
  ActorResult actor_gradient(const float* actor, const float* critics, const float* obs,
                             const float* eps, float alpha, float* actor_grad,
                             const Anchor* anchor = nullptr);

  std::int64_t actor_size() const { return actor_.size; }
  std::int64_t critic_size() const { return critic_.size; }

 private:
  struct Spec {
    std::vector<std::int64_t> widths, w_off, b_off;
    std::vector<std::int64_t> g_off, n_off;  // layer normalisation's gain and bias (hidden layers)
    bool linear = false;  // W stored [out, in] (torch::nn::Linear), else [in, out] per member
    bool layer_norm = false;
    std::int64_t members = 1, size = 0;
    const float* weight(const float* p, std::size_t l, int k) const;
    const float* bias(const float* p, std::size_t l, int k) const;
    const float* norm_gain(const float* p, std::size_t l, int k) const;
    const float* norm_bias(const float* p, std::size_t l, int k) const;
    std::size_t layers() const { return widths.size() - 1; }
  };
  using Buffers = std::vector<std::vector<float>>;
  // What the backward pass of a layer normalisation needs, per hidden layer: the normalised
  // pre-activation nhat [B, out] and 1 / sqrt(var + eps) per row [B].
  struct NormCache {
    Buffers nhat, inv_std;
  };

  void gemm(bool ta, bool tb, std::int64_t m, std::int64_t n, std::int64_t k, float alpha,
            const float* a, std::int64_t lda, const float* b, std::int64_t ldb, float beta,
            float* c, std::int64_t ldc) const;
  // norms: required when s.layer_norm (written), else unused.
  void forward(const Spec& s, const float* p, int k, const float* x, Buffers& out,
               NormCache* norms = nullptr) const;
  // dz: gradient w.r.t. the last layer's output [B, out]; overwritten. grad (may be null): the
  // member's parameter gradient, written. dx (may be null): the gradient w.r.t. input columns
  // [c0, c0 + nc), [B, nc], added to dx * dx_beta.
  void backward(const Spec& s, const float* p, int k, const float* x, const Buffers& out,
                float* grad, std::int64_t c0, std::int64_t nc, float* dx, float dx_beta,
                const NormCache* norms = nullptr);
  // a = tanh(mu + exp(clamp(ls)) eps) and log pi from the actor's output [B, 2A].
  void head(const float* out, const float* eps);

  std::int64_t O_, A_, B_;
  bool selu_;
  float ls_min_, ls_max_;
  Spec actor_, critic_;
  void* sgemm_ = nullptr;
  // Scratch.
  Buffers ah_, anchor_h_, ch_[2];
  NormCache cn_[2];
  std::vector<float> x_, y_, dq_[2], g1_, g2_, a_, lp_, se_, mask_, da_, dout_;
};

}  // namespace airhockey::sac::detail
