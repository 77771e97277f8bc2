# Google Benchmark micro-benchmarks of single kernels (scene throughput runs are
# perf/run_benchmarks.sh over perf/scenes/*.toml through `shoal run`).
# Without Google Benchmark (or with SHOAL_ENABLE_GBENCH off: the device check) the plain
# programs below still build.
if(SHOAL_ENABLE_GBENCH)
  find_package(benchmark QUIET)
endif()
if(benchmark_FOUND)
  add_executable(bench_contact bench_contact.cpp)
  target_link_libraries(bench_contact PRIVATE shoal_core benchmark::benchmark)
  # DEM step on the 10^5 bed, walls fused into the kick-drift or not (Google Benchmark).
  add_executable(bench_dem_step bench_dem_step.cpp)
  target_link_libraries(bench_dem_step PRIVATE shoal_core benchmark::benchmark)
else()
  message(STATUS "shoal: Google Benchmark not found: bench_contact and bench_dem_step not built")
endif()

# Fluid layer: pressure solve and full fluid step on n^3 grids (CSV on stdout).
add_executable(perf_poisson poisson.cpp)
target_link_libraries(perf_poisson PRIVATE shoal_core)
add_executable(perf_fluid_step fluid_step.cpp)
target_link_libraries(perf_fluid_step PRIVATE shoal_core)
# The pressure solve alone over MPI processes, per backend (multigrid, hypre_pfmg, hypre_smg).
add_executable(perf_pressure_mpi pressure_mpi.cpp)
target_link_libraries(perf_pressure_mpi PRIVATE shoal_core)


# The memory-bandwidth bound of the backend (a STREAM-like triad; CSV on stdout).
add_executable(stream_triad stream_triad.cpp)
target_link_libraries(stream_triad PRIVATE shoal_core)
