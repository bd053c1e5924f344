#pragma once
// When a command runs, and how it is found out on line.
//
// The timing model. A command computed at the joint state of stamp t (its stamp) starts to shape
// the driver's reference at t + L, the command latency: from there the reference velocity ramps
// linearly, over one control period T, from where it was to the command's end velocity (the
// driver's cubic segment with q1 = q0 + (v0 + v1) T / 2 has a linear velocity). The plant follows
// the reference with a first-order lag of time constant tau, the tracking lag. L covers every
// delay on the way: the transport, the wait for the driver's next segment (a whole period when
// the driver takes commands only at its segment boundaries and the command cannot make the one
// it was computed for), and whatever the joint state's stamp is behind the plant. Examples: the
// lock-step simulator without delays, L = 0; its real-world profile (a 4 ms command delay, a
// driver that waits for the next segment), L = T; a real-time loop, L = T (the command is
// computed from the state of T_k, which exists only after T_k).
//
// CommandTimingEstimator identifies L and tau from the joint states against the commands sent. It
// keeps a grid of hypotheses (L, tau); for each it runs the model above (the reference from the
// commands, through the lag, integrated into a position) and compares, at every joint state, the
// predicted change of position over the last `window_samples` joint states with the measured
// one. The squared errors add up with a forgetting factor; only samples where the hypotheses
// disagree (the reference accelerates) count, so that a robot at rest keeps what it learned. The
// best hypothesis, refined between grid points by a parabola, is the estimate; it counts as
// identified once a hypothesis `identify_offset_s` away in latency fits at least
// `identify_contrast` times worse.
//
// Positions, not velocities: the measured joint velocity is filtered by the robot's interface,
// which would read as extra lag; the positions are not.
// Units: seconds (config), int64 nanoseconds (stamps, the plant's clock), rad, rad/s.
// Real-time path (on_command, on_joint_state): no exceptions, no allocation. Not thread-safe.

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "config/config.hpp"
#include "safety/safety_config.hpp"

namespace airhockey::safety {

struct TimingEstimate {
  bool identified = false;
  double latency_s = 0.0;       ///< best latency (refined) [s]
  double tracking_lag_s = 0.0;  ///< best lag (grid) [s]
  /// The fit identify_offset_s away in latency over the best fit (>= 1; higher is clearer).
  double contrast = 1.0;
  /// RMS error of the best hypothesis's position change over the window [rad].
  double rms_error = 0.0;
  std::uint64_t informative_samples = 0;
};

class CommandTimingEstimator {
 public:
  /// Throws std::invalid_argument (validate()).
  CommandTimingEstimator(const CommandTimingConfig& config, double control_period_s);

  /// Forgets everything (a new robot, a restarted driver).
  void reset();
  /// The stamps start over (a simulator reset to time 0): forgets the commands and the joint
  /// states in flight, keeps the fit.
  void new_stream();
  /// A command was sent: computed at the joint state of stamp_ns, it ramps the reference from
  /// v_start (the driver's reference velocity before it) to v_end.
  void on_command(std::int64_t stamp_ns, const JointArray& v_start, const JointArray& v_end);
  /// A measured joint state (positions [rad]); stamps must increase (others are ignored).
  void on_joint_state(std::int64_t stamp_ns, const JointArray& q);
  /// The current estimate (computed on demand: O(hypotheses)).
  TimingEstimate estimate() const;

  /// The fit of hypothesis (latency index i, lag index k) as of the last estimate(): the mean over
  /// joints of its squared errors over the joint's best hypothesis's (1: the best fit on every
  /// joint); latency i x latency_step_s, lag k x lag_step_s.
  double fit(int i, int k) const { return total(i, k); }
  const CommandTimingConfig& config() const { return config_; }
  int latency_hypotheses() const { return n_latency_; }
  int lag_hypotheses() const { return n_lag_; }

 private:
  struct Sent {
    std::int64_t stamp_ns;
    JointArray v_start, v_end;
  };
  /// The reference velocity at time t_ns under latency hypothesis i.
  void reference_at(std::int64_t t_ns, int i, JointArray& v) const;
  /// The normalised fit of hypothesis (i, k) as estimate() last computed it.
  double total(int i, int k) const;

  CommandTimingConfig config_;
  double period_s_;
  std::int64_t period_ns_;
  int n_latency_ = 0, n_lag_ = 0;
  static constexpr int kSent = 16;
  std::array<Sent, kSent> sent_{};
  int sent_count_ = 0, sent_head_ = 0;  // ring: sent_[sent_head_ - 1] is the newest
  // Per hypothesis (i latency, k lag) and joint: the lagged velocity and its integral.
  std::vector<double> lagged_, position_;
  // Ring of the last window_samples + 1 predicted positions per hypothesis and joint, and measured.
  std::vector<double> ring_;
  std::vector<JointArray> measured_ring_;
  int ring_head_ = 0, ring_fill_ = 0;
  std::vector<double> cost_;            // per hypothesis and joint
  mutable std::vector<double> total_;  // per hypothesis: the joints' costs over their best
  std::vector<JointArray> reference_;  // per latency hypothesis, at the newest joint state
  std::vector<double> lag_alpha_;
  std::int64_t last_stamp_ns_ = 0;
  bool have_state_ = false;
  std::uint64_t informative_ = 0;
  double weight_ = 0.0;  // the forgetting-weighted count of informative samples
};

}  // namespace airhockey::safety
