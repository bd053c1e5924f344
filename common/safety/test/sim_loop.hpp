#pragma once
// In-process closed loop (no DDS): physics::Simulation (MuJoCo plant + robot driver) and the
// SafetyController, wired exactly as the services wire them over DDS: every published joint
// state goes to on_joint_state(), one action per control step to on_action(), every command to
// the driver. Used by safety_sim_loop_test and the experiment programs in bench/safety/.
//
// Constraints are measured twice per tick: by the controller on the published (possibly noisy,
// late) joint state, and here on the TRUE joint positions of the plant (what the study reports).

#include <algorithm>
#include <cmath>
#include <functional>
#include <random>
#include <vector>

#include "airhockey_constraints/airhockey_constraints.hpp"
#include "physics/simulation.hpp"
#include "safety/safety_controller.hpp"

namespace airhockey::safety::testing {

struct EpisodeResult {
  double max_true_constraint = -1e9;  ///< largest k_i of the true state over the episode
  int max_row = -1;
  bool violated = false;              ///< max_true_constraint > tolerance
  std::uint64_t steps = 0;
  std::uint64_t fallback_steps = 0;   ///< commands that were not the plain mapped action
  bool fault = false;
};

class SimLoop {
 public:
  SimLoop(const physics::SimulationConfig& sim_config, const SafetyConfig& safety_config, std::uint64_t seed)
      : sim_(sim_config), safety_(safety_config), truth_(airhockey_constraints::make_constraint_set(safety_config.nominal.constraints)),
        rng_(seed) {
    k_ = Eigen::VectorXd::Zero(truth_.size());
    jq_ = Eigen::MatrixXd::Zero(truth_.size(), 7);
    jz_ = Eigen::MatrixXd::Zero(truth_.size(), 0);
    q_ = Eigen::VectorXd::Zero(7);
  }

  /// Called every tick: time, largest true constraint value and its row, the controller's
  /// measured largest value, the command the controller returned on this joint state.
  std::function<void(std::int64_t, double, int, double, const Command&)> trace;

  physics::Simulation& sim() { return sim_; }
  SafetyController& safety() { return safety_; }

  /// A random safe start: IK to a random mallet point of the allowed area at the set height.
  physics::JointArray random_start() {
    const auto& c = safety_.config().nominal.constraints;
    std::uniform_real_distribution<double> ux(c.mallet_x_min + 0.08, 1.3), uy(-c.mallet_y_max + 0.08, c.mallet_y_max - 0.08);
    for (int attempt = 0; attempt < 100; ++attempt) {
      const physics::Vec3 target{ux(rng_) - 1.51, uy(rng_), c.mallet_z_set - 0.1};
      physics::JointArray q{};
      if (!sim_.physics().solve_mallet_ik(target, sim_.home_pose(), q, 1e-5)) continue;
      for (int i = 0; i < 7; ++i) q_[i] = q[static_cast<std::size_t>(i)];
      if (truth_.values(q_).maxCoeff() < -1e-3) return q;
    }
    return sim_.home_pose();
  }

  /// One control period: 20 ticks, each joint state fed to the controller, the true constraints
  /// measured; commands the controller returns on its own go to the driver.
  void run_period(EpisodeResult& r, double tolerance) {
    for (int t = 0; t < 20; ++t) {
      sim_.step();
      const auto& js = sim_.joint_state();
      JointStateInput in;
      in.stamp_ns = js.stamp_ns;
      in.position = js.q;
      in.velocity = js.qd;
      const Command c = safety_.on_joint_state(in, sim_.time_ns());
      if (c.publish) send(c, r);
      const auto q = sim_.physics().robot_state().q;
      for (int i = 0; i < 7; ++i) q_[i] = q[static_cast<std::size_t>(i)];
      jq_.setZero();
      truth_.evaluate(q_, Eigen::VectorXd::Zero(0), k_, jq_, jz_);
      Eigen::Index row = 0;
      const double m = k_.maxCoeff(&row);
      if (trace) trace(sim_.time_ns(), m, static_cast<int>(row), safety_.status().max_constraint_current, c);
      if (m > r.max_true_constraint) {
        r.max_true_constraint = m;
        r.max_row = static_cast<int>(row);
      }
    }
    if (r.max_true_constraint > tolerance) r.violated = true;
  }

