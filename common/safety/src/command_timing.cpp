#include "safety/command_timing.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace airhockey::safety {

void read_config(config::Node& n, CommandTimingConfig& c) {
  n.optional("identify", c.identify)
      .optional("latency_s", c.latency_s, config::Range{0.0, 0.1})
      .optional("tracking_lag_s", c.tracking_lag_s, config::Range{0.0, 0.05})
      .optional("max_latency_s", c.max_latency_s, config::Range{0.0, 0.1})
      .optional("max_tracking_lag_s", c.max_tracking_lag_s, config::Range{0.0, 0.05})
      .optional("latency_step_s", c.latency_step_s, config::Range{1e-4, 0.01})
      .optional("lag_step_s", c.lag_step_s, config::Range{1e-4, 0.02})
      .optional("memory_s", c.memory_s, config::Range{0.1, 3600.0})
      .optional("window_samples", c.window_samples, config::Range{1.0, 100.0})
      .optional("identify_offset_s", c.identify_offset_s, config::Range{1e-4, 0.05})
      .optional("identify_contrast", c.identify_contrast, config::Range{1.0, 1e6})
      .optional("min_samples", c.min_samples, config::Range{1.0, 1e7});
}

void validate(const CommandTimingConfig& c, double control_period_s) {
  if (!(c.latency_s >= 0.0) || !(c.tracking_lag_s >= 0.0))
    throw std::invalid_argument("safety: command_timing.latency_s and tracking_lag_s must be >= 0");
  if (!(c.latency_s <= c.max_latency_s))
    throw std::invalid_argument("safety: command_timing.latency_s must not exceed max_latency_s");
  if (!(c.tracking_lag_s <= c.max_tracking_lag_s))
    throw std::invalid_argument("safety: command_timing.tracking_lag_s must not exceed max_tracking_lag_s");
  // The action path predicts over at most three periods of command history.
  if (!(c.max_latency_s + c.max_tracking_lag_s <= 3.0 * control_period_s))
    throw std::invalid_argument("safety: command_timing.max_latency_s + max_tracking_lag_s must be <= 3 control periods");
  if (!(c.latency_step_s > 0.0) || !(c.lag_step_s > 0.0) || !(c.memory_s > 0.0) || c.window_samples < 1 ||
      c.min_samples < 1 || !(c.identify_contrast >= 1.0) || !(c.identify_offset_s > 0.0))
    throw std::invalid_argument("safety: command_timing: steps, memory_s, window_samples, min_samples must be positive");
}

CommandTimingEstimator::CommandTimingEstimator(const CommandTimingConfig& config, double control_period_s)
    : config_(config), period_s_(control_period_s) {
  validate(config_, control_period_s);
  period_ns_ = static_cast<std::int64_t>(std::llround(control_period_s * 1e9));
  // The grid reaches beyond the bounds (up to the three periods the action path can predict over),
  // so that a robot beyond them is recognised as such rather than fitted at the edge.
  const double latency_span = std::max(config_.max_latency_s, 3.0 * control_period_s - config_.max_tracking_lag_s);
  n_latency_ = static_cast<int>(std::floor(latency_span / config_.latency_step_s + 1e-9)) + 1;
  n_lag_ = static_cast<int>(std::floor(config_.max_tracking_lag_s / config_.lag_step_s + 1e-9)) + 2;
  const auto hyps = static_cast<std::size_t>(n_latency_ * n_lag_);
  lagged_.assign(hyps * kNumJoints, 0.0);
  position_.assign(hyps * kNumJoints, 0.0);
  ring_.assign(hyps * kNumJoints * static_cast<std::size_t>(2 * config_.window_samples + 1), 0.0);
  measured_ring_.assign(static_cast<std::size_t>(2 * config_.window_samples + 1), JointArray{});
  cost_.assign(hyps * kNumJoints, 0.0);
  total_.assign(hyps, 0.0);
  reference_.assign(static_cast<std::size_t>(n_latency_), JointArray{});
  lag_alpha_.assign(static_cast<std::size_t>(n_lag_), 1.0);
  reset();
}

