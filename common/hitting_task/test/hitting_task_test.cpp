// The hitting environment: observation layout, reward terms on scripted situations, the
// referee's terminations, starts, and that ATACOM keeps the 21 constraints under random actions.
#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <random>

#include <Eigen/Dense>

#include "airhockey_constraints/airhockey_constraints.hpp"
#include "config/config.hpp"
#include "hitting_task/hitting_env.hpp"
#include "hitting_task/scripted_striker.hpp"
#include "iiwa_kinematics/iiwa_kinematics.hpp"
#include "safety/safety_config.hpp"

namespace ht = airhockey::hitting_task;
namespace physics = airhockey::physics;
namespace kin = airhockey::kinematics;

namespace {

ht::HittingTaskConfig repo_config() {
  return ht::load_task_config(ht::default_config_dir() + "/task.yaml");
}

Eigen::Vector3d fk_table(const physics::JointArray& q) {
  kin::JointVector v;
  for (int i = 0; i < 7; ++i) v[i] = q[static_cast<std::size_t>(i)];
  return kin::robot_to_table(kin::IiwaKinematics().mallet_position(v));
}

}  // namespace

TEST(HittingEnv, ObservationMatchesTheSimulationAfterResetAndSteps) {
  ht::HittingEnv env(repo_config());
  const ht::Observation o0 = env.reset(-0.45, 0.2);
  const physics::JointArray home = env.simulation().home_pose();
  EXPECT_DOUBLE_EQ(o0[0], -0.45);
  EXPECT_DOUBLE_EQ(o0[1], 0.2);
  EXPECT_DOUBLE_EQ(o0[2], 0.0);
  for (std::size_t i = 3; i < 6; ++i) EXPECT_DOUBLE_EQ(o0[i], 0.0);
  for (std::size_t i = 0; i < 7; ++i) {
    EXPECT_NEAR(o0[6 + i], home[i], 1e-12);
    EXPECT_NEAR(o0[13 + i], 0.0, 1e-12);
    EXPECT_DOUBLE_EQ(o0[26 + i], 0.0);
  }
  const Eigen::Vector3d m0 = fk_table(home);
  EXPECT_NEAR(m0[0], -0.86, 1e-3);  // the home mallet position
  EXPECT_NEAR(o0[20], -0.45 - m0[0], 1e-12);
  EXPECT_NEAR(o0[21], 0.2 - m0[1], 1e-12);
  EXPECT_NEAR(o0[22], ht::kPuckPointZ - m0[2], 1e-12);

  // A few steps with a fixed action: the previous action is the filtered one, the joint blocks
  // are the measured state, the relative blocks follow FK and J qd.
  ht::Action a{0.3, -0.2, 0.1, 0.25, -0.1, 0.2, 0.05};
  ht::Action expected{};
  for (int s = 0; s < 5; ++s) {
    const ht::StepResult r = env.step(a);
    for (std::size_t i = 0; i < 7; ++i)
      expected[i] = 0.3 * a[i] * env.action_gain()[i] + 0.7 * expected[i];
    const physics::JointStateSample& js = env.simulation().joint_state();
    const physics::PuckState p = env.simulation().physics().puck_state();
    kin::JointVector q, qd;
    for (int i = 0; i < 7; ++i) {
      q[i] = js.q[static_cast<std::size_t>(i)];
      qd[i] = js.qd[static_cast<std::size_t>(i)];
    }
    const Eigen::Vector3d m = fk_table(js.q);
    const Eigen::Vector3d mv = kin::IiwaKinematics().mallet_jacobian(q) * qd;
    EXPECT_DOUBLE_EQ(r.observation[0], p.x);
    EXPECT_DOUBLE_EQ(r.observation[4], p.vy);
    for (std::size_t i = 0; i < 7; ++i) {
      EXPECT_DOUBLE_EQ(r.observation[6 + i], js.q[i]);
      EXPECT_DOUBLE_EQ(r.observation[13 + i], js.qd[i]);
      EXPECT_NEAR(r.observation[26 + i], expected[i], 1e-12);
      EXPECT_DOUBLE_EQ(env.filtered_action()[i], r.observation[26 + i]);
    }
    for (int i = 0; i < 3; ++i) {
      EXPECT_NEAR(r.observation[20 + static_cast<std::size_t>(i)],
                  (i == 0 ? p.x : i == 1 ? p.y : ht::kPuckPointZ) - m[i], 1e-12);
      EXPECT_NEAR(r.observation[23 + static_cast<std::size_t>(i)],
                  (i == 0 ? p.vx : i == 1 ? p.vy : 0.0) - mv[i], 1e-12);
    }
  }
  // The robot moved.
  EXPECT_GT(std::abs(env.observation()[6] - home[0]), 1e-3);
}