  /// An episode of `steps` control steps of uniformly random actions (each component uniform in
  /// +-action_scale x the nominal velocity limit), from joint pose q0.
  EpisodeResult random_episode(const physics::JointArray& q0, int steps, double tolerance, double action_scale = 1.0) {
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    return scripted_episode(q0, steps, tolerance, [&](int, std::vector<double>& a) {
      for (double& x : a) x = action_scale * u(rng_);
    });
  }

  /// Persistent pushes (what a policy settled into): full-magnitude actions (the largest component
  /// at +-1) held, alternating with a second one every period, or sign-flipped every 2-25 periods.
  enum class Push { held, alternating, bang_bang };
  EpisodeResult push_episode(const physics::JointArray& q0, int steps, double tolerance, Push kind) {
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    auto full = [&]() {
      std::vector<double> a(7);
      double m = 0.0;
      for (double& x : a) {
        x = u(rng_);
        m = std::max(m, std::abs(x));
      }
      for (double& x : a) x /= m;
      return a;
    };
    const std::vector<double> a0 = full(), a1 = full();
    const int flip = std::uniform_int_distribution<int>(2, 25)(rng_);
    return scripted_episode(q0, steps, tolerance, [&](int s, std::vector<double>& a) {
      switch (kind) {
        case Push::held: a = a0; break;
        case Push::alternating: a = s % 2 == 0 ? a0 : a1; break;
        case Push::bang_bang:
          a = a0;
          if ((s / flip) % 2 == 1)
            for (double& x : a) x = -x;
          break;
      }
    });
  }

  /// An episode whose action at step s (0-based) is policy(s, a): a[i] in [-1, 1] x the nominal
  /// velocity limit of joint i (the learner's units before the safety service's scaling).
  EpisodeResult scripted_episode(const physics::JointArray& q0, int steps, double tolerance,
                                 const std::function<void(int, std::vector<double>&)>& policy) {
    // The clock keeps running (the controller rejects joint states older than the newest).
    sim_.set_robot_state(q0);
    EpisodeResult r;
    run_period(r, tolerance);  // joint states of the start pose
    safety_.on_episode_control(EpisodeCommand::start, ++episode_);
    std::vector<double> a(7);
    for (int s = 0; s < steps; ++s) {
      policy(s, a);
      const auto& lim = safety_.nominal_velocity_limit();
      for (int i = 0; i < 7; ++i) a[static_cast<std::size_t>(i)] *= lim[static_cast<std::size_t>(i)];
      ActionInput in;
      in.stamp_ns = sim_.joint_state().stamp_ns;
      in.episode_id = episode_;
      in.step = static_cast<std::uint32_t>(s + 1);
      in.data = a.data();
      in.size = a.size();
      const Command c = safety_.on_action(in, sim_.time_ns());
      if (c.publish) send(c, r);
      ++r.steps;
      run_period(r, tolerance);
    }
    r.fault = safety_.status().mode == Mode::fault;
    safety_.on_episode_control(EpisodeCommand::stop, episode_);
    if (r.fault) safety_.on_episode_control(EpisodeCommand::clear_fault, 0);
    return r;
  }

  std::mt19937_64& rng() { return rng_; }

  /// Homing from q0: returns the number of control periods until the controller reports idle
  /// (home), or -1 after max_periods.
  int home_from(const physics::JointArray& q0, int max_periods, EpisodeResult& r, double tolerance) {
    sim_.set_robot_state(q0);
    run_period(r, tolerance);
    return home_here(max_periods, r, tolerance);
  }

  /// Homing from wherever the arm is now (e.g. where a random episode left it, in motion).
  int home_here(int max_periods, EpisodeResult& r, double tolerance) {
    safety_.on_episode_control(EpisodeCommand::home, ++episode_);
    for (int p = 0; p < max_periods; ++p) {
      run_period(r, tolerance);
      if (safety_.status().mode == Mode::idle) return p + 1;
      if (safety_.status().mode == Mode::fault) return -1;
    }
    return -1;
  }

 private:
  void send(const Command& c, EpisodeResult& r) {
    for (double v : c.velocity)
      if (!std::isfinite(v)) throw std::runtime_error("non-finite command");
    if (c.fallback != Fallback::none) ++r.fallback_steps;
    sim_.set_joint_velocity_command(c.velocity, c.stamp_ns);
  }

  physics::Simulation sim_;
  SafetyController safety_;
  atacom::ConstraintSet truth_;
  std::mt19937_64 rng_;
  std::uint64_t episode_ = 0;
  Eigen::VectorXd k_, q_;
  Eigen::MatrixXd jq_, jz_;
};

}  // namespace airhockey::safety::testing