void CommandTimingEstimator::reset() {
  sent_count_ = 0;
  sent_head_ = 0;
  std::fill(lagged_.begin(), lagged_.end(), 0.0);
  std::fill(position_.begin(), position_.end(), 0.0);
  std::fill(ring_.begin(), ring_.end(), 0.0);
  std::fill(cost_.begin(), cost_.end(), 0.0);
  ring_head_ = 0;
  ring_fill_ = 0;
  have_state_ = false;
  informative_ = 0;
  weight_ = 0.0;
  last_stamp_ns_ = 0;
}

void CommandTimingEstimator::new_stream() {
  sent_count_ = 0;
  sent_head_ = 0;
  ring_head_ = 0;
  ring_fill_ = 0;
  have_state_ = false;
  last_stamp_ns_ = 0;
}

void CommandTimingEstimator::on_command(std::int64_t stamp_ns, const JointArray& v_start, const JointArray& v_end) {
  for (int i = 0; i < kNumJoints; ++i) {
    const auto u = static_cast<std::size_t>(i);
    if (!std::isfinite(v_start[u]) || !std::isfinite(v_end[u])) return;
  }
  // Commands come in stamp order; one stamped before the newest replaces nothing.
  if (sent_count_ > 0 && stamp_ns < sent_[static_cast<std::size_t>((sent_head_ + kSent - 1) % kSent)].stamp_ns) return;
  sent_[static_cast<std::size_t>(sent_head_)] = Sent{stamp_ns, v_start, v_end};
  sent_head_ = (sent_head_ + 1) % kSent;
  sent_count_ = std::min(sent_count_ + 1, kSent);
}

void CommandTimingEstimator::reference_at(std::int64_t t_ns, int i, JointArray& v) const {
  const auto latency_ns = static_cast<std::int64_t>(std::llround(i * config_.latency_step_s * 1e9));
  // The newest command that has started by t under this latency.
  for (int back = 1; back <= sent_count_; ++back) {
    const Sent& s = sent_[static_cast<std::size_t>((sent_head_ + kSent - back) % kSent)];
    const std::int64_t start = s.stamp_ns + latency_ns;
    if (start > t_ns) continue;
    const double f = std::min(1.0, static_cast<double>(t_ns - start) / static_cast<double>(period_ns_));
    for (std::size_t j = 0; j < static_cast<std::size_t>(kNumJoints); ++j)
      v[j] = s.v_start[j] + f * (s.v_end[j] - s.v_start[j]);
    return;
  }
  // Before the oldest command we know of: where it started from.
  if (sent_count_ > 0) {
    v = sent_[static_cast<std::size_t>((sent_head_ + kSent - sent_count_) % kSent)].v_start;
  } else {
    v.fill(0.0);
  }
}