// puck_observation camera: the puck the agent sees is the estimator's filter on noisy frames at the
// camera's rate and latency, predicted to the published joint state's stamp. Over 200 random
// starts with the puck sent at 1-2.5 m/s in random directions: at rest within 2 mm and 0.05 m/s of
// the truth; in flight a median below 5 mm and a 99th percentile below 10 cm (after a rim impact the
// filter's model of the profile's rim is off for a few frames until the track restarts: over DDS
// in a real-world campaign's traces the estimate was 1.3 mm off in flight at the median and 47 mm
// at the 99th percentile); the same seed gives the same observations, and "exact" observes the
// simulator's puck.
TEST(HittingEnv, CameraObservationIsTheFilterOnTheFrames) {
  ht::HittingTaskConfig c = repo_config();
  c.profile = "real_world";
  c.puck_observation.mode = "camera";
  ht::HittingEnv env(c), twin(c);
  c.puck_observation.mode = "exact";
  ht::HittingEnv exact(c);
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> speed(1.0, 2.5), angle(-3.14159, 3.14159);
  namespace ob = airhockey::observation::obs;
  double rest_err = 0, rest_v = 0, flight_err = 0;
  std::vector<double> flight;
  for (int e = 0; e < 200; ++e) {
    const auto s = env.sample_start(rng);
    const ht::Observation o = env.reset(s[0], s[1]);
    const ht::Observation o2 = twin.reset(s[0], s[1]);
    exact.reset(s[0], s[1]);
    ASSERT_EQ(o, o2) << "the same seed, the same observation";
    rest_err = std::max(rest_err, std::hypot(o[ob::kPuckPose] - s[0], o[ob::kPuckPose + 1] - s[1]));
    rest_v = std::max(rest_v, std::hypot(o[ob::kPuckVelocity], o[ob::kPuckVelocity + 1]));
    const double a = angle(rng), v = speed(rng);
    for (ht::HittingEnv* x : {&env, &twin, &exact})
      x->simulation().set_puck_state(physics::PuckState{s[0], s[1], 0.0, v * std::cos(a), v * std::sin(a), 0.0});
    for (int k = 0; k < 15 && !env.done(); ++k) {
      const ht::StepResult r = env.step(ht::Action{});
      const ht::StepResult r2 = twin.step(ht::Action{});
      exact.step(ht::Action{});
      ASSERT_EQ(r.observation, r2.observation);
      const physics::PuckState p = env.simulation().physics().puck_state();
      const double err = std::hypot(r.observation[ob::kPuckPose] - p.x, r.observation[ob::kPuckPose + 1] - p.y);
      flight.push_back(err);
      flight_err = std::max(flight_err, err);
      const physics::PuckState q = exact.simulation().physics().puck_state();
      EXPECT_EQ(exact.observation()[ob::kPuckPose], q.x);
      if (exact.done()) break;
    }
  }
  std::sort(flight.begin(), flight.end());
  std::printf("camera observation: at rest within %.2f mm and %.3f m/s; in flight median %.2f mm, p99 %.2f mm, "
              "largest %.1f mm\n",
              rest_err * 1e3, rest_v, flight[flight.size() / 2] * 1e3, flight[flight.size() * 99 / 100] * 1e3,
              flight_err * 1e3);
  EXPECT_LT(rest_err, 0.002);
  EXPECT_LT(rest_v, 0.05);
  EXPECT_LT(flight[flight.size() / 2], 0.005);
  EXPECT_GT(flight[flight.size() / 2], 1e-5) << "not the exact puck";
  EXPECT_LT(flight[flight.size() * 99 / 100], 0.10);
}

