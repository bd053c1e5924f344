// policy_constraint_probe: how far a policy drives the arm past the 21 safety constraints under the
// safety action path, in process (hitting_task::HittingEnv: the path the airhockey-safety service
// runs, over physics::Simulation), and why.
//
//   policy_constraint_probe --policy run/policy.pt [--episodes 100] [--seed 1000]
//   policy_constraint_probe --scripted random|striker|constant:a0,a1,...,a6
//       [--task configs/hitting_task/task.yaml] [--profile P] [--constraints file] [--tolerance 1e-4]
//       [--latency-s L]   (a fixed command latency of the path instead of identifying it)
//
// For every row: the largest value on the TRUE joint state (every physics tick) and the episodes
// with a violation. For each control period whose start is within 5 mm of the worst row's bound,
// the change of that row over the period is split into
//   plan      J u T              what ATACOM's model (q' = u, held for T) expects
//   lag       J ((v0 + u)/2 - u) T   the driver's reference ramps from v0 to u over the period
//                                     (its segment covers (v0 + u) T / 2, not u T)
//   tracking  J (dq - (v0 + u) T / 2)  the plant's deviation from the reference
//   curvature k(q1) - k(q0) - J dq      second order (J evaluated at the start only)
// and the means are printed; --trace prints the periods before the worst value.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <memory>
#include <random>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <Eigen/Core>

#include "airhockey_constraints/airhockey_constraints.hpp"
#include "atacom/constraint_set.hpp"
#include "hitting_task/hitting_env.hpp"
#include "safety/command_timing.hpp"
#include "hitting_task/scripted_striker.hpp"
#include "sac/policy.hpp"

using namespace airhockey;
using hitting_task::Action;

