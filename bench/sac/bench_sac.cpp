// SAC learner benchmarks (Google Benchmark).
//  BM_SacUpdate/<threads>:     one full gradient step (critics, actor, temperature, targets),
//                              batch 64, obs 33, act 7, hidden 128-128-128 SELU; the counter
//                              steps_per_s is the figure quoted in docs/sac.md. <threads> is
//                              SacConfig::num_threads (LibTorch's intra-op threads): the fused
//                              step itself uses none of them, only OpenBLAS's pool.
//  BM_SacValueOnly/<threads>:  critic-only step (value pre-training).
//  BM_SacAct/<threads>:        one stochastic action for one observation (50 Hz path).
//  BM_PolicyAct:               the exported inference policy, deterministic action.
// The BLAS library actually loaded is printed first (switch with update-alternatives, or
// LD_LIBRARY_PATH=/usr/lib/x86_64-linux-gnu/blas for the reference BLAS).
#include <benchmark/benchmark.h>
#include <link.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <random>
#include <string>

#include "sac/agent.hpp"
#include "sac/policy.hpp"

namespace sac = airhockey::sac;

namespace {

sac::SacConfig bench_config(int threads) {
  sac::SacConfig c;  // 33 / 7 / 128-128-128 / selu / batch 64 by default
  c.initial_replay_size = 1000;
  c.warmup_transitions = 1000;
  c.replay_capacity = 20000;
  c.num_threads = threads;
  // SAC_BENCH_BLAS_THREADS=0 leaves OpenBLAS's pool as the environment set it (to measure
  // oversubscription); the library's default is 1.
  if (const char* b = std::getenv("SAC_BENCH_BLAS_THREADS")) c.blas_threads = std::atoi(b);
  c.seed = 3;
  return c;
}

void fill(sac::Agent& agent, std::size_t transitions) {
  const auto& c = agent.config();
  std::mt19937_64 rng(5);
  std::normal_distribution<float> N;
  sac::Episode e(static_cast<std::size_t>(c.obs_dim), static_cast<std::size_t>(c.act_dim));
  std::vector<float> o(e.obs_dim), a(e.act_dim), n(e.obs_dim);
  for (std::size_t t = 0; t < transitions; ++t) {
    for (auto& x : o) x = N(rng);
    for (auto& x : n) x = N(rng);
    for (auto& x : a) x = std::tanh(N(rng));
    e.add(o, a, N(rng), n, t % 500 == 499);
  }
  agent.add_episode(e);
}

void BM_SacUpdate(benchmark::State& state) {
  sac::Agent agent(bench_config(static_cast<int>(state.range(0))));
  fill(agent, 5000);
  agent.update(20);  // warm caches and allocator
  for (auto _ : state) benchmark::DoNotOptimize(agent.update(1));
  state.counters["steps_per_s"] =
      benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_SacUpdate)->Arg(1)->Arg(2)->Unit(benchmark::kMicrosecond)->UseRealTime();

void BM_SacValueOnly(benchmark::State& state) {
  sac::Agent agent(bench_config(static_cast<int>(state.range(0))));
  fill(agent, 5000);
  agent.update(20, sac::UpdateMode::ValueOnly);
  for (auto _ : state) benchmark::DoNotOptimize(agent.update(1, sac::UpdateMode::ValueOnly));
  state.counters["steps_per_s"] =
      benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_SacValueOnly)->Arg(1)->Arg(2)->Unit(benchmark::kMicrosecond)->UseRealTime();

void BM_SacAct(benchmark::State& state) {
  sac::Agent agent(bench_config(static_cast<int>(state.range(0))));
  std::vector<float> obs(33, 0.1f), act(7);
  for (auto _ : state) {
    agent.act(obs.data(), act.data(), false);
    benchmark::DoNotOptimize(act.data());
  }
}
BENCHMARK(BM_SacAct)->Arg(1)->Arg(2)->Unit(benchmark::kMicrosecond)->UseRealTime();

void BM_PolicyAct(benchmark::State& state) {
  sac::Agent agent(bench_config(1));
  const auto path = (std::filesystem::temp_directory_path() / "bench_sac_policy.pt").string();
  agent.export_policy(path);
  const auto policy = sac::Policy::load(path);
  std::vector<float> obs(33, 0.1f), act(7);
  for (auto _ : state) {
    policy.act(obs.data(), act.data());
    benchmark::DoNotOptimize(act.data());
  }
  std::filesystem::remove(path);
}
BENCHMARK(BM_PolicyAct)->Unit(benchmark::kMicrosecond)->UseRealTime();

int print_blas(struct dl_phdr_info* info, size_t, void*) {
  const std::string name = info->dlpi_name ? info->dlpi_name : "";
  if (name.find("blas") != std::string::npos) std::printf("loaded BLAS: %s\n", name.c_str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  dl_iterate_phdr(print_blas, nullptr);
  for (const char* v : {"OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "SAC_BENCH_BLAS_THREADS"})
    std::printf("%s=%s\n", v, std::getenv(v) ? std::getenv(v) : "(unset)");
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
