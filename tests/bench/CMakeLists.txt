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
target_link_libraries(dinowm_bench PRIVATE stamo_dinowm benchmark::benchmark)
stamo_warnings(dinowm_bench)

# --- service soak (issue 19): N requests from C client processes against `stamo serve`, a fraction
# malformed, every reply checked (docs/proof.md). Not a timed test: the ctest run (1,000 requests,
# label soak) asserts answers and memory, and prints the good requests' p50/p99.
find_package(ZLIB REQUIRED)
add_executable(service_soak service_soak.cc)
target_include_directories(service_soak PRIVATE ${PROJECT_SOURCE_DIR}/src/service)
target_link_libraries(service_soak PRIVATE
  stamo_service CLI11::CLI11 nlohmann_json::nlohmann_json ZLIB::ZLIB opencv_imgcodecs opencv_imgproc)
stamo_warnings(service_soak)
add_test(NAME ServiceSoak.ThousandRequestsFromEightClientsEachAnsweredOnceAsRequired
  COMMAND service_soak --stamo $<TARGET_FILE:stamo> --models ${PROJECT_SOURCE_DIR}/models
          --images ${PROJECT_SOURCE_DIR}/examples/data --requests 1000 --clients 8 --malformed 0.05
          --domain 113 --server-rlimit-mb 16384 --out ${PROJECT_BINARY_DIR}/test-output/soak
          --json ${PROJECT_BINARY_DIR}/test-output/soak/summary.json)
# RUN_SERIAL: 9 processes on a fixed domain id, and the timings of other tests stay undisturbed.
set_tests_properties(ServiceSoak.ThousandRequestsFromEightClientsEachAnsweredOnceAsRequired
  PROPERTIES LABELS soak TIMEOUT 600 RUN_SERIAL TRUE)
