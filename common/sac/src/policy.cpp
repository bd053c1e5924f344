#include "sac/policy.hpp"

#include <stdexcept>

#include "nets.hpp"

namespace airhockey::sac {

struct Policy::Impl {
  detail::Actor actor{nullptr};
  std::int64_t obs_dim = 0, act_dim = 0;
  detail::ObservationScaling scaling;  ///< the agent's, from the file (none in older exports)
};

Policy::Policy(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Policy::~Policy() = default;
Policy::Policy(Policy&&) noexcept = default;
Policy& Policy::operator=(Policy&&) noexcept = default;

Policy Policy::load(const std::string& path) {
  auto impl = std::make_unique<Impl>();
  try {
    torch::serialize::InputArchive ar;
    ar.load_from(path);
    c10::IValue v;
    ar.read("format", v);
    if (v.toStringRef() != "airhockey-sac-policy-1")
      throw std::runtime_error(path + ": not an exported SAC policy (format '" + v.toStringRef() +
                               "')");
    ar.read("obs_dim", v);
    impl->obs_dim = v.toInt();
    ar.read("act_dim", v);
    impl->act_dim = v.toInt();
    torch::Tensor h;
    ar.read("hidden", h);
    std::vector<std::int64_t> hidden;
    for (std::int64_t i = 0; i < h.numel(); ++i) hidden.push_back(h[i].item<std::int64_t>());
    ar.read("activation", v);
    const std::string activation = v.toStringRef();
    ar.read("log_std_min", v);
    const double lo = v.toDouble();
    ar.read("log_std_max", v);
    const double hi = v.toDouble();
    impl->actor = detail::Actor(impl->obs_dim, impl->act_dim, hidden, activation, lo, hi);
    std::vector<double> low, high;
    torch::Tensor b;
    if (ar.try_read("observation_low", b))
      for (std::int64_t i = 0; i < b.numel(); ++i) low.push_back(b[i].item<double>());
    if (ar.try_read("observation_high", b))
      for (std::int64_t i = 0; i < b.numel(); ++i) high.push_back(b[i].item<double>());
    if (low.size() != high.size() || (!low.empty() && static_cast<std::int64_t>(low.size()) != impl->obs_dim))
      throw std::runtime_error(path + ": observation bounds of the wrong size");
    impl->scaling = detail::ObservationScaling(low, high);
    torch::Tensor flat;
    ar.read("actor_params", flat);
    detail::load_flat_parameters(*impl->actor, flat);
    impl->actor->eval();
  } catch (const c10::Error& e) {
    throw std::runtime_error("cannot load policy " + path + ": " + e.what_without_backtrace());
  }
  return Policy(std::move(impl));
}

std::int64_t Policy::obs_dim() const { return impl_->obs_dim; }
std::int64_t Policy::act_dim() const { return impl_->act_dim; }

void Policy::act(const float* obs, float* action) const {
  torch::NoGradGuard no_grad;
  std::vector<float> scaled(obs, obs + impl_->obs_dim);
  impl_->scaling.apply(scaled.data(), 1);
  auto o = torch::from_blob(scaled.data(), {1, impl_->obs_dim}, torch::kFloat32);
  auto a = torch::tanh(impl_->actor->forward(o).first).contiguous();
  std::copy(a.data_ptr<float>(), a.data_ptr<float>() + impl_->act_dim, action);
}

std::vector<float> Policy::act(const std::vector<float>& obs) const {
  if (static_cast<std::int64_t>(obs.size()) != impl_->obs_dim)
    throw std::invalid_argument("Policy::act: expected " + std::to_string(impl_->obs_dim) +
                                " observation numbers, got " + std::to_string(obs.size()));
  std::vector<float> a(static_cast<std::size_t>(impl_->act_dim));
  act(obs.data(), a.data());
  return a;
}

}  // namespace airhockey::sac
