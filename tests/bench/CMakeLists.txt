# Benchmarks (Google Benchmark). Each part adds its own target.

# --- service: DDS round trip and throughput (needs tests/integration's service_test_server)
add_executable(service_bench service_bench.cc)
target_link_libraries(service_bench PRIVATE stamo_service benchmark::benchmark)
target_compile_definitions(service_bench PRIVATE
  STAMO_TEST_SERVER="$<TARGET_FILE:service_test_server>"
  STAMO_CLI="${PROJECT_BINARY_DIR}/src/cli/stamo")
add_dependencies(service_bench service_test_server)
stamo_warnings(service_bench)

# --- sim: environment steps/s and rendered frames/s per environment (one thread)
add_executable(stamo_bench_sim sim_bench.cc)
target_link_libraries(stamo_bench_sim PRIVATE stamo_sim benchmark::benchmark)
stamo_warnings(stamo_bench_sim)
