// action_path_bench: the cost of one safety::ActionPath::map_action (filter, ATACOM on the 21
// constraints, step 4, clamp) per rule, and of one joint state into the command-timing estimator, at random poses around home with uniformly random actions
// and the driver reference model fed with the commands (Google Benchmark; median over
// repetitions: taskset -c 1 build/bin/action_path_bench --benchmark_repetitions=5
// --benchmark_report_aggregates_only=true).
#include <benchmark/benchmark.h>

#include <algorithm>
#include <random>
#include <string>
#include <vector>

#include "airhockey_constraints/airhockey_constraints.hpp"
#include "safety/action_path.hpp"
#include "safety/command_timing.hpp"
#include "safety/safety_controller.hpp"

namespace {
using namespace airhockey::safety;

void BM_MapAction(benchmark::State& state) {
  const SafetyConfig cfg = default_config();
  const SafetyController home(cfg);
  ActionPathConfig pc;
  pc.filter_ratio = cfg.action_filter_ratio;
  for (int i = 0; i < kNumJoints; ++i) {
    const auto u = static_cast<std::size_t>(i);
    const double limit = cfg.nominal.constraints.atacom.velocity_limit[u];
    pc.velocity_limit[u] = limit;
    pc.reference_step[u] = cfg.nominal.acceleration_per_velocity * limit * cfg.control_period_s;
    pc.reference_velocity_limit[u] = cfg.nominal.reference_velocity_scale * limit;
  }
  pc.reach_rule = state.range(0) == 0 ? ReachRule::braking_distance : ReachRule::drift_cap;
  ActionPath path(airhockey::airhockey_constraints::make_controller(cfg.nominal.constraints), pc);
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  // 256 precomputed (q, a) pairs, cycled.
  std::vector<Eigen::VectorXd> qs;
  std::vector<airhockey::observation::ActionVector> as;
  for (int k = 0; k < 256; ++k) {
    Eigen::VectorXd q(7);
    airhockey::observation::ActionVector a{};
    for (int i = 0; i < 7; ++i) {
      q[i] = home.home_position()[static_cast<std::size_t>(i)] + 0.3 * u(rng);
      a[static_cast<std::size_t>(i)] = pc.velocity_limit[static_cast<std::size_t>(i)] * u(rng);
    }
    qs.push_back(q);
    as.push_back(a);
  }
  JointArray v{};
  std::size_t k = 0;
  for (auto _ : state) {
    const PathResult r = path.map_action(qs[k], as[k], v);
    path.commanded(v);
    benchmark::DoNotOptimize(r);
    benchmark::DoNotOptimize(v);
    k = (k + 1) % qs.size();
  }
  state.SetLabel(state.range(0) == 0 ? "braking_distance" : "drift_cap");
}
BENCHMARK(BM_MapAction)->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond);

// One joint state into the command-timing estimator (safety/command_timing.hpp) with the shipped
// grid, a command every 20 joint states: what the safety service spends at 1 kHz to identify the
// timing on line, and the hitting environment per physics tick.
void BM_TimingEstimatorJointState(benchmark::State& state) {
  const SafetyConfig cfg = default_config();
  CommandTimingEstimator est(cfg.timing, cfg.control_period_s);
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-0.3, 0.3);
  JointArray q{}, v{}, before{};
  std::int64_t t = 0;
  int n = 0;
  for (auto _ : state) {
    if (n % 20 == 0) {
      before = v;
      for (double& x : v) x = std::clamp(x + u(rng), -1.0, 1.0);
      est.on_command(t, before, v);
    }
    t += 1000000;
    for (std::size_t i = 0; i < q.size(); ++i) q[i] += 1e-3 * v[i];
    est.on_joint_state(t, q);
    ++n;
  }
  state.SetLabel(std::to_string(est.latency_hypotheses() * est.lag_hypotheses()) + " hypotheses");
}
BENCHMARK(BM_TimingEstimatorJointState)->Unit(benchmark::kMicrosecond);
}  // namespace

BENCHMARK_MAIN();