// The profile's camera_calibration_error_m moves every puck the camera observation gives, the
// way a calibration off by that much moves the DDS pipeline's (docs/simulator.md): over random
// resting starts the observed puck is the true one plus the error; "exact" stays the truth.
TEST(HittingEnv, ACalibrationErrorMovesWhatTheCameraSees) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / ("calibration_error_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const fs::path sim = physics::default_config_dir();
  for (const char* f : {"driver.yaml", "camera.yaml", "pa10.yaml", "nominal.yaml", "real_world.yaml"})
    fs::copy_file(sim / f, dir / f, fs::copy_options::overwrite_existing);
  {
    std::ofstream p(dir / "off.yaml");
    std::ifstream in(sim / "real_world.yaml");
    std::string line;
    while (std::getline(in, line)) {
      if (line.rfind("name:", 0) == 0) line = "name: off";
      p << line << "\n";
      if (line.rfind("sensors:", 0) == 0) p << "  camera_calibration_error_m: [0.02, -0.012]\n";
    }
  }
  ht::HittingTaskConfig c = repo_config();
  c.sim_config_dir = dir.string();
  c.profile = "off";
  c.puck_observation.mode = "camera";
  ht::HittingEnv env(c);
  c.puck_observation.mode = "exact";
  ht::HittingEnv exact(c);
  EXPECT_DOUBLE_EQ(env.simulation().config().profile.sensors.camera_calibration_error_m[0], 0.02);
  namespace ob = airhockey::observation::obs;
  std::mt19937_64 rng(8);
  double worst = 0;
  for (int e = 0; e < 50; ++e) {
    const auto s = env.sample_start(rng);
    env.reset(s[0], s[1]);
    exact.reset(s[0], s[1]);
    ht::Observation o{};
    for (int k = 0; k < 3; ++k) o = env.step(ht::Action{}).observation;  // frames of the resting puck
    const physics::PuckState p = env.simulation().physics().puck_state();
    worst = std::max(worst, std::hypot(o[ob::kPuckPose] - (p.x + 0.02), o[ob::kPuckPose + 1] - (p.y - 0.012)));
    EXPECT_EQ(exact.observation()[ob::kPuckPose], exact.simulation().physics().puck_state().x);
  }
  std::printf("calibration error (20, -12) mm: the observed resting puck within %.2f mm of truth + error\n",
              worst * 1e3);
  EXPECT_LT(worst, 0.002);
  fs::remove_all(dir);
}

TEST(HittingReward, TermsFollowAppendixA) {
  ht::RewardConfig rc;
  rc.gamma = 0.99;
  ht::HittingReward r(rc);
  r.reset(0.5);
  // Closer than ever: 10 * (0.5 - 0.4).
  auto t = r.step(-0.4, 0.0, 0.0, -0.8, 0.0, false);
  EXPECT_NEAR(t.approach, 1.0, 1e-12);
  EXPECT_EQ(t.velocity, 0.0);
  EXPECT_EQ(t.goal, 0.0);
  // Moving away again: nothing; d_pe stays 0.4.
  t = r.step(-0.35, 0.0, 0.0, -0.8, 0.0, false);
  EXPECT_EQ(t.approach, 0.0);
  EXPECT_NEAR(r.min_distance(), 0.4, 1e-12);
  // Closer than 0.4: only the improvement counts; planar distance (3-4-5).
  t = r.step(-0.8 + 0.18, 0.24, 0.0, -0.8, 0.0, false);
  EXPECT_NEAR(t.approach, 10.0 * (0.4 - 0.3), 1e-12);
  // Puck velocity counts only on the far half.
  t = r.step(-0.1, 0.0, 2.0, -0.8, 0.0, false);
  EXPECT_EQ(t.velocity, 0.0);
  t = r.step(0.2, 0.0, 2.0, -0.8, 0.0, false);
  EXPECT_NEAR(t.velocity, 3.0, 1e-12);
  t = r.step(0.3, 0.0, -1.0, -0.8, 0.0, false);
  EXPECT_NEAR(t.velocity, -1.5, 1e-12);
  // Final reward: (1.5 - |p - goal|) / (1 - gamma).
  t = r.step(0.974, 0.0, 1.0, -0.8, 0.0, true);
  EXPECT_NEAR(t.goal, 1.5 / 0.01, 1e-9);
  t = r.step(0.0, 0.3, 0.0, -0.8, 0.0, true);
  EXPECT_NEAR(t.goal, (1.5 - std::hypot(0.974, 0.3)) / 0.01, 1e-9);
  EXPECT_NEAR(t.total(), t.approach + t.velocity + t.goal, 1e-12);
}

