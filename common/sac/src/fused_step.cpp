#include "fused_step.hpp"

#include <dlfcn.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <stdexcept>

namespace airhockey::sac::detail {

namespace {

using SgemmFn = void (*)(const char*, const char*, const int*, const int*, const int*,
                         const float*, const float*, const int*, const float*, const int*,
                         const float*, float*, const int*);

constexpr float kSeluAlpha = 1.6732632423543772848170429916717f;
constexpr float kSeluScale = 1.0507009873554804934193349852946f;

// exp(x) for x <= 0 (clamped at -87, where exp is ~1.6e-38): Cephes' expf (Cody-Waite range
// reduction, degree-6 polynomial, ~1 ulp), branch-free so that the loops below vectorise.
inline __attribute__((always_inline)) float exp_nonpositive(float x) {
  x = std::min(std::max(x, -87.0f), 0.0f);
  const float n = (x * 1.44269504088896341f + 12582912.0f) - 12582912.0f;  // round(x / ln 2)
  float r = x - n * 0.693359375f;
  r = r - n * -2.12194440e-4f;
  float p = 1.9875691500e-4f;
  p = p * r + 1.3981999507e-3f;
  p = p * r + 8.3334519073e-3f;
  p = p * r + 4.1665795894e-2f;
  p = p * r + 1.6666665459e-1f;
  p = p * r + 5.0000001201e-1f;
  const float e = p * r * r + r + 1.0f;
  const std::int32_t bits = (static_cast<std::int32_t>(n) + 127) * (1 << 23);
  float scale;
  std::memcpy(&scale, &bits, sizeof scale);
  return e * scale;
}

// z[r][c] <- act(z[r][c] + b[c]) (act: SELU or ReLU), or just + b[c] when !activate.
__attribute__((target_clones("arch=x86-64-v4", "arch=x86-64-v3", "default"))) void bias_activation(
    float* z, const float* b, std::int64_t rows, std::int64_t cols, bool activate, bool selu) {
  for (std::int64_t r = 0; r < rows; ++r) {
    float* zr = z + r * cols;
    if (!activate) {
      for (std::int64_t c = 0; c < cols; ++c) zr[c] += b[c];
    } else if (selu) {
      for (std::int64_t c = 0; c < cols; ++c) {
        const float v = zr[c] + b[c];
        const float neg = kSeluScale * kSeluAlpha * (exp_nonpositive(v) - 1.0f);
        zr[c] = v > 0.0f ? kSeluScale * v : neg;
      }
    } else {
      for (std::int64_t c = 0; c < cols; ++c) zr[c] = std::max(zr[c] + b[c], 0.0f);
    }
  }
}

// d <- d * act'(z) from the activation's output h = act(z): SELU' = scale (z > 0) or
// h + scale * alpha (z <= 0); ReLU' = [z > 0]. (act(z) > 0 exactly when z > 0.)
__attribute__((target_clones("arch=x86-64-v4", "arch=x86-64-v3", "default"))) void activation_grad(
    float* d, const float* h, std::int64_t n, bool selu) {
  if (selu) {
    for (std::int64_t i = 0; i < n; ++i)
      d[i] *= h[i] > 0.0f ? kSeluScale : h[i] + kSeluScale * kSeluAlpha;
  } else {
    for (std::int64_t i = 0; i < n; ++i) d[i] = h[i] > 0.0f ? d[i] : 0.0f;
  }
}

// g[c] <- sum_r d[r][c]
void column_sums(const float* d, std::int64_t rows, std::int64_t cols, float* g) {
  std::fill(g, g + cols, 0.0f);
  for (std::int64_t r = 0; r < rows; ++r)
    for (std::int64_t c = 0; c < cols; ++c) g[c] += d[r * cols + c];
}

// Layer normalisation of each row of z [rows, cols], the bias and activation left to the caller:
// nhat = (z - mean) / sqrt(var + eps) (biased variance), z <- g * nhat.
void layer_norm_forward(float* z, const float* g, std::int64_t rows, std::int64_t cols,
                        float eps, float* nhat, float* inv_std) {
  const float inv_n = 1.0f / static_cast<float>(cols);
  for (std::int64_t r = 0; r < rows; ++r) {
    float* zr = z + r * cols;
    float* nr = nhat + r * cols;
    float mean = 0.0f;
    for (std::int64_t c = 0; c < cols; ++c) mean += zr[c];
    mean *= inv_n;
    float var = 0.0f;
    for (std::int64_t c = 0; c < cols; ++c) var += (zr[c] - mean) * (zr[c] - mean);
    const float is = 1.0f / std::sqrt(var * inv_n + eps);
    inv_std[r] = is;
    for (std::int64_t c = 0; c < cols; ++c) {
      nr[c] = (zr[c] - mean) * is;
      zr[c] = g[c] * nr[c];
    }
  }
}

// d: the gradient w.r.t. the normalisation's output y = g nhat + beta [rows, cols], replaced by
// the gradient w.r.t. its input z: inv_std (d g - mean(d g) - nhat mean(d g nhat)) per row.
// dg, dbeta (both or neither may be null): the gain's and bias's gradients, written.
void layer_norm_backward(float* d, const float* nhat, const float* inv_std, const float* g,
                         std::int64_t rows, std::int64_t cols, float* dg, float* dbeta) {
  if (dg) {
    std::fill(dg, dg + cols, 0.0f);
    std::fill(dbeta, dbeta + cols, 0.0f);
  }
  const float inv_n = 1.0f / static_cast<float>(cols);
  for (std::int64_t r = 0; r < rows; ++r) {
    float* dr = d + r * cols;
    const float* nr = nhat + r * cols;
    float m1 = 0.0f, m2 = 0.0f;
    for (std::int64_t c = 0; c < cols; ++c) {
      if (dg) {
        dg[c] += dr[c] * nr[c];
        dbeta[c] += dr[c];
      }
      const float dn = dr[c] * g[c];
      m1 += dn;
      m2 += dn * nr[c];
    }
    m1 *= inv_n;
    m2 *= inv_n;
    for (std::int64_t c = 0; c < cols; ++c) dr[c] = inv_std[r] * (dr[c] * g[c] - m1 - nr[c] * m2);
  }
}

float softplus(float x) {  // log(1 + e^x), stable
  return std::max(x, 0.0f) + std::log1p(std::exp(-std::abs(x)));
}

}  // namespace

__attribute__((target_clones("arch=x86-64-v4", "arch=x86-64-v3", "default"))) void adam_update(
    float* p, const float* g, float* m, float* v, std::int64_t n, float beta1, float c1,
    float beta2, float c2, float step_size, float sqrt_bc2, float eps) {
  // The same float operations, in the same order, as FlatAdam's tensor ops (LibTorch's vectorised
  // add_ with alpha is a fused multiply-add), so both agree to the last bit on FMA machines.
  for (std::int64_t i = 0; i < n; ++i) {
    const float mi = std::fma(g[i], c1, m[i] * beta1);
    const float vi = v[i] * beta2 + c2 * g[i] * g[i];
    m[i] = mi;
    v[i] = vi;
    p[i] -= step_size * (mi / (std::sqrt(vi) / sqrt_bc2 + eps));
  }
}

__attribute__((target_clones("arch=x86-64-v4", "arch=x86-64-v3", "default"))) void blend(float* target,
                                                                       const float* online,
                                                                       std::int64_t n, float tau,
                                                                       float keep) {
  for (std::int64_t i = 0; i < n; ++i) target[i] = std::fma(online[i], tau, target[i] * keep);
}

const float* FusedSac::Spec::weight(const float* p, std::size_t l, int k) const {
  return p + w_off[l] + k * widths[l] * widths[l + 1];
}
const float* FusedSac::Spec::bias(const float* p, std::size_t l, int k) const {
  return p + b_off[l] + k * widths[l + 1];
}
const float* FusedSac::Spec::norm_gain(const float* p, std::size_t l, int k) const {
  return p + g_off[l] + k * widths[l + 1];
}
const float* FusedSac::Spec::norm_bias(const float* p, std::size_t l, int k) const {
  return p + n_off[l] + k * widths[l + 1];
}

FusedSac::FusedSac(std::int64_t obs_dim, std::int64_t act_dim,
                   const std::vector<std::int64_t>& hidden, const std::string& activation,
                   std::int64_t batch, double log_std_min, double log_std_max,
                   bool critic_layer_norm)
    : O_(obs_dim),
      A_(act_dim),
      B_(batch),
      selu_(activation == "selu"),
      ls_min_(static_cast<float>(log_std_min)),
      ls_max_(static_cast<float>(log_std_max)) {
  if (activation != "selu" && activation != "relu")
    throw std::invalid_argument("unknown activation '" + activation + "'");
  void* sym = dlsym(RTLD_DEFAULT, "sgemm_");
  if (!sym) throw std::runtime_error("FusedSac: no BLAS sgemm_ in the process");
  sgemm_ = sym;

  auto build = [](Spec& s, std::int64_t in, const std::vector<std::int64_t>& h, std::int64_t out,
                  bool linear, std::int64_t members, bool layer_norm) {
    s.widths = {in};
    s.widths.insert(s.widths.end(), h.begin(), h.end());
    s.widths.push_back(out);
    s.linear = linear;
    s.layer_norm = layer_norm;
    s.members = members;
    std::int64_t at = 0;
    for (std::size_t l = 0; l + 1 < s.widths.size(); ++l) {
      s.w_off.push_back(at);
      at += members * s.widths[l] * s.widths[l + 1];
      s.b_off.push_back(at);
      at += members * s.widths[l + 1];
      if (layer_norm && l + 2 < s.widths.size()) {
        s.g_off.push_back(at);
        at += members * s.widths[l + 1];
        s.n_off.push_back(at);
        at += members * s.widths[l + 1];
      }
    }
    s.size = at;
  };
  build(actor_, O_, hidden, 2 * A_, true, 1, false);
  build(critic_, O_ + A_, hidden, 1, false, 2, critic_layer_norm);

  auto buffers = [&](const Spec& s) {
    Buffers b;
    for (std::size_t l = 0; l < s.layers(); ++l)
      b.emplace_back(static_cast<std::size_t>(B_ * s.widths[l + 1]));
    return b;
  };
  ah_ = buffers(actor_);
  anchor_h_ = buffers(actor_);
  ch_[0] = buffers(critic_);
  ch_[1] = buffers(critic_);
  if (critic_layer_norm)
    for (auto& cn : cn_) {
      cn.nhat = buffers(critic_);
      for (std::size_t l = 0; l < critic_.layers(); ++l)
        cn.inv_std.emplace_back(static_cast<std::size_t>(B_));
    }
  std::int64_t widest = 0;
  for (auto w : actor_.widths) widest = std::max(widest, w);
  for (auto w : critic_.widths) widest = std::max(widest, w);
  const auto n = [&](std::int64_t k) { return static_cast<std::size_t>(k); };
  x_.resize(n(B_ * (O_ + A_)));
  y_.resize(n(B_));
  dq_[0].resize(n(B_));
  dq_[1].resize(n(B_));
  g1_.resize(n(B_ * widest));
  g2_.resize(n(B_ * widest));
  a_.resize(n(B_ * A_));
  lp_.resize(n(B_));
  se_.resize(n(B_ * A_));
  mask_.resize(n(B_ * A_));
  da_.resize(n(B_ * A_));
  dout_.resize(n(B_ * 2 * A_));
}

void FusedSac::gemm(bool ta, bool tb, std::int64_t m, std::int64_t n, std::int64_t k, float alpha,
                    const float* a, std::int64_t lda, const float* b, std::int64_t ldb, float beta,
                    float* c, std::int64_t ldc) const {
  // Row-major C[m, n] = alpha op(A) op(B) + beta C is column-major C^T = op(B)^T op(A)^T.
  SgemmFn fn;
  std::memcpy(&fn, &sgemm_, sizeof fn);
  const char tA = ta ? 'T' : 'N', tB = tb ? 'T' : 'N';
  const int M = static_cast<int>(n), N = static_cast<int>(m), K = static_cast<int>(k);
  const int la = static_cast<int>(ldb), lb = static_cast<int>(lda), lc = static_cast<int>(ldc);
  fn(&tB, &tA, &M, &N, &K, &alpha, b, &la, a, &lb, &beta, c, &lc);
}

void FusedSac::forward(const Spec& s, const float* p, int k, const float* x, Buffers& out,
                       NormCache* norms) const {
  const std::size_t L = s.layers();
  for (std::size_t l = 0; l < L; ++l) {
    const std::int64_t in = s.widths[l], o = s.widths[l + 1];
    const float* src = l == 0 ? x : out[l - 1].data();
    // Z = X W^T (Linear) or X W.
    gemm(false, s.linear, B_, o, in, 1.0f, src, in, s.weight(p, l, k), s.linear ? in : o, 0.0f,
         out[l].data(), o);
    if (s.layer_norm && l + 1 < L) {
      // act(g nhat(Z + b) + beta).
      bias_activation(out[l].data(), s.bias(p, l, k), B_, o, false, selu_);
      layer_norm_forward(out[l].data(), s.norm_gain(p, l, k), B_, o,
                         static_cast<float>(kLayerNormEps), norms->nhat[l].data(),
                         norms->inv_std[l].data());
      bias_activation(out[l].data(), s.norm_bias(p, l, k), B_, o, true, selu_);
    } else {
      bias_activation(out[l].data(), s.bias(p, l, k), B_, o, l + 1 < L, selu_);
    }
  }
}

void FusedSac::backward(const Spec& s, const float* p, int k, const float* x, const Buffers& out,
                        float* grad, std::int64_t c0, std::int64_t nc, float* dx, float dx_beta,
                        const NormCache* norms) {
  float* dz = g1_.data();
  float* dh = g2_.data();
  for (std::size_t l = s.layers(); l-- > 0;) {
    const std::int64_t in = s.widths[l], o = s.widths[l + 1];
    const float* src = l == 0 ? x : out[l - 1].data();
    const float* w = s.weight(p, l, k);
    if (grad) {
      float* gw = grad + (s.weight(p, l, k) - p);
      float* gb = grad + (s.bias(p, l, k) - p);
      if (s.linear) gemm(true, false, o, in, B_, 1.0f, dz, o, src, in, 0.0f, gw, in);  // dZ^T X
      else gemm(true, false, in, o, B_, 1.0f, src, in, dz, o, 0.0f, gw, o);            // X^T dZ
      column_sums(dz, B_, o, gb);
    }
    if (l > 0) {
      // dH = dZ W (Linear) or dZ W^T, then through the activation of layer l - 1.
      gemm(false, !s.linear, B_, in, o, 1.0f, dz, o, w, s.linear ? in : o, 0.0f, dh, in);
      activation_grad(dh, out[l - 1].data(), B_ * in, selu_);
      if (s.layer_norm) {
        // Through layer l - 1's normalisation: its gain's and bias's gradients, then dZ.
        float* gg = grad ? grad + (s.norm_gain(p, l - 1, k) - p) : nullptr;
        float* gn = grad ? grad + (s.norm_bias(p, l - 1, k) - p) : nullptr;
        layer_norm_backward(dh, norms->nhat[l - 1].data(), norms->inv_std[l - 1].data(),
                            s.norm_gain(p, l - 1, k), B_, in, gg, gn);
      }
      std::swap(dz, dh);
    } else if (dx) {
      // Columns [c0, c0 + nc) of dX only.
      if (s.linear) gemm(false, false, B_, nc, o, 1.0f, dz, o, w + c0, in, dx_beta, dx, nc);
      else gemm(false, true, B_, nc, o, 1.0f, dz, o, w + c0 * o, o, dx_beta, dx, nc);
    }
  }
}

void FusedSac::head(const float* out, const float* eps) {
  static const float half_log_2pi = static_cast<float>(0.5 * std::log(2.0 * M_PI));
  static const float log2 = static_cast<float>(std::log(2.0));
  for (std::int64_t b = 0; b < B_; ++b) {
    float lp = 0.0f;
    for (std::int64_t i = 0; i < A_; ++i) {
      const float mu = out[b * 2 * A_ + i], raw = out[b * 2 * A_ + A_ + i];
      const float ls = std::min(std::max(raw, ls_min_), ls_max_);
      const float e = eps[b * A_ + i];
      const float se = std::exp(ls) * e;
      const float u = mu + se;
      a_[b * A_ + i] = std::tanh(u);
      se_[b * A_ + i] = se;
      mask_[b * A_ + i] = raw >= ls_min_ && raw <= ls_max_ ? 1.0f : 0.0f;
      lp += (-0.5f * e * e - ls - half_log_2pi) - 2.0f * (log2 - u - softplus(-2.0f * u));
    }
    lp_[b] = lp;
  }
}

FusedSac::CriticResult FusedSac::critic_gradient(const float* actor, const float* critics,
                                                 const float* targets, const Batch& batch,
                                                 const float* eps_next, float alpha, float gamma,
                                                 bool huber, float huber_delta,
                                                 float* critic_grad) {
  const std::int64_t C = O_ + A_;
  auto fill_input = [&](const float* obs, const float* act) {
    for (std::int64_t b = 0; b < B_; ++b) {
      std::copy(obs + b * O_, obs + (b + 1) * O_, x_.data() + b * C);
      std::copy(act + b * A_, act + (b + 1) * A_, x_.data() + b * C + O_);
    }
  };
  // Target, no gradient: a' ~ pi(.|s'), both target critics.
  forward(actor_, actor, 0, batch.next, ah_);
  head(ah_.back().data(), eps_next);
  fill_input(batch.next, a_.data());
  forward(critic_, targets, 0, x_.data(), ch_[0], &cn_[0]);
  forward(critic_, targets, 1, x_.data(), ch_[1], &cn_[1]);
  const float* t0 = ch_[0].back().data();
  const float* t1 = ch_[1].back().data();
  for (std::int64_t b = 0; b < B_; ++b)
    y_[b] = batch.rew[b] + gamma * (1.0f - batch.term[b]) * (std::min(t0[b], t1[b]) - alpha * lp_[b]);

  // Online critics and their loss.
  fill_input(batch.obs, batch.act);
  forward(critic_, critics, 0, x_.data(), ch_[0], &cn_[0]);
  forward(critic_, critics, 1, x_.data(), ch_[1], &cn_[1]);
  CriticResult r;
  const float inv_b = 1.0f / static_cast<float>(B_);
  for (int k = 0; k < 2; ++k) {
    const float* q = ch_[k].back().data();
    double sum = 0;
    for (std::int64_t b = 0; b < B_; ++b) {
      const float d = q[b] - y_[b];
      if (huber) {
        const float ad = std::abs(d);
        sum += ad <= huber_delta ? 0.5f * d * d : huber_delta * (ad - 0.5f * huber_delta);
        dq_[k][b] = (ad <= huber_delta ? d : std::copysign(huber_delta, d)) * inv_b;
      } else {
        sum += d * d;
        dq_[k][b] = 2.0f * d * inv_b;
      }
      if (k == 0) r.mean_q1 += q[b];
    }
    r.loss += sum / static_cast<double>(B_);
  }
  r.mean_q1 /= static_cast<double>(B_);
  for (int k = 0; k < 2; ++k) {
    std::copy(dq_[k].begin(), dq_[k].end(), g1_.begin());
    backward(critic_, critics, k, x_.data(), ch_[k], critic_grad, 0, 0, nullptr, 0.0f, &cn_[k]);
  }
  return r;
}

FusedSac::ActorResult FusedSac::actor_gradient(const float* actor, const float* critics,
                                               const float* obs, const float* eps, float alpha,
                                               float* actor_grad, const Anchor* anchor) {
  const std::int64_t C = O_ + A_;
  forward(actor_, actor, 0, obs, ah_);
  head(ah_.back().data(), eps);
  for (std::int64_t b = 0; b < B_; ++b) {
    std::copy(obs + b * O_, obs + (b + 1) * O_, x_.data() + b * C);
    std::copy(a_.data() + b * A_, a_.data() + (b + 1) * A_, x_.data() + b * C + O_);
  }
  forward(critic_, critics, 0, x_.data(), ch_[0], &cn_[0]);
  forward(critic_, critics, 1, x_.data(), ch_[1], &cn_[1]);
  const float* q0 = ch_[0].back().data();
  const float* q1 = ch_[1].back().data();
  const float inv_b = 1.0f / static_cast<float>(B_);
  ActorResult r;
  for (std::int64_t b = 0; b < B_; ++b) {
    const bool first = q0[b] <= q1[b];  // torch::min's choice on ties: the first
    r.loss += alpha * lp_[b] - (first ? q0[b] : q1[b]);
    r.mean_log_prob += lp_[b];
    dq_[0][b] = first ? -inv_b : 0.0f;
    dq_[1][b] = first ? 0.0f : -inv_b;
  }
  r.loss /= static_cast<double>(B_);
  r.mean_log_prob /= static_cast<double>(B_);
  // dL/da through the frozen critics (action columns of their input only).
  for (int k = 0; k < 2; ++k) {
    std::copy(dq_[k].begin(), dq_[k].end(), g1_.begin());
    backward(critic_, critics, k, x_.data(), ch_[k], nullptr, O_, A_, da_.data(),
             k == 0 ? 0.0f : 1.0f, &cn_[k]);
  }
  // The anchor's pull, w S mean_b ||x - a_anchor||^2 / A with S = mean |min Q| (constant), x the
  // sampled action a (its gradient joins dL/da) or tanh(mu) (its gradient goes to mu alone).
  const bool pull = anchor != nullptr && anchor->actor != nullptr && anchor->weight > 0.0f;
  float pull_c = 0.0f;
  const float* anchor_out = nullptr;
  if (pull) {
    forward(actor_, anchor->actor, 0, obs, anchor_h_);
    anchor_out = anchor_h_.back().data();
    double scale = 0.0, dist = 0.0;
    for (std::int64_t b = 0; b < B_; ++b) scale += std::fabs(std::min(q0[b], q1[b]));
    scale /= static_cast<double>(B_);
    pull_c = static_cast<float>(2.0 * anchor->weight * scale) / static_cast<float>(B_ * A_);
    const float* out = ah_.back().data();
    for (std::int64_t b = 0; b < B_; ++b)
      for (std::int64_t i = 0; i < A_; ++i) {
        const std::int64_t j = b * A_ + i;
        const float x = anchor->mean ? std::tanh(out[b * 2 * A_ + i]) : a_[j];
        const float d = x - std::tanh(anchor_out[b * 2 * A_ + i]);
        dist += static_cast<double>(d) * d;
        if (!anchor->mean) da_[j] += pull_c * d;
      }
    r.anchor_distance = dist / static_cast<double>(B_ * A_);
    r.loss += anchor->weight * scale * r.anchor_distance;
  }
  // Through a = tanh(u), u = mu + exp(ls) eps, log pi: dlogpi/du = 2 tanh(u), dlogpi/dls = -1
  // (direct), du/dls = exp(ls) eps; clamp passes the gradient inside [min, max] only.
  const float ga = alpha * inv_b;
  for (std::int64_t b = 0; b < B_; ++b)
    for (std::int64_t i = 0; i < A_; ++i) {
      const std::int64_t j = b * A_ + i;
      const float a = a_[j];
      const float gu = da_[j] * (1.0f - a * a) + ga * 2.0f * a;
      dout_[b * 2 * A_ + i] = gu;
      dout_[b * 2 * A_ + A_ + i] = mask_[j] * (gu * se_[j] - ga);
      if (pull && anchor->mean) {
        const float m = std::tanh(ah_.back()[static_cast<std::size_t>(b * 2 * A_ + i)]);
        dout_[b * 2 * A_ + i] += pull_c * (m - std::tanh(anchor_out[b * 2 * A_ + i])) * (1.0f - m * m);
      }
    }
  std::copy(dout_.begin(), dout_.end(), g1_.begin());
  backward(actor_, actor, 0, obs, ah_, actor_grad, 0, 0, nullptr, 0.0f);
  return r;
}

}  // namespace airhockey::sac::detail
