#include "sac/agent.hpp"

#include <dlfcn.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <sstream>
#include <stdexcept>

#include "fused_step.hpp"
#include "nets.hpp"
#include "runtime/durable_file.hpp"

namespace airhockey::sac {

using detail::Actor;

namespace {

constexpr const char* kCheckpointFormat = "airhockey-sac-checkpoint-1";
constexpr const char* kPolicyFormat = "airhockey-sac-policy-1";

torch::Tensor gaussian(std::mt19937_64& rng, std::int64_t rows, std::int64_t cols) {
  // A fresh distribution per call: its cached value never outlives the call, so the engine state
  // alone is the complete RNG state (what checkpoints save).
  std::normal_distribution<float> normal(0.0f, 1.0f);
  auto t = torch::empty({rows, cols}, torch::kFloat32);
  float* p = t.data_ptr<float>();
  for (std::int64_t i = 0; i < rows * cols; ++i) p[i] = normal(rng);
  return t;
}

void fill_gaussian(std::mt19937_64& rng, std::vector<float>& out) {
  std::normal_distribution<float> normal(0.0f, 1.0f);  // fresh per call, as in gaussian()
  for (auto& x : out) x = normal(rng);
}

std::string rng_state(const std::mt19937_64& rng) {
  std::ostringstream os;
  os << rng;
  return os.str();
}

void set_rng_state(std::mt19937_64& rng, const std::string& s) {
  std::istringstream is(s);
  is >> rng;
  if (!is) throw std::runtime_error("checkpoint: malformed RNG state");
}

void write_meta(torch::serialize::OutputArchive& ar, const SacConfig& c, const char* format) {
  ar.write("format", c10::IValue(std::string(format)));
  ar.write("obs_dim", c10::IValue(c.obs_dim));
  ar.write("act_dim", c10::IValue(c.act_dim));
  ar.write("hidden", torch::tensor(c.hidden, torch::kInt64));
  ar.write("activation", c10::IValue(c.activation));
  ar.write("log_std_min", c10::IValue(c.log_std_min));
  ar.write("log_std_max", c10::IValue(c.log_std_max));
  ar.write("observation_low", torch::tensor(c.observation_low, torch::kFloat64));
  ar.write("observation_high", torch::tensor(c.observation_high, torch::kFloat64));
}

struct Meta {
  std::string format;
  std::int64_t obs_dim = 0, act_dim = 0;
  std::vector<std::int64_t> hidden;
  std::string activation;
  double log_std_min = 0, log_std_max = 0;
  std::vector<double> observation_low, observation_high;  ///< empty in files from before scaling
  bool critic_layer_norm = false;  ///< checkpoints only; absent in files from before it
};

Meta read_meta(torch::serialize::InputArchive& ar, const std::string& path) {
  Meta m;
  try {
    c10::IValue v;
    ar.read("format", v);
    m.format = v.toStringRef();
    ar.read("obs_dim", v);
    m.obs_dim = v.toInt();
    ar.read("act_dim", v);
    m.act_dim = v.toInt();
    torch::Tensor h;
    ar.read("hidden", h);
    for (std::int64_t i = 0; i < h.numel(); ++i) m.hidden.push_back(h[i].item<std::int64_t>());
    ar.read("activation", v);
    m.activation = v.toStringRef();
    ar.read("log_std_min", v);
    m.log_std_min = v.toDouble();
    ar.read("log_std_max", v);
    m.log_std_max = v.toDouble();
    torch::Tensor b;
    if (ar.try_read("observation_low", b))
      for (std::int64_t i = 0; i < b.numel(); ++i) m.observation_low.push_back(b[i].item<double>());
    if (ar.try_read("observation_high", b))
      for (std::int64_t i = 0; i < b.numel(); ++i) m.observation_high.push_back(b[i].item<double>());
    if (ar.try_read("critic_layer_norm", v)) m.critic_layer_norm = v.toBool();
  } catch (const c10::Error& e) {
    throw std::runtime_error(path + ": missing or malformed metadata: " + e.what_without_backtrace());
  }
  return m;
}

void atomic_save(torch::serialize::OutputArchive& ar, const std::string& path) {
  const std::string tmp = path + ".tmp";
  try {
    ar.save_to(tmp);
  } catch (const c10::Error& e) {
    throw std::runtime_error("cannot write " + tmp + ": " + e.what_without_backtrace());
  }
  runtime::rename_durably(tmp, path);
}

void load_archive(torch::serialize::InputArchive& ar, const std::string& path) {
  try {
    ar.load_from(path);
  } catch (const c10::Error& e) {
    throw std::runtime_error("cannot read " + path + ": " + e.what_without_backtrace());
  }
}

// OpenBLAS's pool size, if the process's BLAS is OpenBLAS (looked up at run time: the BLAS is
// chosen by the alternatives system, not at link time).
void set_blas_threads(std::int64_t n) {
  if (n <= 0) return;
  using Fn = void (*)(int);
  if (void* sym = dlsym(RTLD_DEFAULT, "openblas_set_num_threads")) {
    Fn fn;
    static_assert(sizeof(fn) == sizeof(sym), "function and object pointers differ in size");
    std::memcpy(&fn, &sym, sizeof fn);
    fn(static_cast<int>(n));
  }
}

std::uint64_t mix_seed(std::uint64_t seed, std::uint64_t stream) {
  // splitmix64 of (seed, stream): independent engines for sampling batches and for acting.
  std::uint64_t z = seed + 0x9E3779B97F4A7C15ull * (stream + 1);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

}  // namespace

struct Agent::Impl {
  explicit Impl(const SacConfig& c)
      : cfg(c),
        replay(static_cast<std::size_t>(c.obs_dim), static_cast<std::size_t>(c.act_dim),
               static_cast<std::size_t>(c.replay_capacity)),
        update_rng(mix_seed(c.seed, 0)),
        act_rng(mix_seed(c.seed, 1)),
        fused(c.obs_dim, c.act_dim, c.hidden, c.activation, c.batch_size, c.log_std_min,
              c.log_std_max, c.critic_layer_norm) {
    torch::set_num_threads(static_cast<int>(c.num_threads));
    set_blas_threads(c.blas_threads);
    torch::manual_seed(c.seed);
    actor = Actor(c.obs_dim, c.act_dim, c.hidden, c.activation, c.log_std_min, c.log_std_max);
    critics = detail::TwinCritic(c.obs_dim, c.act_dim, c.hidden, c.activation, c.critic_layer_norm);
    targets = detail::TwinCritic(c.obs_dim, c.act_dim, c.hidden, c.activation, c.critic_layer_norm);
    // Flat parameter groups (actor, critics, targets with the critics' layout): the fused step
    // reads them as raw buffers, Adam and the soft update are one pass per group.
    std::vector<torch::Tensor> cp = critics->parameters(), tp = targets->parameters();
    actor_g = detail::flatten(actor->parameters(), true);
    critic_g = detail::flatten(cp, true);
    for (auto& p : tp) p.set_requires_grad(false);
    target_g = detail::flatten(tp, false);
    {
      torch::NoGradGuard no_grad;
      target_g.data.copy_(critic_g.data);
    }
    log_alpha = torch::full({1}, std::log(c.initial_alpha), torch::kFloat32);
    alpha_grad = torch::zeros({1}, torch::kFloat32);
    if (fused.actor_size() != actor_g.data.numel() || fused.critic_size() != critic_g.data.numel())
      throw std::logic_error("Agent: fused step and networks disagree on parameter layout");
    const auto B = static_cast<std::size_t>(c.batch_size);
    const auto O = static_cast<std::size_t>(c.obs_dim), A = static_cast<std::size_t>(c.act_dim);
    obs.resize(B * O);
    act_obs.resize(O);
    scaling = detail::ObservationScaling(c.observation_low, c.observation_high);
    act.resize(B * A);
    rew.resize(B);
    next.resize(B * O);
    term.resize(B);
    eps_next.resize(B * A);
    eps.resize(B * A);
    actor_adam.init(actor_g.data, c.actor_lr);
    critic_adam.init(critic_g.data, c.critic_lr);
    alpha_adam.init(log_alpha.detach(), c.alpha_lr);
  }