TEST(HittingEnv, PuckIntoTheGoalIsASuccessWithTheGoalReward) {
  ht::HittingEnv env(repo_config());
  env.reset(-0.5, 0.0);
  env.simulation().set_puck_state(physics::PuckState{0.95, 0.02, 0.0, 2.0, 0.0, 0.0});
  ht::StepResult r = env.step(ht::Action{});
  ASSERT_TRUE(r.done);
  EXPECT_TRUE(r.terminal);
  EXPECT_EQ(r.termination, ht::Termination::kSuccess);
  EXPECT_TRUE(env.episode_stats().success);
  const physics::PuckState p = env.simulation().physics().puck_state();
  EXPECT_GT(p.x, 0.974);
  EXPECT_NEAR(r.terms.goal, (1.5 - std::hypot(p.x - 0.974, p.y)) / (1.0 - 0.99), 1e-9);
  EXPECT_NEAR(r.terms.velocity, 1.5 * p.vx, 1e-12);
  EXPECT_GT(r.reward, 140.0);
  std::printf("goal: puck at (%.3f, %.3f), r_pv %.3f, r_pg %.3f\n", p.x, p.y, r.terms.velocity, r.terms.goal);
  EXPECT_THROW(env.step(ht::Action{}), std::logic_error);
}

TEST(HittingEnv, TerminationCases) {
  // Returned from the far side.
  {
    ht::HittingEnv env(repo_config());
    env.reset(-0.5, 0.0);
    env.simulation().set_puck_state(physics::PuckState{0.5, 0.1, 0.0, -1.0, 0.0, 0.0});
    const ht::StepResult r = env.step(ht::Action{});
    EXPECT_EQ(r.termination, ht::Termination::kPuckReturned);
    EXPECT_TRUE(r.terminal);
    EXPECT_NEAR(r.terms.velocity, 1.5 * env.simulation().physics().puck_state().vx, 1e-12);
    EXPECT_LT(r.terms.velocity, 0.0);
  }
  // Far half but still moving away: not over.
  {
    ht::HittingEnv env(repo_config());
    env.reset(-0.5, 0.0);
    env.simulation().set_puck_state(physics::PuckState{0.2, 0.3, 0.0, 0.5, 0.0, 0.0});
    const ht::StepResult r = env.step(ht::Action{});
    EXPECT_FALSE(r.done);
    EXPECT_EQ(r.terms.goal, 0.0);
  }
  // Own goal.
  {
    ht::HittingEnv env(repo_config());
    env.reset(-0.5, 0.0);
    env.simulation().set_puck_state(physics::PuckState{-0.9, 0.0, 0.0, -2.0, 0.0, 0.0});
    const ht::StepResult r = env.step(ht::Action{});
    EXPECT_EQ(r.termination, ht::Termination::kOwnGoal);
    EXPECT_TRUE(r.terminal);
  }
  // Off the table (beyond the side rim).
  {
    ht::HittingEnv env(repo_config());
    env.reset(-0.5, 0.0);
    env.simulation().set_puck_state(physics::PuckState{-0.3, 0.6, 0.0, 0.0, 0.0, 0.0});
    const ht::StepResult r = env.step(ht::Action{});
    EXPECT_EQ(r.termination, ht::Termination::kOffTable);
    EXPECT_TRUE(r.terminal);
  }
  // Horizon: a short one, puck at rest; not absorbing, so no r_pg at all (the episode is cut,
  // the critic bootstraps through the last step).
  {
    ht::HittingTaskConfig c = repo_config();
    c.horizon = 7;
    ht::HittingEnv env(c);
    env.reset(-0.4, -0.1);
    for (int s = 1; s <= 7; ++s) {
      const ht::StepResult r = env.step(ht::Action{});
      EXPECT_EQ(r.done, s == 7);
      EXPECT_FALSE(r.terminal);
      EXPECT_EQ(r.terms.goal, 0.0) << s;
      if (s == 7) {
        EXPECT_EQ(r.termination, ht::Termination::kHorizon);
      }
    }
    EXPECT_EQ(env.episode_stats().steps, 7);
    EXPECT_EQ(env.episode_stats().termination, ht::Termination::kHorizon);
    EXPECT_FALSE(env.episode_stats().success);
  }
  // classify() alone: a hit puck at rest on the robot's half ends the episode (absorbing); an
  // untouched one does not.
  {
    physics::RefereeEvents hit;
    hit.mallet_hits = 1;
    EXPECT_EQ(ht::classify(hit, physics::PuckState{-0.3, 0.1, 0, 0.02, -0.03, 0}), ht::Termination::kPuckStopped);
    EXPECT_EQ(ht::classify(hit, physics::PuckState{-0.3, 0.1, 0, 0.2, 0.0, 0}), ht::Termination::kNone);
    EXPECT_EQ(ht::classify(physics::RefereeEvents{}, physics::PuckState{-0.3, 0.1, 0, 0.0, 0.0, 0}),
              ht::Termination::kNone);
  }
  // classify() alone: the latched outcome wins over the returned rule.
  physics::RefereeEvents ev;
  EXPECT_EQ(ht::classify(ev, physics::PuckState{0.1, 0, 0, -0.1, 0, 0}), ht::Termination::kPuckReturned);
  EXPECT_EQ(ht::classify(ev, physics::PuckState{-0.1, 0, 0, -0.1, 0, 0}), ht::Termination::kNone);
  ev.outcome = physics::Outcome::kGoalAway;
  EXPECT_EQ(ht::classify(ev, physics::PuckState{1.0, 0, 0, -0.1, 0, 0}), ht::Termination::kSuccess);
}

