// Simulator benchmarks (Google Benchmark), nominal profile, one thread:
//   BM_ControlStep: one control period = driver + 20 physics ticks at 1 kHz, with a moving arm
//                   and a sliding puck (camera off, as in pre-training). Goal >= 2000/s.
//   BM_PhysicsTick: one 1 ms tick with the driver.
//   BM_CameraRender: one 640x480 frame (scene with a fast puck and the mallet).
#include <benchmark/benchmark.h>

#include <cmath>

#include "physics/simulation.hpp"

namespace ph = airhockey::physics;

namespace {
ph::SimulationConfig bench_config(bool camera) {
  ph::SimulationConfig c = ph::load_default_simulation_config("nominal");
  c.camera_enabled = camera;
  return c;
}
}  // namespace

static void BM_ControlStep(benchmark::State& state) {
  ph::Simulation sim(bench_config(false));
  sim.reset(-0.3, 0.1);
  sim.set_puck_state({-0.3, 0.1, 0.0, 1.2, 0.8, 0.0});
  std::int64_t n = 0;
  for (auto _ : state) {
    // A smooth joint velocity profile around the home pose.
    ph::JointArray cmd{};
    const double t = sim.time_ns() * 1e-9;
    for (std::size_t i = 0; i < 7; ++i) cmd[i] = 0.3 * std::sin(2.0 * t + static_cast<double>(i));
    sim.set_joint_velocity_command(cmd, sim.time_ns());
    sim.step_control_period();
    if (++n % 500 == 0) {  // every 10 s of simulated time: back to the start
      state.PauseTiming();
      sim.reset(-0.3, 0.1);
      sim.set_puck_state({-0.3, 0.1, 0.0, 1.2, 0.8, 0.0});
      state.ResumeTiming();
    }
  }
  state.counters["control_steps_per_s"] = benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
  state.counters["x_real_time"] = benchmark::Counter(0.02 * static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_ControlStep)->Unit(benchmark::kMicrosecond);

static void BM_PhysicsTick(benchmark::State& state) {
  ph::Simulation sim(bench_config(false));
  sim.set_puck_state({-0.3, 0.1, 0.0, 1.2, 0.8, 0.0});
  for (auto _ : state) {
    sim.step();
    if (sim.time_ns() % 20000000 == 0) sim.set_joint_velocity_command(ph::JointArray{}, sim.time_ns());
  }
}
BENCHMARK(BM_PhysicsTick)->Unit(benchmark::kMicrosecond);

static void BM_CameraRender(benchmark::State& state) {
  airhockey::camera_model::CameraModel cam(bench_config(true).camera);
  airhockey::camera_model::SceneState s;
  s.puck_x = 0.25; s.puck_y = -0.15; s.puck_vx = 2.5; s.puck_vy = 1.0; s.puck_yaw = 0.6;
  s.mallet_x = -0.62; s.mallet_vx = 1.0;
  airhockey::camera_model::CameraFrame f;
  std::int64_t t = 0;
  for (auto _ : state) {
    cam.render(s, t, f);
    t += 8333333;
    benchmark::DoNotOptimize(f.bgr.data());
  }
}
BENCHMARK(BM_CameraRender)->Unit(benchmark::kMillisecond);

BENCHMARK_MAIN();