  double target_entropy() const {
    const auto count = cfg.target_entropy.unit == "episodes" ? counters.episodes
                                                             : counters.actor_steps;
    return cfg.target_entropy.at(count);
  }

  void step(bool train_actor, UpdateStats& s) {
    // The maths of the LibTorch autograd version (docs/sac.md) written out by hand: see
    // fused_step.hpp. Same order of RNG draws: batch, noise for a', then noise for the actor.
    const std::size_t B = static_cast<std::size_t>(cfg.batch_size);
    float gamma = static_cast<float>(cfg.gamma);
    if (cfg.n_step > 1) {
      // n-step returns in `rew`, the bootstrap's discount gamma^m (0: absorbing) as 1 - term with
      // gamma 1 in the fused target y = r + gamma (1 - term) (...).
      replay.sample_n_step(update_rng, B, static_cast<std::size_t>(cfg.n_step), gamma, obs.data(),
                           act.data(), rew.data(), next.data(), term.data());
      for (auto& t : term) t = 1.0f - t;
      gamma = 1.0f;
    } else {
      replay.sample(update_rng, B, obs.data(), act.data(), rew.data(), next.data(), term.data());
    }
    scaling.apply(obs.data(), B);
    scaling.apply(next.data(), B);
    fill_gaussian(update_rng, eps_next);
    const float alpha = std::exp(log_alpha.item<float>());

    const auto c = fused.critic_gradient(
        actor_g.data.data_ptr<float>(), critic_g.data.data_ptr<float>(),
        target_g.data.data_ptr<float>(),
        {obs.data(), act.data(), rew.data(), next.data(), term.data()}, eps_next.data(), alpha,
        gamma, cfg.critic_loss == "huber",
        static_cast<float>(cfg.huber_delta), critic_g.grad.data_ptr<float>());
    critic_adam.step(critic_g.data, critic_g.grad);
    s.critic_loss += c.loss;
    s.mean_q += c.mean_q1;
    ++s.critic_steps;
    ++counters.critic_steps;

    if (train_actor) {
      fill_gaussian(update_rng, eps);
      detail::FusedSac::Anchor pull;
      const double w = anchor_weight();
      if (!anchor.empty() && w > 0.0)
        pull = {anchor.data(), static_cast<float>(w), cfg.policy_anchor_action == "mean"};
      const auto a = fused.actor_gradient(actor_g.data.data_ptr<float>(),
                                          critic_g.data.data_ptr<float>(), obs.data(), eps.data(),
                                          alpha, actor_g.grad.data_ptr<float>(),
                                          pull.actor != nullptr ? &pull : nullptr);
      s.anchor_distance += a.anchor_distance;
      actor_adam.step(actor_g.data, actor_g.grad);
      // Temperature: loss -mean(log_alpha (log pi + H*)), gradient -(mean log pi + H*).
      const double h_target = target_entropy();
      const double la = log_alpha.item<double>();
      alpha_grad.fill_(-(a.mean_log_prob + h_target));
      alpha_adam.step(log_alpha, alpha_grad);
      s.actor_loss += a.loss;
      s.alpha_loss += -la * (a.mean_log_prob + h_target);
      s.entropy += -a.mean_log_prob;
      ++s.actor_steps;
      ++counters.actor_steps;
    }
    detail::blend(target_g.data.data_ptr<float>(), critic_g.data.data_ptr<float>(),
                  target_g.data.numel(), static_cast<float>(cfg.tau),
                  static_cast<float>(1.0 - cfg.tau));
  }