TEST(HittingEnv, MalletApproachingThePuckEarnsTheApproachReward) {
  ht::HittingEnv env(repo_config());
  env.reset(-0.45, 0.1);
  const kin::IiwaKinematics k;
  double approach_sum = 0.0;
  int positive = 0;
  double d0 = -1;
  for (int s = 0; s < 150 && !env.done() && env.episode_stats().mallet_hits == 0; ++s) {
    // Scripted: mallet velocity towards the puck through the planar Jacobian's pseudo-inverse.
    const physics::JointStateSample& js = env.simulation().joint_state();
    kin::JointVector q;
    for (int i = 0; i < 7; ++i) q[i] = js.q[static_cast<std::size_t>(i)];
    const ht::Observation& o = env.observation();
    if (d0 < 0) d0 = std::hypot(o[20], o[21]);
    Eigen::Vector2d dir(o[20], o[21]);
    dir = 0.6 * dir.normalized();
    const Eigen::Matrix<double, 2, 7> j = k.mallet_jacobian(q).topRows(2);
    const Eigen::Matrix<double, 7, 1> qd = j.transpose() * (j * j.transpose()).ldlt().solve(dir);
    ht::Action a{};
    for (std::size_t i = 0; i < 7; ++i)
      a[i] = std::clamp(qd[static_cast<Eigen::Index>(i)] / env.action_gain()[i], -1.0, 1.0);
    const ht::StepResult r = env.step(a);
    EXPECT_GE(r.terms.approach, 0.0);
    approach_sum += r.terms.approach;
    positive += r.terms.approach > 0 ? 1 : 0;
  }
  const ht::Observation& o = env.observation();
  const double d_end = std::hypot(o[20], o[21]);
  std::printf("approach: distance %.3f -> %.3f m, sum r_pe %.3f over %d rewarded steps, mallet hits %d\n", d0,
              d_end, approach_sum, positive, env.episode_stats().mallet_hits);
  EXPECT_GT(positive, 10);
  EXPECT_GT(approach_sum, 10.0 * 0.2);  // closed at least 20 cm
  EXPECT_NEAR(approach_sum, env.episode_stats().reward_sums.approach, 1e-9);
  EXPECT_GE(env.episode_stats().mallet_hits, 1);  // it reached the puck
}

