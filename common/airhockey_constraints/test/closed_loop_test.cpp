// Closed loop on the exact velocity model of the 7-DOF arm with the 21 constraints: uniformly
// random actions from random safe starts, integrated at 1 kHz, each action held for 20 ms. The
// largest constraint value seen over every episode must stay below a small tolerance.
#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <cstdio>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "airhockey_constraints/airhockey_constraints.hpp"

namespace airhockey::airhockey_constraints {
namespace {

using Eigen::VectorXd;

// Random safe start: IK to a random mallet target inside the allowed box from a perturbed seed;
// kept when every constraint holds with a 1 mm / 1 mrad margin.
kinematics::JointVector random_safe_start(std::mt19937& rng, const atacom::ConstraintSet& set) {
  static const kinematics::IiwaKinematics kin;
  std::uniform_real_distribution<double> ux(0.65, 1.25), uy(-0.4, 0.4), uz(0.15, 0.179), un(-0.3, 0.3);
  kinematics::JointVector seed0;
  seed0 << 0.0, 0.7, 0.0, -1.3, 0.0, 0.9, 0.0;
  for (;;) {
    kinematics::JointVector seed = seed0, q;
    for (int i = 0; i < 7; ++i) seed[i] += un(rng);
    if (!kin.solve_mallet_ik({ux(rng), uy(rng), uz(rng)}, seed, q, 1e-6, 100)) continue;
    if (set.values(q).maxCoeff() < -1e-3) return q;
  }
}

struct LoopStats {
  double max_k = -1e9;
  int worst_row = -1;
  long steps = 0;
  long non_ok = 0;
  double seconds = 0;
};

// atacom_rate_hz: 1000 recomputes the safe velocity at every integration step from the held
// action; 50 computes it once per action and holds the safe velocity too.
LoopStats run_loop(AirHockeyConstraintConfig cfg, int episodes, int actions_per_episode, int atacom_every,
                   bool with_drift, unsigned seed) {
  std::shared_ptr<atacom::ControlAffineSystem> system;
  if (with_drift) {
    // A known, bounded joint drift f(q) = 0.3 sin(q + phase) rad/s (think: a conveyor-like
    // disturbance the model knows): the drift compensation and its clipping matter.
    system = std::make_shared<atacom::FunctionSystem>(
        7, 7,
        [](const Eigen::Ref<const VectorXd>& q, Eigen::Ref<VectorXd> f) {
          for (int i = 0; i < 7; ++i) f[i] = 0.3 * std::sin(q[i] + 0.7 * i);
        },
        [](const Eigen::Ref<const VectorXd>&, Eigen::Ref<Eigen::MatrixXd> g) { g.setIdentity(); });
  } else {
    system = std::make_shared<atacom::VelocityControlledSystem>(7);
  }
  const atacom::ConstraintSet set = make_constraint_set(cfg);
  atacom::AtacomController ctl(system, set, cfg.atacom);
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u01(-1.0, 1.0);
  VectorXd q(7), a(7), us(7), f(7), kv(21), none(0);
  Eigen::MatrixXd jq(21, 7), jz(21, 0);
  LoopStats st;
  const auto t0 = std::chrono::steady_clock::now();
  for (int ep = 0; ep < episodes; ++ep) {
    q = random_safe_start(rng, set);
    for (int act = 0; act < actions_per_episode; ++act) {
      for (int i = 0; i < 7; ++i) a[i] = u01(rng) * cfg.atacom.velocity_limit[static_cast<std::size_t>(i)];
      for (int sub = 0; sub < 20; ++sub) {
        if (sub % atacom_every == 0) {
          const auto r = ctl.step(q, a, us);
          if (r.status != atacom::StepStatus::ok) ++st.non_ok;
          ++st.steps;
        }
        // Exact model: q' = f(q) + u, explicit Euler at 1 kHz.
        system->drift(q, f);
        q += 1e-3 * (f + us);
        set.evaluate(q, none, kv, jq, jz);
        int row;
        const double m = kv.maxCoeff(&row);
        if (m > st.max_k) {
          st.max_k = m;
          st.worst_row = row;
        }
      }
    }
  }
  st.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return st;
}

void report(const char* name, const LoopStats& s, int episodes) {
  std::printf("%-44s episodes %d, ATACOM steps %ld, largest k %.3e (%s), non-ok steps %ld, %.1f s\n", name,
              episodes, s.steps, s.max_k, row_name(s.worst_row).c_str(), s.non_ok, s.seconds);
}

AirHockeyConstraintConfig repo_config() {
  const char* src = std::getenv("AIRHOCKEY_SOURCE_DIR");
  return load(std::string(src ? src : ".") + "/configs/atacom/airhockey_constraints.yaml");
}

// AIRHOCKEY_CLOSED_LOOP_EPISODES overrides the count for quick local runs; the run then says that
// it proves less than the stated 2000 episodes (printed, and a test property in the XML report).
constexpr int kStatedEpisodes = 2000;
const int kEpisodes = [] {
  const char* e = std::getenv("AIRHOCKEY_CLOSED_LOOP_EPISODES");
  const int n = e ? std::max(1, std::atoi(e)) : kStatedEpisodes;
  if (n != kStatedEpisodes)
    std::printf("NOTE: AIRHOCKEY_CLOSED_LOOP_EPISODES=%d: this run checks %d episodes per loop, not the stated %d\n", n,
                n, kStatedEpisodes);
  return n;
}();

void note_episodes() {
  ::testing::Test::RecordProperty("episodes", kEpisodes);
  if (kEpisodes != kStatedEpisodes)
    std::printf("NOTE: %d episodes, not the stated %d (AIRHOCKEY_CLOSED_LOOP_EPISODES)\n", kEpisodes, kStatedEpisodes);
}
constexpr int kActions = 25;  // 0.5 s episodes

TEST(ClosedLoop, RandomActionsAt1kHzStaySafe) {
  note_episodes();
  const LoopStats s = run_loop(repo_config(), kEpisodes, kActions, 1, false, 1);
  report("exact velocity model, ATACOM at 1 kHz", s, kEpisodes);
  EXPECT_LT(s.max_k, 1e-6);
  EXPECT_EQ(s.non_ok, 0) << "ATACOM steps that did not return ok";
}

TEST(ClosedLoop, RandomActionsWithDriftClippingOnAndOff) {
  note_episodes();
  std::vector<double> largest;
  for (bool clip : {true, false}) {
    AirHockeyConstraintConfig c = repo_config();
    c.atacom.drift_clipping = clip;
    const LoopStats s = run_loop(c, kEpisodes, kActions, 1, true, 2);
    report(clip ? "known drift, clipping on, 1 kHz" : "known drift, clipping off, 1 kHz", s, kEpisodes);
    EXPECT_LT(s.max_k, 1e-6);
    EXPECT_EQ(s.non_ok, 0) << "ATACOM steps that did not return ok";
    largest.push_back(s.max_k);
  }
  // With a drift, the switch is live: the two loops took different paths.
  EXPECT_NE(largest[0], largest[1]) << "clipping on and off gave the same largest value";
}

TEST(ClosedLoop, RandomActionsAt50HzWithHeldSafeVelocity) {
  // The safe velocity computed once per 20 ms action and held: the discretisation error of the
  // nonlinear Cartesian rows is the only source of violation. There is no drift here, so drift
  // clipping has nothing to clip: on and off must give the same loop to the bit (which is all the
  // pair shows; RandomActionsWithDriftClippingOnAndOff is where clipping matters).
  note_episodes();
  std::vector<LoopStats> runs;
  for (bool clip : {true, false}) {
    AirHockeyConstraintConfig c = repo_config();
    c.atacom.drift_clipping = clip;
    const LoopStats s = run_loop(c, kEpisodes, kActions, 20, false, 3);
    report(clip ? "exact velocity model, 50 Hz, clipping on" : "exact velocity model, 50 Hz, clipping off", s,
           kEpisodes);
    // Bounded, not zero: the held 20 ms velocity misses the curvature of the Cartesian rows.
    EXPECT_LT(s.max_k, 5e-3);
    EXPECT_EQ(s.non_ok, 0) << "ATACOM steps that did not return ok";
    runs.push_back(s);
  }
  EXPECT_EQ(runs[0].max_k, runs[1].max_k) << "without drift, clipping changed the loop";
  EXPECT_EQ(runs[0].worst_row, runs[1].worst_row);
  EXPECT_EQ(runs[0].steps, runs[1].steps);
}

}  // namespace
}  // namespace airhockey::airhockey_constraints
