#include <cmath>
#include "sac/config.hpp"

#include <algorithm>
#include <stdexcept>

namespace airhockey::sac {

double ScheduleConfig::at(std::int64_t count) const {
  if (type == "constant") return start;
  if (count <= 0) return start;
  if (count >= steps) return end;
  const double f = static_cast<double>(count) / static_cast<double>(steps);
  return start + (end - start) * f;
}

void SacConfig::validate() const {
  auto fail = [](const std::string& what) { throw std::invalid_argument("SacConfig: " + what); };
  if (obs_dim < 1 || act_dim < 1) fail("obs_dim and act_dim must be >= 1");
  if (hidden.empty()) fail("hidden must list at least one layer");
  for (auto h : hidden)
    if (h < 1) fail("hidden layer widths must be >= 1");
  if (activation != "selu" && activation != "relu") fail("activation must be selu or relu");
  if (critic_loss != "mse" && critic_loss != "huber") fail("critic_loss must be mse or huber");
  if (!(log_std_min < log_std_max)) fail("log_std_min must be < log_std_max");
  if (!(gamma >= 0.0 && gamma <= 1.0)) fail("gamma must be in [0, 1]");
  if (!(tau > 0.0 && tau <= 1.0)) fail("tau must be in (0, 1]");
  if (!(actor_lr > 0 && critic_lr > 0 && alpha_lr >= 0)) fail("learning rates must be > 0");
  if (!(initial_alpha > 0)) fail("initial_alpha must be > 0");
  if (!(huber_delta > 0)) fail("huber_delta must be > 0");
  if (batch_size < 1) fail("batch_size must be >= 1");
  if (replay_capacity < batch_size) fail("replay_capacity must be >= batch_size");
  if (initial_replay_size < batch_size) fail("initial_replay_size must be >= batch_size");
  if (initial_replay_size > replay_capacity) fail("initial_replay_size must be <= replay_capacity");
  if (warmup_transitions < 0) fail("warmup_transitions must be >= 0");
  if (target_entropy.type != "constant" && target_entropy.type != "linear")
    fail("target_entropy.type must be constant or linear");
  if (target_entropy.unit != "updates" && target_entropy.unit != "episodes")
    fail("target_entropy.unit must be updates or episodes");
  if (target_entropy.steps < 1) fail("target_entropy.steps must be >= 1");
  if (critic_steps_per_update < 1) fail("critic_steps_per_update must be >= 1");
  if (n_step < 1) fail("n_step must be >= 1");
  if (policy_anchor.type != "constant" && policy_anchor.type != "linear")
    fail("policy_anchor.type must be constant or linear");
  if (policy_anchor.unit != "updates" && policy_anchor.unit != "episodes")
    fail("policy_anchor.unit must be updates or episodes");
  if (policy_anchor.steps < 1) fail("policy_anchor.steps must be >= 1");
  if (policy_anchor_action != "sampled" && policy_anchor_action != "mean")
    fail("policy_anchor_action must be sampled or mean");
  if (!(policy_anchor.start >= 0 && policy_anchor.end >= 0 && std::isfinite(policy_anchor.start) &&
        std::isfinite(policy_anchor.end)))
    fail("policy_anchor.start and end must be finite and >= 0");
  if (num_threads < 1) fail("num_threads must be >= 1");
  if (blas_threads < 0) fail("blas_threads must be >= 0");
  if (observation_low.size() != observation_high.size() ||
      (!observation_low.empty() && static_cast<std::int64_t>(observation_low.size()) != obs_dim))
    fail("observation_low and observation_high must both be empty or have obs_dim entries");
  for (std::size_t i = 0; i < observation_low.size(); ++i)
    if (!(observation_high[i] > observation_low[i]) || !std::isfinite(observation_low[i]) ||
        !std::isfinite(observation_high[i]))
      fail("observation bound " + std::to_string(i) + ": high must be finite and above low");
}

void read_config(config::Node& n, ScheduleConfig& c) {
  n.optional("type", c.type, config::OneOf{{"constant", "linear"}});
  n.optional("start", c.start);
  n.optional("end", c.end);
  n.optional("steps", c.steps, config::Range{1, 1e15});
  n.optional("unit", c.unit, config::OneOf{{"updates", "episodes"}});
}

void read_config(config::Node& n, SacConfig& c) {
  n.optional("obs_dim", c.obs_dim, config::Range{1, 1e6});
  n.optional("act_dim", c.act_dim, config::Range{1, 1e6});
  n.optional("hidden", c.hidden, config::Range{1, 1e6});
  n.optional("activation", c.activation, config::OneOf{{"selu", "relu"}});
  n.optional("log_std_min", c.log_std_min, config::Range{-100, 100});
  n.optional("log_std_max", c.log_std_max, config::Range{-100, 100});
  n.optional("gamma", c.gamma, config::Range{0, 1});
  n.optional("tau", c.tau, config::Range{1e-9, 1});
  n.optional("actor_lr", c.actor_lr, config::Range{1e-12, 1});
  n.optional("critic_lr", c.critic_lr, config::Range{1e-12, 1});
  n.optional("alpha_lr", c.alpha_lr, config::Range{0, 1});
  n.optional("initial_alpha", c.initial_alpha, config::Range{1e-12, 1e6});
  n.optional("batch_size", c.batch_size, config::Range{1, 65536});
  n.optional("critic_loss", c.critic_loss, config::OneOf{{"mse", "huber"}});
  n.optional("huber_delta", c.huber_delta, config::Range{1e-12, 1e12});
  n.optional("target_entropy", c.target_entropy);
  n.optional("critic_steps_per_update", c.critic_steps_per_update, config::Range{1, 1000});
  n.optional("n_step", c.n_step, config::Range{1, 1000});
  n.optional("policy_anchor", c.policy_anchor);
  n.optional("policy_anchor_action", c.policy_anchor_action);
  n.optional("critic_layer_norm", c.critic_layer_norm);
  n.optional("initial_replay_size", c.initial_replay_size, config::Range{1, 1e12});
  n.optional("warmup_transitions", c.warmup_transitions, config::Range{0, 1e12});
  n.optional("replay_capacity", c.replay_capacity, config::Range{1, 1e12});
  n.optional("seed", c.seed);
  n.optional("num_threads", c.num_threads, config::Range{1, 1024});
  n.optional("blas_threads", c.blas_threads, config::Range{0, 1024});
  try {
    c.validate();
  } catch (const std::invalid_argument& e) {
    n.fail("", e.what());
  }
}

}  // namespace airhockey::sac