TEST(HittingEnv, StartsAreUniformInTheRegionAndReproducible) {
  ht::HittingEnv env(repo_config());
  double sx = 0, sy = 0;
  const int n = 4000;
  for (int e = 0; e < n; ++e) {
    const auto s = env.training_start(static_cast<std::uint64_t>(e));
    ASSERT_GE(s[0], -0.7);
    ASSERT_LE(s[0], -0.2);
    ASSERT_LE(std::abs(s[1]), 0.39105);
    sx += s[0];
    sy += s[1];
  }
  EXPECT_NEAR(sx / n, -0.45, 4 * 0.5 / std::sqrt(12.0 * n));
  EXPECT_NEAR(sy / n, 0.0, 4 * 0.78 / std::sqrt(12.0 * n));
  EXPECT_EQ(env.training_start(17), env.training_start(17));
  EXPECT_NE(env.training_start(17), env.training_start(18));
  ht::HittingTaskConfig c = repo_config();
  c.seed = 5;
  ht::HittingEnv other(c);
  EXPECT_NE(env.training_start(17), other.training_start(17));
  EXPECT_THROW(env.reset(1.2, 0.0), std::invalid_argument);
}

TEST(HittingEnv, AtacomKeepsThe21ConstraintsUnderRandomActions) {
  // Random agent actions (uniform in [-1, 1]^7, and bang-bang +-1) from random starts, through the
  // filter, ATACOM, the driver and the physics; every tick's true joint state is measured.
  ht::HittingTaskConfig c = repo_config();
  c.horizon = 150;
  ht::HittingEnv env(c);
  std::mt19937_64 rng(42);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::bernoulli_distribution coin(0.5);
  double worst = -1e9;
  int worst_row = -1;
  std::int64_t ticks = 0, violation_ticks = 0;
  int not_ok = 0, saturated = 0, steps = 0;
  const int episodes = 80;
  for (int e = 0; e < episodes; ++e) {
    const auto s = env.sample_start(rng);
    env.reset(s[0], s[1]);
    const bool bang = e % 2 == 1;
    while (!env.done()) {
      ht::Action a{};
      for (auto& x : a) x = bang ? (coin(rng) ? 1.0 : -1.0) : u(rng);
      env.step(a);
      ++steps;
    }
    const ht::EpisodeStats& st = env.episode_stats();
    if (st.max_constraint > worst) {
      worst = st.max_constraint;
      worst_row = st.max_constraint_row;
    }
    ticks += 20 * st.steps;
    violation_ticks += st.violation_ticks;
    not_ok += st.atacom_not_ok;
    saturated += st.atacom_saturated;
  }
  std::printf("random actions: %d episodes, %d steps, %lld ticks; largest constraint value %.3e (%s); "
              "ticks above 1e-4: %lld; ATACOM not ok %d, saturated %d\n",
              episodes, steps, static_cast<long long>(ticks), worst,
              airhockey::airhockey_constraints::row_name(worst_row).c_str(),
              static_cast<long long>(violation_ticks), not_ok, saturated);
  EXPECT_EQ(not_ok, 0);
  // The bound the same action path is held to in safety_sim_loop_test (random episodes through
  // physics::Simulation): the project's 1 mm. Printed 2026-12-24, with the residual margin:
  // +9.7e-5 (mallet_z_max), 0 ticks above 1e-4 (+8.6e-4 and 16 471 ticks before it).
  EXPECT_LT(worst, 1e-3);
}

