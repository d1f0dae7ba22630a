# Benchmarks (Google Benchmark). Each part adds its own target.

# --- sim: environment steps/s and rendered frames/s per environment (one thread)
add_executable(stamo_bench_sim sim_bench.cc)
target_link_libraries(stamo_bench_sim PRIVATE stamo_sim benchmark::benchmark)
stamo_warnings(stamo_bench_sim)
