// One ATACOM step, from state to safe command: the 7-DOF arm with the 21 air hockey constraints
// (smooth basis on, plain QR basis, SVD basis), the 2-D point with obstacles, and the growth with
// the number of constraints (7, 21, 50, 100 random constraints on a 7-DOF velocity-controlled arm).
//   build-atacom/bin/atacom_bench --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include <cmath>
#include <memory>
#include <random>

#include <benchmark/benchmark.h>

#include "airhockey_constraints/airhockey_constraints.hpp"

namespace ah = airhockey;
using Eigen::MatrixXd;
using Eigen::VectorXd;

namespace {

VectorXd home_q() {
  ah::kinematics::IiwaKinematics kin;
  ah::kinematics::JointVector seed, q;
  seed << 0.0, 0.7, 0.0, -1.3, 0.0, 0.9, 0.0;
  kin.solve_mallet_ik({0.65, 0.0, 0.1645}, seed, q);
  return q;
}

void run_arm(benchmark::State& state, bool smooth, ah::atacom::BasisMethod method) {
  ah::airhockey_constraints::AirHockeyConstraintConfig cfg;
  cfg.atacom.velocity_limit = {1.48353, 1.48353, 1.74533, 1.30900, 2.26893, 2.35619, 2.35619};
  cfg.atacom.smooth_basis = smooth;
  cfg.atacom.basis = method;
  auto ctl = ah::airhockey_constraints::make_controller(cfg);
  const VectorXd q0 = home_q();
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  // A pool of states near the start pose and actions, so that caches and branches see variety.
  std::vector<VectorXd> qs, as;
  for (int i = 0; i < 64; ++i) {
    VectorXd q = q0, a(7);
    for (int j = 0; j < 7; ++j) {
      q[j] += 0.05 * u(rng);
      a[j] = u(rng);
    }
    qs.push_back(q);
    as.push_back(a);
  }
  VectorXd us(7);
  std::size_t i = 0;
  for (auto _ : state) {
    auto r = ctl->step(qs[i & 63], as[i & 63], us);
    benchmark::DoNotOptimize(r);
    benchmark::DoNotOptimize(us.data());
    ++i;
  }
}

void BM_Arm21_Smooth(benchmark::State& s) { run_arm(s, true, ah::atacom::BasisMethod::qr); }
void BM_Arm21_PlainQR(benchmark::State& s) { run_arm(s, false, ah::atacom::BasisMethod::qr); }
void BM_Arm21_SmoothSVD(benchmark::State& s) { run_arm(s, true, ah::atacom::BasisMethod::svd); }

void BM_ConstraintsOnly21(benchmark::State& state) {
  const auto set = ah::airhockey_constraints::make_constraint_set({});
  const VectorXd q = home_q();
  VectorXd v(21), none(0);
  MatrixXd j(21, 7), jz(21, 0);
  for (auto _ : state) {
    set.evaluate(q, none, v, j, jz);
    benchmark::DoNotOptimize(v.data());
  }
}

// 2-D velocity-controlled point with n moving obstacles (z = their positions) and 4 walls.
void BM_Point2D(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  ah::atacom::ConstraintSet set(2, 2 * n);
  set.add_inequality("obstacles", n, [n](const Eigen::Ref<const VectorXd>& q, const Eigen::Ref<const VectorXd>& z,
                                         Eigen::Ref<VectorXd> v, Eigen::Ref<MatrixXd> jq, Eigen::Ref<MatrixXd> jz) {
    for (int i = 0; i < n; ++i) {
      const Eigen::Vector2d d = q - z.segment<2>(2 * i);
      const double r = d.norm();
      v[i] = 0.15 - r;
      jq.row(i) = -d.transpose() / r;
      jz.block<1, 2>(i, 2 * i) = d.transpose() / r;
    }
  });
  set.add_inequality("walls", 4, [](const Eigen::Ref<const VectorXd>& q, const Eigen::Ref<const VectorXd>&,
                                    Eigen::Ref<VectorXd> v, Eigen::Ref<MatrixXd> jq, Eigen::Ref<MatrixXd>) {
    v << -q[0], q[0] - 2.0, -q[1], q[1] - 2.0;
    jq << -1, 0, 1, 0, 0, -1, 0, 1;
  });
  ah::atacom::AtacomConfig cfg;
  cfg.beta = 4.0;
  cfg.velocity_limit = {1.0, 1.0};
  ah::atacom::AtacomController ctl(std::make_shared<ah::atacom::VelocityControlledSystem>(2), set, cfg);
  std::mt19937 rng(2);
  std::uniform_real_distribution<double> u(0.2, 1.8);
  VectorXd q(2), z(2 * n), zd = VectorXd::Constant(2 * n, 0.1), a(2), us(2);
  q << 1.0, 1.0;
  for (int i = 0; i < 2 * n; ++i) z[i] = u(rng);
  for (int i = 0; i < n; ++i)
    if ((z.segment<2>(2 * i) - q).norm() < 0.3) z.segment<2>(2 * i) = q + Eigen::Vector2d(0.4, 0.0);
  a << 0.5, -0.3;
  for (auto _ : state) {
    auto r = ctl.step(q, z, zd, a, us);
    benchmark::DoNotOptimize(r);
    benchmark::DoNotOptimize(us.data());
  }
}

// k random constraints sum_j A_ij sin(q_j + P_ij) + b_i <= 0 on a 7-DOF velocity-controlled arm.
void BM_Scaling7Dof(benchmark::State& state) {
  const int k = static_cast<int>(state.range(0));
  std::mt19937 rng(3);
  std::normal_distribution<double> n(0.0, 1.0);
  MatrixXd a = MatrixXd::NullaryExpr(k, 7, [&] { return n(rng); });
  MatrixXd p = MatrixXd::NullaryExpr(k, 7, [&] { return n(rng); });
  VectorXd b = -(a.cwiseAbs().rowwise().sum().array() * 0.6).matrix();
  ah::atacom::ConstraintSet set(7);
  set.add_inequality("random", k, [a, p, b](const Eigen::Ref<const VectorXd>& q, const Eigen::Ref<const VectorXd>&,
                                            Eigen::Ref<VectorXd> v, Eigen::Ref<MatrixXd> j, Eigen::Ref<MatrixXd>) {
    for (int i = 0; i < a.rows(); ++i) {
      double s = b[i];
      for (int c = 0; c < 7; ++c) {
        s += a(i, c) * std::sin(q[c] + p(i, c));
        j(i, c) = a(i, c) * std::cos(q[c] + p(i, c));
      }
      v[i] = s;
    }
  });
  ah::atacom::AtacomConfig cfg;
  cfg.velocity_limit = std::vector<double>(7, 1.5);
  ah::atacom::AtacomController ctl(std::make_shared<ah::atacom::VelocityControlledSystem>(7), set, cfg);
  VectorXd q = VectorXd::Constant(7, 0.1), act = VectorXd::Constant(7, 0.5), us(7);
  for (auto _ : state) {
    auto r = ctl.step(q, act, us);
    benchmark::DoNotOptimize(r);
    benchmark::DoNotOptimize(us.data());
  }
}

}  // namespace

BENCHMARK(BM_Arm21_Smooth)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Arm21_PlainQR)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Arm21_SmoothSVD)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_ConstraintsOnly21)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Point2D)->Arg(2)->Arg(6)->Arg(10)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Scaling7Dof)->Arg(7)->Arg(21)->Arg(50)->Arg(100)->Unit(benchmark::kMicrosecond);
BENCHMARK_MAIN();