// Pre-training must run the action path the safety service runs: the task names the safety file,
// and every action-path setting comes from it. A copy of the safety file with changed settings
// is followed by the task that names it.
TEST(TaskConfig, TheActionPathSettingsComeFromTheSafetyFile) {
  const ht::HittingTaskConfig c = repo_config();
  const airhockey::safety::SafetyConfig service = airhockey::safety::default_config();
  EXPECT_EQ(std::filesystem::weakly_canonical(c.safety_config),
            std::filesystem::weakly_canonical(airhockey::safety::default_config_path()));
  EXPECT_EQ(c.safety.action_filter_ratio, service.action_filter_ratio);
  EXPECT_EQ(c.safety.nominal.braking_distance_fraction, service.nominal.braking_distance_fraction);
  EXPECT_EQ(c.safety.timing.latency_s, service.timing.latency_s);

  const std::string dir = ::testing::TempDir() + "/task_safety_file";
  std::filesystem::create_directories(dir);
  {
    std::ifstream in(airhockey::safety::default_config_path());
    std::ofstream out(dir + "/safety.yaml");
    std::string line;
    while (std::getline(in, line)) {
      if (line.rfind("  constraints_file:", 0) == 0)
        line = "  constraints_file: " + airhockey::safety::default_constraints_path();
      if (line.rfind("  braking_distance_fraction:", 0) == 0) line = "  braking_distance_fraction: 0.25";
      if (line.rfind("  latency_s:", 0) == 0) line = "  latency_s: 0.007";
      if (line.rfind("action_filter_ratio:", 0) == 0) line = "action_filter_ratio: 0.5";
      out << line << "\n";
    }
  }
  std::ofstream(dir + "/task.yaml") << "profile: nominal\nsim_config_dir: " << ht::default_config_dir()
                                    << "/../sim\nsafety_config: safety.yaml\nhorizon: 20\n";
  const ht::HittingTaskConfig changed = ht::load_task_config(dir + "/task.yaml");
  EXPECT_EQ(changed.safety.nominal.braking_distance_fraction, 0.25);
  EXPECT_EQ(changed.safety.timing.latency_s, 0.007);
  EXPECT_EQ(changed.safety.action_filter_ratio, 0.5);
  // The environment's path predicts with the file's assumed latency until it identified one.
  ht::HittingEnv env(changed);
  EXPECT_EQ(env.command_latency_s(), 0.007);
  // A task with the retired duplicate keys is refused, naming the key.
  std::ofstream(dir + "/old.yaml") << "profile: nominal\nsim_config_dir: " << ht::default_config_dir()
                                   << "/../sim\nreach_rule: braking_distance\n";
  try {
    ht::load_task_config(dir + "/old.yaml");
    ADD_FAILURE() << "a task with reach_rule loaded";
  } catch (const airhockey::config::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("reach_rule"), std::string::npos) << e.what();
  }
}

TEST(TaskConfig, RepositoryFileLoadsAndErrorsNameTheKey) {
  const ht::HittingTaskConfig c = repo_config();
  EXPECT_EQ(c.horizon, 150);
  EXPECT_DOUBLE_EQ(c.safety.action_filter_ratio, 0.3);
  EXPECT_DOUBLE_EQ(c.start.y_max, 0.39105);
  EXPECT_EQ(c.profile, "nominal");
  try {
    airhockey::config::load_config_string<ht::HittingTaskConfig>("reward: {gama: 0.9}\n", "bad.yaml");
    FAIL() << "unknown key accepted";
  } catch (const airhockey::config::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("reward.gama"), std::string::npos) << e.what();
  }
  EXPECT_THROW(airhockey::config::load_config_string<ht::HittingTaskConfig>("horizon: 0\n", "bad.yaml"),
               airhockey::config::ConfigError);
  EXPECT_THROW(airhockey::config::load_config_string<ht::HittingTaskConfig>("profile: nowhere\n", "bad.yaml"),
               airhockey::config::ConfigError);
}

// The scripted striker through the safety action path (braking_distance): it proves the physics
// and the speed before any learning. 100 evaluation starts of the pre-training (seed 1000).
TEST(ScriptedStriker, ScoresFromTheEvaluationStartsAtSpeedWithinTheBounds) {
  ht::HittingEnv env(repo_config());
  ht::ScriptedStriker striker;
  std::mt19937_64 rng(1000);
  int successes = 0, hits = 0;
  double worst = -1e9, speed_sum = 0.0;
  for (int e = 0; e < 100; ++e) {
    const auto start = env.sample_start(rng);
    env.reset(start[0], start[1]);
    striker.reset(env);
    while (!env.done()) env.step(striker.act(env));
    const ht::EpisodeStats& st = env.episode_stats();
    successes += st.success ? 1 : 0;
    if (st.mallet_speed_at_hit >= 0.0) {
      ++hits;
      speed_sum += st.mallet_speed_at_hit;
      EXPECT_GT(st.puck_speed_after_hit, st.mallet_speed_at_hit) << e;  // e = 0.8 off a mallet
    }
    worst = std::max(worst, st.max_constraint);
  }
  std::printf("scripted striker: success %d of 100, %d hits, mean mallet speed at the hit %.3f m/s, largest "
              "constraint %+.3e\n",
              successes, hits, hits > 0 ? speed_sum / hits : -1.0, worst);
  EXPECT_GE(successes, 80);
  EXPECT_GE(hits, 95);
  EXPECT_GT(speed_sum / std::max(hits, 1), 1.0);
  EXPECT_LT(worst, 1e-3);
}