void CommandTimingEstimator::on_joint_state(std::int64_t stamp_ns, const JointArray& q) {
  for (double x : q)
    if (!std::isfinite(x)) return;
  if (have_state_ && stamp_ns <= last_stamp_ns_) return;
  const double dt = have_state_ ? static_cast<double>(stamp_ns - last_stamp_ns_) * 1e-9 : 0.0;
  // A gap of more than a period: the model's integrals are no longer comparable; start the window over.
  const bool gap = have_state_ && dt > period_s_;
  last_stamp_ns_ = stamp_ns;
  for (int i = 0; i < n_latency_; ++i) reference_at(stamp_ns, i, reference_[static_cast<std::size_t>(i)]);
  for (int k = 0; k < n_lag_; ++k) {
    const double tau = k * config_.lag_step_s;
    lag_alpha_[static_cast<std::size_t>(k)] = tau <= 0.0 || !have_state_ ? 1.0 : 1.0 - std::exp(-dt / tau);
  }
  if (!have_state_ || gap) {
    // Start every hypothesis at its reference (the lag settled), positions at 0.
    for (int i = 0; i < n_latency_; ++i)
      for (int k = 0; k < n_lag_; ++k)
        for (int j = 0; j < kNumJoints; ++j) {
          const auto h = static_cast<std::size_t>(((i * n_lag_ + k) * kNumJoints) + j);
          lagged_[h] = reference_[static_cast<std::size_t>(i)][static_cast<std::size_t>(j)];
          position_[h] = 0.0;
        }
    ring_fill_ = 0;
    ring_head_ = 0;
    have_state_ = true;
  } else {
    for (int i = 0; i < n_latency_; ++i) {
      const JointArray& r = reference_[static_cast<std::size_t>(i)];
      for (int k = 0; k < n_lag_; ++k) {
        const double a = lag_alpha_[static_cast<std::size_t>(k)];
        double* x = &lagged_[static_cast<std::size_t>((i * n_lag_ + k) * kNumJoints)];
        double* p = &position_[static_cast<std::size_t>((i * n_lag_ + k) * kNumJoints)];
        for (int j = 0; j < kNumJoints; ++j) {
          const double before = x[j];
          x[j] += a * (r[static_cast<std::size_t>(j)] - x[j]);
          p[j] += 0.5 * dt * (before + x[j]);
        }
      }
    }
  }
  // Into the rings.
  const std::size_t stride = static_cast<std::size_t>(n_latency_ * n_lag_ * kNumJoints);
  std::copy(position_.begin(), position_.end(), ring_.begin() + static_cast<std::ptrdiff_t>(ring_head_) *
                                                                    static_cast<std::ptrdiff_t>(stride));
  measured_ring_[static_cast<std::size_t>(ring_head_)] = q;
  const int slots = 2 * config_.window_samples + 1;
  const int newest = ring_head_;
  ring_head_ = (ring_head_ + 1) % slots;
  ring_fill_ = std::min(ring_fill_ + 1, slots);
  if (ring_fill_ < slots) return;
  const int oldest = ring_head_;  // written 2 window_samples joint states ago
  const int middle = (newest + slots - config_.window_samples) % slots;

  // The second difference over the window, q(n) - 2 q(n - W) + q(n - 2W): the change of the
  // window's motion, the acceleration the timing shapes. A tracking error that drifts slowly (the
  // plant's velocity a few per cent off its reference for tens of ms) cancels out of it.
  const double* pn = &ring_[static_cast<std::size_t>(newest) * stride];
  const double* pm = &ring_[static_cast<std::size_t>(middle) * stride];
  const double* po = &ring_[static_cast<std::size_t>(oldest) * stride];
  JointArray d2{};
  {
    const JointArray& mn = measured_ring_[static_cast<std::size_t>(newest)];
    const JointArray& mm = measured_ring_[static_cast<std::size_t>(middle)];
    const JointArray& mo = measured_ring_[static_cast<std::size_t>(oldest)];
    for (std::size_t j = 0; j < static_cast<std::size_t>(kNumJoints); ++j) d2[j] = mn[j] - 2.0 * mm[j] + mo[j];
  }
  // A jump no motion within the limits explains (the arm set somewhere else, a resynchronised
  // encoder): 0.01 rad over two 10 ms windows is 100 rad/s^2, four times any joint's limit. It
  // would pull the fit towards whichever hypothesis happens to lie nearer; it says nothing about
  // the timing.
  constexpr double kJump = 0.01;  // rad
  for (double x : d2)
    if (std::abs(x) > kJump * static_cast<double>(config_.window_samples * config_.window_samples) / 100.0) return;
  const std::size_t hyps = static_cast<std::size_t>(n_latency_ * n_lag_);
  auto predicted = [&](std::size_t h, std::size_t j) {
    const std::size_t x = h * kNumJoints + j;
    return pn[x] - 2.0 * pm[x] + po[x];
  };
  // Informative only when the hypotheses disagree by more than the position noise could explain:
  // the spread of their predictions, on the joint where it is largest.
  double spread = 0.0;
  for (std::size_t j = 0; j < static_cast<std::size_t>(kNumJoints); ++j) {
    double lo = std::numeric_limits<double>::infinity(), hi = -lo;
    for (std::size_t h = 0; h < hyps; ++h) {
      const double d = predicted(h, j);
      lo = std::min(lo, d);
      hi = std::max(hi, d);
    }
    spread = std::max(spread, hi - lo);
  }
  constexpr double kInformativeSpread = 1e-4;  // rad: five times the lab's joint position noise
  if (spread < kInformativeSpread) return;
  ++informative_;
  const double keep = std::exp(-dt / config_.memory_s);
  weight_ = keep * weight_ + 1.0;
  for (std::size_t h = 0; h < hyps; ++h)
    for (std::size_t j = 0; j < static_cast<std::size_t>(kNumJoints); ++j) {
      const double e = predicted(h, j) - d2[j];
      double& c = cost_[h * kNumJoints + j];
      c = keep * c + e * e;
    }
}

