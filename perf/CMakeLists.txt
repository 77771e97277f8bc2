# Google Benchmark micro-benchmarks of single kernels (scene throughput runs are
# perf/run_benchmarks.sh over perf/scenes/*.toml through `shoal run`).
find_package(benchmark REQUIRED)
add_executable(bench_contact bench_contact.cpp)
target_link_libraries(bench_contact PRIVATE shoal_core benchmark::benchmark)
