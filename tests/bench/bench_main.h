// The main of the torch benches: BENCHMARK_MAIN with the allocator set as the `stamo` program sets
// it (configure_tensor_allocator), so the benches measure what the program runs.
#pragma once

#include <benchmark/benchmark.h>

#include "stamo/latent/stamo_encoder.h"

namespace stamo::bench {

inline int run_benchmarks(int argc, char** argv) {
  configure_tensor_allocator();
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}

}  // namespace stamo::bench
