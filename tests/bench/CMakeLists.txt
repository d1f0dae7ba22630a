# Benchmarks (Google Benchmark). Each part adds its own target.

# --- service: DDS round trip and throughput (needs tests/integration's service_test_server)
add_executable(service_bench service_bench.cc)
# STAMO_BENCH_MODELS=DIR STAMO_BENCH_MODEL=NAME: `stamo serve --models DIR` (the
# stamo binary is not a dependency: build it yourself) and, in process, the same
# bundle backend (stamo_service_bundles) on examples/data/NAME_{start,goal}.png.
target_link_libraries(service_bench PRIVATE stamo_service stamo_service_bundles benchmark::benchmark)
target_compile_definitions(service_bench PRIVATE
  STAMO_TEST_SERVER="$<TARGET_FILE:service_test_server>"
  STAMO_CLI="${PROJECT_BINARY_DIR}/src/cli/stamo"
  STAMO_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(service_bench service_test_server)
target_link_options(service_bench PRIVATE LINKER:--as-needed)
stamo_warnings(service_bench)

# --- replicas: throughput and p50/p99 with 1, 2, 4 `stamo serve` replicas (build `stamo` yourself)
add_executable(replica_bench replica_bench.cc)
target_link_libraries(replica_bench PRIVATE stamo_service opencv_imgcodecs opencv_imgproc)
target_compile_definitions(replica_bench PRIVATE
  STAMO_CLI="${PROJECT_BINARY_DIR}/src/cli/stamo"
  STAMO_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
stamo_warnings(replica_bench)

# --- security: DDS Security round-trip overhead, on vs off (tests/integration's service_test_server)
add_executable(security_bench security_bench.cc)
target_link_libraries(security_bench PRIVATE stamo_service benchmark::benchmark)
target_compile_definitions(security_bench PRIVATE
  STAMO_TEST_SERVER="$<TARGET_FILE:service_test_server>"
  STAMO_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(security_bench service_test_server)
stamo_warnings(security_bench)

# --- sim: environment steps/s and rendered frames/s per environment (one thread)
add_executable(stamo_bench_sim sim_bench.cc)
target_link_libraries(stamo_bench_sim PRIVATE stamo_sim benchmark::benchmark)
stamo_warnings(stamo_bench_sim)

# --- planner: per-stage latency of a whole plan (encode x2, path, head, refine)
add_executable(planner_bench planner_bench.cc)
target_link_libraries(planner_bench PRIVATE stamo_planner benchmark::benchmark)
target_compile_definitions(planner_bench PRIVATE STAMO_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
stamo_warnings(planner_bench)

# --- latent: built-in encoder latency (64/128 px, one thread), batch throughput, train step
add_executable(stamo_bench_encoder encoder_bench.cc)
target_link_libraries(stamo_bench_encoder PRIVATE stamo_latent benchmark::benchmark)
stamo_warnings(stamo_bench_encoder)

# --- dinowm: DINO-WM baseline latency (batched predictor step, CEM call with the defaults)
add_executable(dinowm_bench dinowm_bench.cc)
target_link_libraries(dinowm_bench PRIVATE stamo_planner benchmark::benchmark)
stamo_warnings(dinowm_bench)
