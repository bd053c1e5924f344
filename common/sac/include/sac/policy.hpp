#pragma once
// Inference-only policy loaded from Agent::export_policy: deterministic action tanh(mu(s)).
// This is what the learner service runs at 50 Hz. Not thread-safe (one caller at a time).

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace airhockey::sac {

class Policy {
 public:
  /// Loads an exported policy; throws std::runtime_error on a missing or malformed file.
  static Policy load(const std::string& path);
  ~Policy();
  Policy(Policy&&) noexcept;
  Policy& operator=(Policy&&) noexcept;

  std::int64_t obs_dim() const;
  std::int64_t act_dim() const;
  /// obs: obs_dim numbers; action: act_dim numbers in [-1, 1].
  void act(const float* obs, float* action) const;
  std::vector<float> act(const std::vector<float>& obs) const;

 private:
  struct Impl;
  explicit Policy(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace airhockey::sac
