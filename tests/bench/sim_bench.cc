// Environment steps/s and rendered frames/s per built-in environment, one thread.
//   stamo_bench_sim [--benchmark_filter=...]
#include <benchmark/benchmark.h>

#include <string>

#include "stamo/sim/environment.h"

namespace {

const char* const kEnvs[] = {"reach", "push_cube", "wall", "point_maze"};

// One control step (10 Hz, 50 physics steps of 2 ms) under the noisy expert.
void BM_Step(benchmark::State& state) {
  const std::string name = kEnvs[state.range(0)];
  auto env = stamo::sim::make_environment(name);
  env->reset(0);
  auto policy = stamo::sim::make_policy(*env, "expert", 0.3, 0);
  uint64_t seed = 0;
  for (auto _ : state) {
    const auto r = env->step(policy->act(*env));
    if (r.success || r.truncated) {
      state.PauseTiming();
      env->reset(++seed);
      policy->reset();
      state.ResumeTiming();
    }
  }
  state.SetLabel(name);
  state.counters["steps/s"] = benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}

// One rendered RGB frame (scene update, draw, read back, row flip) of a moving scene.
void BM_Render(benchmark::State& state) {
  const std::string name = kEnvs[state.range(0)];
  const int size = static_cast<int>(state.range(1));
  const bool varied = state.range(2) != 0;
  stamo::sim::EnvOptions options;
  options.variation.enabled = varied;
  options.variation.seed = 1;
  auto env = stamo::sim::make_environment(name, options);
  env->reset(0);
  auto policy = stamo::sim::make_policy(*env, "random", 0.0, 0);
  const stamo::sim::RenderOptions render{size, size, "top"};
  benchmark::DoNotOptimize(env->render(render));  // GL context made outside the timing
  int t = 0;
  for (auto _ : state) {
    if (++t % 10 == 0) {
      state.PauseTiming();
      env->step(policy->act(*env));
      state.ResumeTiming();
    }
    benchmark::DoNotOptimize(env->render(render));
  }
  state.SetLabel(name + " " + std::to_string(size) + "x" + std::to_string(size) + (varied ? " variation" : ""));
  state.counters["frames/s"] = benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}

BENCHMARK(BM_Step)->DenseRange(0, 3)->Unit(benchmark::kMicrosecond)->UseRealTime();
BENCHMARK(BM_Render)
    ->ArgsProduct({{0, 1, 2, 3}, {64, 128}, {0}})
    ->Args({1, 64, 1})
    ->Unit(benchmark::kMicrosecond)
    ->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