  double anchor_weight() const {
    const auto count = cfg.policy_anchor.unit == "episodes" ? counters.episodes : counters.actor_steps;
    return cfg.policy_anchor.at(count);
  }

  std::vector<float> parameters(Net n) const {
    switch (n) {
      case Net::Actor: return detail::flat_parameters(*actor);
      case Net::Critic1: return critics->member_parameters(0);
      case Net::Critic2: return critics->member_parameters(1);
      case Net::Target1: return targets->member_parameters(0);
      case Net::Target2: return targets->member_parameters(1);
    }
    throw std::invalid_argument("unknown network");
  }

  SacConfig cfg;
  Actor actor{nullptr};
  detail::TwinCritic critics{nullptr}, targets{nullptr};
  torch::Tensor log_alpha;
  detail::FlatGroup actor_g, critic_g, target_g;
  detail::FlatAdam actor_adam, critic_adam, alpha_adam;
  ReplayBuffer replay;
  std::mt19937_64 update_rng, act_rng;
  AgentCounters counters;
  detail::FusedSac fused;
  std::vector<float> obs, act, rew, next, term, eps_next, eps;  // one batch
  std::vector<float> act_obs;                                   // act()'s scaled observation
  std::vector<float> anchor;  // the anchor policy's parameters (actor layout); empty: none
  detail::ObservationScaling scaling;
  torch::Tensor alpha_grad;
};

Agent::Agent(const SacConfig& cfg) {
  cfg.validate();
  impl_ = std::make_unique<Impl>(cfg);
}
Agent::~Agent() = default;
Agent::Agent(Agent&&) noexcept = default;
Agent& Agent::operator=(Agent&&) noexcept = default;

const SacConfig& Agent::config() const { return impl_->cfg; }
ReplayBuffer& Agent::replay() { return impl_->replay; }
const ReplayBuffer& Agent::replay() const { return impl_->replay; }

void Agent::act(const float* obs, float* action, bool deterministic) {
  auto& m = *impl_;
  torch::NoGradGuard no_grad;
  std::copy(obs, obs + m.cfg.obs_dim, m.act_obs.begin());
  m.scaling.apply(m.act_obs.data(), 1);
  auto o = torch::from_blob(m.act_obs.data(), {1, m.cfg.obs_dim}, torch::kFloat32);
  auto [mu, ls] = m.actor->forward(o);
  torch::Tensor a;
  if (deterministic) a = torch::tanh(mu);
  else a = torch::tanh(mu + ls.exp() * gaussian(m.act_rng, 1, m.cfg.act_dim));
  a = a.contiguous();
  std::copy(a.data_ptr<float>(), a.data_ptr<float>() + m.cfg.act_dim, action);
}

std::vector<float> Agent::act(const std::vector<float>& obs, bool deterministic) {
  if (static_cast<std::int64_t>(obs.size()) != impl_->cfg.obs_dim)
    throw std::invalid_argument("Agent::act: expected " + std::to_string(impl_->cfg.obs_dim) +
                                " observation numbers, got " + std::to_string(obs.size()));
  std::vector<float> a(static_cast<std::size_t>(impl_->cfg.act_dim));
  act(obs.data(), a.data(), deterministic);
  return a;
}

void Agent::add_episode(const Episode& episode) {
  impl_->replay.add_episode(episode);
  impl_->counters.env_steps += static_cast<std::int64_t>(episode.size());
  ++impl_->counters.episodes;
}

bool Agent::ready() const {
  return static_cast<std::int64_t>(impl_->replay.size()) >= impl_->cfg.initial_replay_size;
}

UpdateStats Agent::update(std::int64_t n, UpdateMode mode) {
  if (n < 0) throw std::invalid_argument("Agent::update: n must be >= 0");
  auto& m = *impl_;
  UpdateStats s;
  if (ready()) {
    const bool actor = mode == UpdateMode::Full &&
                       static_cast<std::int64_t>(m.replay.size()) > m.cfg.warmup_transitions;
    for (std::int64_t i = 0; i < n; ++i) {
      for (std::int64_t k = 1; k < m.cfg.critic_steps_per_update; ++k) m.step(false, s);
      m.step(actor, s);
    }
  }
  if (s.critic_steps > 0) {
    s.critic_loss /= static_cast<double>(s.critic_steps);
    s.mean_q /= static_cast<double>(s.critic_steps);
  }
  if (s.actor_steps > 0) {
    s.actor_loss /= static_cast<double>(s.actor_steps);
    s.alpha_loss /= static_cast<double>(s.actor_steps);
    s.entropy /= static_cast<double>(s.actor_steps);
    s.anchor_distance /= static_cast<double>(s.actor_steps);
  }
  s.anchor_weight = m.anchor.empty() ? 0.0 : m.anchor_weight();
  s.alpha = alpha();
  s.target_entropy = target_entropy();
  return s;
}

double Agent::alpha() const { return std::exp(impl_->log_alpha.item<double>()); }
double Agent::target_entropy() const { return impl_->target_entropy(); }
AgentCounters Agent::counters() const { return impl_->counters; }

void Agent::save_checkpoint(const std::string& path, const std::map<std::string, std::int64_t>& extra) const {
  auto& m = *impl_;
  torch::serialize::OutputArchive ar;
  write_meta(ar, m.cfg, kCheckpointFormat);
  ar.write("critic_layer_norm", c10::IValue(m.cfg.critic_layer_norm));
  ar.write("actor_params", m.actor_g.data.clone());
  ar.write("critic_params", m.critic_g.data.clone());
  ar.write("target_params", m.target_g.data.clone());
  const std::pair<const char*, const detail::FlatAdam*> opts[] = {
      {"actor_adam", &m.actor_adam}, {"critic_adam", &m.critic_adam}, {"alpha_adam", &m.alpha_adam}};
  for (const auto& [name, opt] : opts) {
    torch::serialize::OutputArchive sub;
    sub.write("m", opt->m.clone());
    sub.write("v", opt->v.clone());
    sub.write("t", c10::IValue(opt->t));
    ar.write(name, sub);
  }
  ar.write("log_alpha", m.log_alpha.detach().clone());
  if (!m.anchor.empty())
    ar.write("anchor_params", torch::from_blob(const_cast<float*>(m.anchor.data()),
                                               {static_cast<std::int64_t>(m.anchor.size())},
                                               torch::kFloat32).clone());
  ar.write("counters", torch::tensor(std::vector<std::int64_t>{m.counters.critic_steps,
                                                               m.counters.actor_steps,
                                                               m.counters.env_steps,
                                                               m.counters.episodes},
                                     torch::kInt64));
  ar.write("update_rng", c10::IValue(rng_state(m.update_rng)));
  ar.write("act_rng", c10::IValue(rng_state(m.act_rng)));
  ar.write("replay_total_added", c10::IValue(static_cast<std::int64_t>(m.replay.total_added())));
  {
    std::vector<std::int64_t> values;
    std::string names;
    for (const auto& [k, v] : extra) {
      if (k.find('\n') != std::string::npos) throw std::invalid_argument("save_checkpoint: extra name with a newline");
      names += k + "\n";
      values.push_back(v);
    }
    ar.write("extra_names", c10::IValue(names));
    ar.write("extra_values", torch::tensor(values, torch::kInt64));
  }
  atomic_save(ar, path);
}

void Agent::load_checkpoint(const std::string& path, std::map<std::string, std::int64_t>* extra) {
  auto& m = *impl_;
  torch::serialize::InputArchive ar;
  load_archive(ar, path);
  const Meta meta = read_meta(ar, path);
  if (meta.format != kCheckpointFormat)
    throw std::runtime_error(path + ": not a SAC checkpoint (format '" + meta.format + "')");
  if (meta.obs_dim != m.cfg.obs_dim || meta.act_dim != m.cfg.act_dim ||
      meta.hidden != m.cfg.hidden || meta.activation != m.cfg.activation ||
      meta.observation_low != m.cfg.observation_low || meta.observation_high != m.cfg.observation_high ||
      meta.critic_layer_norm != m.cfg.critic_layer_norm)
    throw std::runtime_error(path + ": checkpoint was written for other dimensions, hidden "
                                    "layers, activation, observation scaling or critic form "
                                    "(critic_layer_norm) than this agent's config");
  try {
    torch::NoGradGuard no_grad;
    auto read_into = [&](const char* key, torch::Tensor& dst) {
      torch::Tensor t;
      ar.read(key, t);
      if (t.sizes() != dst.sizes())
        throw std::runtime_error(path + ": '" + key + "' has the wrong size");
      dst.copy_(t);
    };
    read_into("actor_params", m.actor_g.data);
    read_into("critic_params", m.critic_g.data);
    read_into("target_params", m.target_g.data);
    const std::pair<const char*, detail::FlatAdam*> opts[] = {
        {"actor_adam", &m.actor_adam}, {"critic_adam", &m.critic_adam}, {"alpha_adam", &m.alpha_adam}};
    for (const auto& [name, opt] : opts) {
      torch::serialize::InputArchive sub;
      ar.read(name, sub);
      torch::Tensor mt, vt;
      sub.read("m", mt);
      sub.read("v", vt);
      if (mt.sizes() != opt->m.sizes() || vt.sizes() != opt->v.sizes())
        throw std::runtime_error(path + ": optimiser state '" + name + "' has the wrong size");
      opt->m.copy_(mt);
      opt->v.copy_(vt);
      c10::IValue t;
      sub.read("t", t);
      opt->t = t.toInt();
    }
    torch::Tensor la;
    ar.read("log_alpha", la);
    m.log_alpha.copy_(la);
    torch::Tensor anchor;
    if (ar.try_read("anchor_params", anchor)) {
      if (anchor.numel() != m.actor_g.data.numel())
        throw std::runtime_error(path + ": 'anchor_params' has the wrong size");
      anchor = anchor.contiguous();
      m.anchor.assign(anchor.data_ptr<float>(), anchor.data_ptr<float>() + anchor.numel());
    } else {
      m.anchor.clear();
    }
    torch::Tensor c;
    ar.read("counters", c);
    m.counters.critic_steps = c[0].item<std::int64_t>();
    m.counters.actor_steps = c[1].item<std::int64_t>();
    m.counters.env_steps = c[2].item<std::int64_t>();
    m.counters.episodes = c[3].item<std::int64_t>();
    c10::IValue v;
    ar.read("update_rng", v);
    set_rng_state(m.update_rng, v.toStringRef());
    ar.read("act_rng", v);
    set_rng_state(m.act_rng, v.toStringRef());
    if (extra) {
      extra->clear();
      c10::IValue names;
      torch::Tensor values;
      if (ar.try_read("extra_names", names) && ar.try_read("extra_values", values)) {
        std::istringstream in(names.toStringRef());
        std::string name;
        std::int64_t i = 0;
        while (std::getline(in, name)) {
          if (i >= values.numel()) throw std::runtime_error(path + ": extra counters of the wrong size");
          (*extra)[name] = values[i++].item<std::int64_t>();
        }
      }
    }
  } catch (const c10::Error& e) {
    throw std::runtime_error(path + ": malformed checkpoint: " + e.what_without_backtrace());
  }
}

void Agent::load_policy(const std::string& path) {
  auto& m = *impl_;
  torch::serialize::InputArchive ar;
  load_archive(ar, path);
  const Meta meta = read_meta(ar, path);
  if (meta.format != kPolicyFormat)
    throw std::runtime_error(path + ": not an exported SAC policy (format '" + meta.format + "')");
  if (meta.obs_dim != m.cfg.obs_dim || meta.act_dim != m.cfg.act_dim || meta.hidden != m.cfg.hidden ||
      meta.activation != m.cfg.activation || meta.observation_low != m.cfg.observation_low ||
      meta.observation_high != m.cfg.observation_high || meta.log_std_min != m.cfg.log_std_min ||
      meta.log_std_max != m.cfg.log_std_max)
    throw std::runtime_error(path + ": policy was exported for other dimensions, hidden layers, activation, "
                                    "log-std bounds or observation scaling than this agent's config");
  try {
    torch::NoGradGuard no_grad;
    torch::Tensor t;
    ar.read("actor_params", t);
    if (t.sizes() != m.actor_g.data.sizes()) throw std::runtime_error(path + ": 'actor_params' has the wrong size");
    m.actor_g.data.copy_(t);
  } catch (const c10::Error& e) {
    throw std::runtime_error(path + ": malformed policy: " + e.what_without_backtrace());
  }
}

void Agent::load_networks(const std::string& path, bool optimiser_states, bool critics) {
  auto& m = *impl_;
  torch::serialize::InputArchive ar;
  load_archive(ar, path);
  const Meta meta = read_meta(ar, path);
  if (meta.format != kCheckpointFormat)
    throw std::runtime_error(path + ": not a SAC checkpoint (format '" + meta.format + "')");
  if (meta.obs_dim != m.cfg.obs_dim || meta.act_dim != m.cfg.act_dim || meta.hidden != m.cfg.hidden ||
      meta.activation != m.cfg.activation || meta.observation_low != m.cfg.observation_low ||
      meta.observation_high != m.cfg.observation_high || meta.log_std_min != m.cfg.log_std_min ||
      meta.log_std_max != m.cfg.log_std_max)
    throw std::runtime_error(path + ": checkpoint was written for other dimensions, hidden layers, activation, "
                                    "log-std bounds or observation scaling than this agent's config");
  if (critics && meta.critic_layer_norm != m.cfg.critic_layer_norm)
    throw std::runtime_error(path + ": its critics are " +
                             (meta.critic_layer_norm ? "with" : "without") +
                             " layer normalisation, this agent's (critic_layer_norm) " +
                             (m.cfg.critic_layer_norm ? "with" : "without") +
                             ": load its actor and temperature alone (the learner's "
                             "initial_agent_critics: false)");
  try {
    torch::NoGradGuard no_grad;
    // Read everything first, so that a malformed file changes nothing.
    torch::Tensor actor, critic, target, log_alpha;
    ar.read("actor_params", actor);
    ar.read("log_alpha", log_alpha);
    if (critics) {
      ar.read("critic_params", critic);
      ar.read("target_params", target);
      if (critic.sizes() != m.critic_g.data.sizes() || target.sizes() != m.target_g.data.sizes())
        throw std::runtime_error(path + ": network parameters of the wrong size");
      if (!torch::isfinite(critic).all().item<bool>() || !torch::isfinite(target).all().item<bool>())
        throw std::runtime_error(path + ": non-finite network parameters");
    }
    if (actor.sizes() != m.actor_g.data.sizes() || log_alpha.sizes() != m.log_alpha.sizes())
      throw std::runtime_error(path + ": network parameters of the wrong size");
    if (!torch::isfinite(actor).all().item<bool>() || !torch::isfinite(log_alpha).all().item<bool>())
      throw std::runtime_error(path + ": non-finite network parameters");
    struct AdamState {
      torch::Tensor m, v;
      std::int64_t t = 0;
    };
    std::vector<std::pair<detail::FlatAdam*, AdamState>> adam;
    if (optimiser_states) {
      std::vector<std::pair<const char*, detail::FlatAdam*>> opts = {
          {"actor_adam", &m.actor_adam}, {"alpha_adam", &m.alpha_adam}};
      if (critics) opts.emplace_back("critic_adam", &m.critic_adam);
      for (const auto& [name, opt] : opts) {
        torch::serialize::InputArchive sub;
        ar.read(name, sub);
        AdamState st;
        sub.read("m", st.m);
        sub.read("v", st.v);
        c10::IValue t;
        sub.read("t", t);
        st.t = t.toInt();
        if (st.m.sizes() != opt->m.sizes() || st.v.sizes() != opt->v.sizes() || st.t < 0 ||
            !torch::isfinite(st.m).all().item<bool>() || !torch::isfinite(st.v).all().item<bool>())
          throw std::runtime_error(path + ": optimiser state '" + name + "' of the wrong size or not finite");
        adam.emplace_back(opt, std::move(st));
      }
    }
    for (auto& [opt, st] : adam) {
      opt->m.copy_(st.m);
      opt->v.copy_(st.v);
      opt->t = st.t;
    }
    m.actor_g.data.copy_(actor);
    if (critics) {
      m.critic_g.data.copy_(critic);
      m.target_g.data.copy_(target);
    }
    m.log_alpha.copy_(log_alpha);
  } catch (const c10::Error& e) {
    throw std::runtime_error(path + ": malformed checkpoint: " + e.what_without_backtrace());
  }
}

void Agent::export_policy(const std::string& path) const {
  torch::serialize::OutputArchive ar;
  write_meta(ar, impl_->cfg, kPolicyFormat);
  ar.write("actor_params", impl_->actor_g.data.clone());
  atomic_save(ar, path);
}

double Agent::q_value(const float* obs, const float* action) const {
  auto& m = *impl_;
  torch::NoGradGuard no_grad;
  std::vector<float> o(obs, obs + m.cfg.obs_dim), a(action, action + m.cfg.act_dim);
  m.scaling.apply(o.data(), 1);
  auto q = m.critics->forward(torch::from_blob(o.data(), {1, m.cfg.obs_dim}, torch::kFloat32),
                              torch::from_blob(a.data(), {1, m.cfg.act_dim}, torch::kFloat32));
  return std::get<0>(q.min(0)).item<double>();
}

void Agent::set_anchor_policy() {
  auto& m = *impl_;
  const float* p = m.actor_g.data.data_ptr<float>();
  m.anchor.assign(p, p + m.actor_g.data.numel());
}

bool Agent::has_anchor_policy() const { return !impl_->anchor.empty(); }

double Agent::anchor_weight() const { return impl_->anchor.empty() ? 0.0 : impl_->anchor_weight(); }

std::vector<float> Agent::parameters(Net net) const {
  return impl_->parameters(net);
}

}  // namespace airhockey::sac