double CommandTimingEstimator::total(int i, int k) const { return total_[static_cast<std::size_t>(i * n_lag_ + k)]; }

TimingEstimate CommandTimingEstimator::estimate() const {
  TimingEstimate out;
  out.latency_s = config_.latency_s;
  out.tracking_lag_s = config_.tracking_lag_s;
  out.informative_samples = informative_;
  if (informative_ == 0) return out;
  // Each joint's errors in units of its own best fit: a joint that tracks its reference poorly (the
  // wrist's light, softly held seventh joint) weighs less than one that follows it closely.
  const std::size_t hyps = static_cast<std::size_t>(n_latency_ * n_lag_);
  std::fill(total_.begin(), total_.end(), 0.0);
  for (std::size_t j = 0; j < static_cast<std::size_t>(kNumJoints); ++j) {
    double floor = std::numeric_limits<double>::infinity();
    for (std::size_t h = 0; h < hyps; ++h) floor = std::min(floor, cost_[h * kNumJoints + j]);
    if (!(floor > 0.0)) floor = std::numeric_limits<double>::min();
    for (std::size_t h = 0; h < hyps; ++h) total_[h] += cost_[h * kNumJoints + j] / floor;
  }
  for (double& t : total_) t /= kNumJoints;
  int bi = 0, bk = 0;
  double best = std::numeric_limits<double>::infinity();
  for (int i = 0; i < n_latency_; ++i)
    for (int k = 0; k < n_lag_; ++k)
      if (total(i, k) < best) {
        best = total(i, k);
        bi = i;
        bk = k;
      }
  // A lag and a latency trade off against each other on a ramp. The start state is predicted over
  // the latency, so a lag is taken only where it fits clearly better: the smallest lag whose best
  // latency fits within 2 % of the best fit.
  for (int k = 0; k < bk; ++k) {
    int ki = 0;
    double kb = std::numeric_limits<double>::infinity();
    for (int i = 0; i < n_latency_; ++i)
      if (total(i, k) < kb) {
        kb = total(i, k);
        ki = i;
      }
    if (kb <= 1.02 * best) {
      bi = ki;
      bk = k;
      best = kb;
      break;
    }
  }
  // Refine the latency between grid points (a parabola through the best and its neighbours).
  double latency = bi * config_.latency_step_s;
  if (bi > 0 && bi + 1 < n_latency_) {
    const double a = total(bi - 1, bk), b = best, c = total(bi + 1, bk);
    const double denom = a - 2.0 * b + c;
    if (denom > 0.0) latency += config_.latency_step_s * std::clamp(0.5 * (a - c) / denom, -0.5, 0.5);
  }
  out.latency_s = latency;
  out.tracking_lag_s = bk * config_.lag_step_s;
  double raw = 0.0;
  for (std::size_t j = 0; j < static_cast<std::size_t>(kNumJoints); ++j)
    raw += cost_[static_cast<std::size_t>(bi * n_lag_ + bk) * kNumJoints + j];
  out.rms_error = weight_ > 0.0 ? std::sqrt(raw / weight_ / kNumJoints) : 0.0;
  // The contrast: the best fit among the hypotheses whose total delay (latency + lag) is at least
  // identify_offset_s away from the best one's, over the best fit. A lag and a latency trade off
  // against each other on a ramp; their sum is what the fit pins down best.
  const double delay = bi * config_.latency_step_s + bk * config_.lag_step_s;
  double other = std::numeric_limits<double>::infinity();
  for (int i = 0; i < n_latency_; ++i)
    for (int k = 0; k < n_lag_; ++k)
      if (std::abs(i * config_.latency_step_s + k * config_.lag_step_s - delay) >= config_.identify_offset_s - 1e-12)
        other = std::min(other, total(i, k));
  out.contrast = best > 0.0 ? other / best : (other > 0.0 ? std::numeric_limits<double>::infinity() : 1.0);
  out.identified = informative_ >= static_cast<std::uint64_t>(config_.min_samples) && out.contrast >= config_.identify_contrast;
  return out;
}

}  // namespace airhockey::safety