namespace {

constexpr int kRows = airhockey_constraints::kNumConstraints;

struct Terms {
  double plan = 0, lag = 0, tracking = 0, curvature = 0, actual = 0;
  int n = 0;
  void add(const Terms& t) {
    plan += t.plan;
    lag += t.lag;
    tracking += t.tracking;
    curvature += t.curvature;
    actual += t.actual;
    ++n;
  }
};

struct PeriodRecord {
  int step = 0;
  double k0 = 0, k1 = 0;
  Terms t;
};

Eigen::VectorXd true_q(const hitting_task::HittingEnv& env) {
  const physics::RobotState r = env.simulation().physics().robot_state();
  Eigen::VectorXd q(7);
  for (int i = 0; i < 7; ++i) q[i] = r.q[static_cast<std::size_t>(i)];
  return q;
}

std::vector<double> parse_list(const std::string& s) {
  std::vector<double> v;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, ',')) v.push_back(std::stod(item));
  return v;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Largest constraint values under a policy or a scripted action, and their causes"};
  std::string task_file = std::string(AIRHOCKEY_SOURCE_DIR) + "/configs/hitting_task/task.yaml";
  std::string policy_file, scripted, constraints_file;
  int episodes = 100;
  std::uint64_t seed = 1000;
  double tolerance = 1e-4;
  bool trace = false;
  app.add_option("--task", task_file, "hitting task YAML");
  std::string profile;
  app.add_option("--profile", profile, "simulation profile (overrides the task's)");
  app.add_option("--policy", policy_file, "exported policy (policy.pt of a pre-training run)");
  app.add_option("--scripted", scripted, "random | constant:a0,...,a6 (actions in [-1, 1])");
  app.add_option("--constraints", constraints_file, "constraints + ATACOM YAML (overrides the task's)");
  app.add_option("--episodes", episodes, "episodes")->check(CLI::PositiveNumber);
  app.add_option("--seed", seed, "puck starts (and random actions) seed");
  app.add_option("--tolerance", tolerance, "a value above this counts as a violation [constraint units]");
  app.add_flag("--trace", trace, "print the periods before the worst value");
  double latency = -1.0;
  app.add_option("--latency-s", latency, "fixed command latency of the action path [s] (default: identified on line)");
  double margin_periods = -1.0, margin_scale = -1.0;
  app.add_option("--residual-margin-periods", margin_periods, "the residual margin's memory [periods] (0: off)");
  app.add_option("--residual-margin-scale", margin_scale, "ATACOM's rows tightened by this multiple of the residual margin (0: off)");
  CLI11_PARSE(app, argc, argv);
  if (policy_file.empty() == scripted.empty()) {
    std::fprintf(stderr, "policy_constraint_probe: give exactly one of --policy and --scripted\n");
    return 2;
  }

  try {
    hitting_task::HittingTaskConfig tc = hitting_task::load_task_config(task_file);
    if (!constraints_file.empty()) tc.safety.nominal.constraints = airhockey_constraints::load(constraints_file);
    tc.violation_tolerance = tolerance;
    if (!profile.empty()) tc.profile = profile;
    if (latency >= 0.0) {
      tc.safety.timing.identify = false;
      tc.safety.timing.latency_s = latency;
      tc.safety.timing.max_latency_s = std::max(tc.safety.timing.max_latency_s, latency);
    }
    if (margin_periods >= 0.0) tc.safety.nominal.residual_margin_periods = margin_periods;
    if (margin_scale >= 0.0) tc.safety.nominal.residual_margin_scale = margin_scale;
    hitting_task::HittingEnv env(tc);
    const airhockey_constraints::AirHockeyConstraintConfig& cc = env.config().safety.nominal.constraints;
    const atacom::ConstraintSet cs = airhockey_constraints::make_constraint_set(cc);
    const robot_driver::DriverConfig& dc = env.simulation().config().driver;
    const double T = dc.control_period_s;

    std::unique_ptr<sac::Policy> policy;
    if (!policy_file.empty()) policy = std::make_unique<sac::Policy>(sac::Policy::load(policy_file));
    std::vector<double> constant;
    if (scripted.rfind("constant:", 0) == 0) {
      constant = parse_list(scripted.substr(9));
      if (constant.size() != 7) throw std::invalid_argument("--scripted constant: needs 7 numbers");
    } else if (!scripted.empty() && scripted != "random" && scripted != "striker") {
      throw std::invalid_argument("--scripted: unknown " + scripted);
    }
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> uni(-1.0, 1.0);
    hitting_task::ScriptedStriker striker;

    std::array<double, kRows> row_max;
    row_max.fill(-1e9);
    std::array<int, kRows> row_episodes{};
    int violated = 0, violated_seen = 0;
    double worst = -1e9, worst_seen = -1e9;
    int worst_row = -1, worst_episode = -1;
    std::vector<PeriodRecord> worst_trace;
    std::array<Terms, kRows> near{};
    double speed_max = 0.0, speed_sum = 0.0;
    long speed_n = 0;

    Eigen::VectorXd k0(kRows), k1(kRows), empty(0);
    Eigen::MatrixXd jq(kRows, 7), jz(kRows, 0);
    std::array<float, hitting_task::kObservationSize> obs{};
    std::array<float, 7> act{};
    for (int e = 0; e < episodes; ++e) {
      const auto start = env.sample_start(rng);
      hitting_task::Observation o = env.reset(start[0], start[1]);
      striker.reset(env);
      std::array<double, kRows> ep_max;
      ep_max.fill(-1e9);
      std::vector<std::array<double, 5 * kRows>> rows_store;
      physics::JointArray v_ref = env.simulation().joint_state().qd;
      while (!env.done()) {
        Action a{};
        if (policy) {
          for (std::size_t i = 0; i < obs.size(); ++i) obs[i] = static_cast<float>(o[i]);
          policy->act(obs.data(), act.data());
          for (std::size_t i = 0; i < 7; ++i) a[i] = act[i];
        } else if (scripted == "striker") {
          a = striker.act(env);
        } else if (!constant.empty()) {
          for (std::size_t i = 0; i < 7; ++i) a[i] = constant[i];
        } else {
          for (double& x : a) x = uni(rng);
        }
        const Eigen::VectorXd q0 = true_q(env);
        cs.evaluate(q0, empty, k0, jq, jz);
        o = env.step(a).observation;
        const Eigen::VectorXd q1 = true_q(env);
        k1 = cs.values(q1);
        const physics::JointArray& u = env.last_command();
        Eigen::VectorXd uv(7), ramp(7);
        for (int i = 0; i < 7; ++i) {
          const auto k = static_cast<std::size_t>(i);
          uv[i] = u[k];
          // The driver reference's velocity at the end of the period (acceleration-limited).
          const double vmax = dc.reference_limit_scale * dc.limits.velocity[k];
          const double step = dc.reference_limit_scale * dc.limits.acceleration[k] * T;
          const double target = std::clamp(u[k], -vmax, vmax);
          const double v1 = std::clamp(target, v_ref[k] - step, v_ref[k] + step);
          ramp[i] = 0.5 * (v_ref[k] + v1) * T;
          v_ref[k] = v1;
        }
        {
          const physics::MalletPose mp = env.simulation().physics().mallet_pose();
          const double speed = std::hypot(mp.velocity[0], mp.velocity[1]);
          speed_max = std::max(speed_max, speed);
          speed_sum += speed;
          ++speed_n;
        }
        const Eigen::VectorXd dq = q1 - q0;
        const Eigen::VectorXd plan = jq * uv * T;
        const Eigen::VectorXd lag = jq * ramp - plan;
        const Eigen::VectorXd lin = jq * dq;
        for (int r = 0; r < kRows; ++r) {
          const auto ur = static_cast<std::size_t>(r);
          ep_max[ur] = std::max(ep_max[ur], k1[r]);
          if (k0[r] < -5e-3) continue;
          Terms t;
          t.plan = plan[r];
          t.lag = lag[r];
          t.tracking = lin[r] - plan[r] - lag[r];
          t.curvature = k1[r] - k0[r] - lin[r];
          t.actual = k1[r] - k0[r];
          near[ur].add(t);
        }
        // This period, every row: k0, k1, plan, lag, J dq (the worst row is known at the end).
        std::array<double, 5 * kRows> s{};
        for (int r = 0; r < kRows; ++r) {
          const auto b = static_cast<std::size_t>(5 * r);
          s[b] = k0[r];
          s[b + 1] = k1[r];
          s[b + 2] = plan[r];
          s[b + 3] = lag[r];
          s[b + 4] = lin[r];
        }
        rows_store.push_back(s);
        if (env.done()) {
          const hitting_task::EpisodeStats& fs = env.episode_stats();
          if (fs.violation_events > 0) ++violated;
          if (fs.max_constraint_seen > tolerance) ++violated_seen;
          worst_seen = std::max(worst_seen, fs.max_constraint_seen);
          for (int r = 0; r < kRows; ++r) {
            const auto ur = static_cast<std::size_t>(r);
            row_max[ur] = std::max(row_max[ur], ep_max[ur]);
            if (ep_max[ur] > tolerance) ++row_episodes[ur];
          }
          if (fs.max_constraint > worst) {
            worst = fs.max_constraint;
            worst_row = fs.max_constraint_row;
            worst_episode = e;
            worst_trace.clear();
            for (std::size_t i = 0; i < rows_store.size(); ++i) {
              PeriodRecord pr;
              pr.step = static_cast<int>(i) + 1;
              const auto b = static_cast<std::size_t>(5 * worst_row);
              pr.k0 = rows_store[i][b];
              pr.k1 = rows_store[i][b + 1];
              pr.t.plan = rows_store[i][b + 2];
              pr.t.lag = rows_store[i][b + 3];
              pr.t.tracking = rows_store[i][b + 4] - pr.t.plan - pr.t.lag;
              pr.t.actual = pr.k1 - pr.k0;
              pr.t.curvature = pr.t.actual - rows_store[i][b + 4];
              worst_trace.push_back(pr);
            }
          }
        }
      }
    }

    std::printf("%s, %d episodes, tolerance %.1e\n", policy ? policy_file.c_str() : scripted.c_str(), episodes,
                tolerance);
    std::printf("episodes with a violation (any tick): %d / %d; largest %+.3e on %s (episode %d)\n\n", violated,
                episodes, worst, worst_row >= 0 ? airhockey_constraints::row_name(worst_row).c_str() : "-",
                worst_episode);
    std::printf("on the joint states the safety path sees: episodes above the tolerance %d / %d; largest %+.3e\n",
                violated_seen, episodes, worst_seen);
    std::printf("command timing: the path predicts with latency %.2f ms (%s)\n\n", env.command_latency_s() * 1e3,
                latency >= 0.0 ? "fixed" : (env.timing_estimate().identified ? "identified" : "assumed"));
    std::printf("mallet speed in the table plane at period ends: mean %.3f m/s, largest %.3f m/s\n\n",
                speed_n > 0 ? speed_sum / static_cast<double>(speed_n) : 0.0, speed_max);
    std::printf("| row | largest at period ends | episodes over tolerance | periods within 5 mm | mean plan | mean lag "
                "| mean tracking | mean curvature | mean actual |\n|---|---|---|---|---|---|---|---|---|\n");
    for (int r = 0; r < kRows; ++r) {
      const auto ur = static_cast<std::size_t>(r);
      const Terms& t = near[ur];
      if (t.n == 0) continue;
      std::printf("| %s | %+.3e | %d | %d | %+.2e | %+.2e | %+.2e | %+.2e | %+.2e |\n",
                  airhockey_constraints::row_name(r).c_str(), row_max[ur], row_episodes[ur], t.n, t.plan / t.n,
                  t.lag / t.n, t.tracking / t.n, t.curvature / t.n, t.actual / t.n);
    }
    if (trace && !worst_trace.empty()) {
      std::printf("\nworst episode %d, row %s: the periods whose start is within 5 mm of the bound\n", worst_episode,
                  airhockey_constraints::row_name(worst_row).c_str());
      std::printf("| step | k start | k end | plan | lag | tracking | curvature |\n|---|---|---|---|---|---|---|\n");
      for (const PeriodRecord& p : worst_trace) {
        if (p.k0 < -5e-3 && p.k1 < -5e-3) continue;
        std::printf("| %d | %+.3e | %+.3e | %+.2e | %+.2e | %+.2e | %+.2e |\n", p.step, p.k0, p.k1, p.t.plan,
                    p.t.lag, p.t.tracking, p.t.curvature);
      }
    }
  } catch (const std::exception& ex) {
    std::fprintf(stderr, "policy_constraint_probe: %s\n", ex.what());
    return 1;
  }
  return 0;
}
