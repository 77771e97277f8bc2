#!/usr/bin/env bash
# The device check, prepared on the CPU machine: builds Kokkos 3.4.01 with CUDA
# from third_party/kokkos-3.4.01-src.tar.gz (scripts/fetch-kokkos-source.sh;
# the GPU machine has no network), builds shoal against it, runs the unit and
# verification tests on the device, the throughput beds from 10^4 to 10^7 grains, the
# flowing study column and one wet scene (the one-shot device check, aimed at under 10 minutes
# of device time on a 16-core GPU machine). Everything it prints goes to
# ${OUT:-/tmp/shoal-gpu}/gpu-check.log as well.
#   bash scripts/gpu-check.sh [ARCH]        ARCH: a Kokkos_ARCH_* name, default AMPERE80
# SHOAL_GPU_TARGETS: build only these CMake targets and stop there, a compile check (CI:
# `shoal`); unset: everything, then the tests and benchmarks where a GPU is found.
set -uo pipefail
arch=${1:-AMPERE80}
out=${OUT:-/tmp/shoal-gpu}
mkdir -p "$out"
exec > >(tee "$out/gpu-check.log") 2>&1
top=$(cd "$(dirname "$0")/.." && pwd)
work=${SHOAL_GPU_WORK:-/tmp/shoal-gpu-work}
prefix=$work/kokkos-cuda
# shoal's CUDA build in the tree (git-ignored): the Kokkos build in $work serves every checkout.
build=$top/build-cuda
mkdir -p "$work/src"
nvidia-smi -L 2>/dev/null || echo "(no nvidia-smi: compile-only check)"
nvcc --version | tail -1
if [ ! -f "$prefix/lib/cmake/Kokkos/KokkosConfig.cmake" ] && [ ! -f "$prefix/lib64/cmake/Kokkos/KokkosConfig.cmake" ]; then
  if [ ! -d "$work/src/kokkos" ]; then
  tar -C "$work/src" -xzf "$top/third_party/kokkos-3.4.01-src.tar.gz"
  # Kokkos 3.4's nvcc_wrapper defaults to sm_35, which CUDA 12+ no longer accepts.
  sed -i 's/^default_arch="sm_35"/default_arch="sm_80"/' "$work/src/kokkos/bin/nvcc_wrapper"
  # Kokkos 3.4's CUDA half_t does not compile against CUDA 13's cuda_fp16.h
  # (no half_t -> __half conversion, __half2double undefined): use its float fallback.
  sed -i 's/^#if !(defined(KOKKOS_COMPILER_CLANG) \&\& KOKKOS_COMPILER_CLANG < 900) \&\& \\$/#if 0 \&\& !(defined(KOKKOS_COMPILER_CLANG) \&\& KOKKOS_COMPILER_CLANG < 900) \&\& \\/' \
    "$work/src/kokkos/core/src/Cuda/Kokkos_Cuda_Half.hpp"
  grep -q '^#if 0 && ' "$work/src/kokkos/core/src/Cuda/Kokkos_Cuda_Half.hpp" || { echo "half_t patch did not apply"; exit 13; }
  # CUDA 13 takes a cudaMemLocation and flags in cudaMemPrefetchAsync.
  if [ "$(nvcc --version | sed -n 's/.*release \([0-9]*\)\..*/\1/p')" -ge 13 ]; then
    f="$work/src/kokkos/core/src/Cuda/Kokkos_CudaSpace.cpp"
    sed -i 's/^    CUDA_SAFE_CALL(cudaMemPrefetchAsync(ptr, bytes, space.cuda_device(),$/    cudaMemLocation location{}; location.type = cudaMemLocationTypeDevice; location.id = space.cuda_device();\n    CUDA_SAFE_CALL(cudaMemPrefetchAsync(ptr, bytes, location, 0,/' "$f"
    grep -q 'cudaMemPrefetchAsync(ptr, bytes, location, 0,' "$f" || { echo "prefetch patch did not apply"; exit 14; }
  fi
  fi
  cmake -S "$work/src/kokkos" -B "$work/b-kokkos" -DKokkos_ENABLE_CUDA=ON -DKokkos_ENABLE_CUDA_LAMBDA=ON \
    -DKokkos_ENABLE_SERIAL=ON -DKokkos_ARCH_"$arch"=ON -DCMAKE_CXX_STANDARD=17 -DCMAKE_BUILD_TYPE=Release \
    -DCMAKE_CXX_COMPILER="$work/src/kokkos/bin/nvcc_wrapper" -DCMAKE_INSTALL_PREFIX="$prefix" || exit 10
  cmake --build "$work/b-kokkos" -j "$(nproc)" || exit 11
  cmake --install "$work/b-kokkos" > /dev/null || exit 12
fi
cmake -S "$top" -B "$build" -DKokkos_ROOT="$prefix" -DCMAKE_CXX_COMPILER="$prefix/bin/nvcc_wrapper" \
  -DSHOAL_NATIVE=OFF -DSHOAL_ENABLE_PERF=ON -DSHOAL_ENABLE_GBENCH=OFF -DCMAKE_BUILD_TYPE=Release || exit 20
# shellcheck disable=SC2086
cmake --build "$build" -j "$(nproc)" --target ${SHOAL_GPU_TARGETS:-all} || exit 21
"$build/shoal" info
if [ -n "${SHOAL_GPU_TARGETS:-}" ]; then
  echo "[gpu-check] built ${SHOAL_GPU_TARGETS} only (SHOAL_GPU_TARGETS): no tests, no benchmarks"
elif nvidia-smi -L > /dev/null 2>&1; then
  rc=0
  # The unit and verification tests on the device (the regression scenes are the CPU's).
  (cd "$build" && ctest --output-on-failure -j 4 -L "unit|verification" --timeout 300) || { echo "ctest failed"; rc=30; }
  # The peers-free throughput table: the beds at rest from 10^4 to 10^7 grains, the flowing
  # study column, STREAM on the device (perf/bench_all.sh's rows, without MPI and peers).
  "$build/perf/stream_triad" | tail -1 | tee "$out/stream_device.csv" || rc=34
  bash "$top/perf/run_benchmarks.sh" "$build" 1e4 1e5 1e6 1e7 || rc=31
  cp "$top/perf/results/dem_throughput.csv" "$out/" 2>/dev/null
  "$build/shoal" run "$top/cases/column_collapse/dry_dense.toml" --out "$out/flowing" -q \
    --set particles.from=packings/dense.h5 --set time.t_end=0.03 --set output.interval=0 || rc=32
  # One wet scene: the study-size dense column under water, its first 0.01 s behind the gate.
  "$build/shoal" run "$top/cases/column_collapse/wet_dense.toml" --out "$out/wet" -q \
    --set particles.from=packings/dense.h5 --set time.t_end=0.01 --set output.interval=0 || rc=33
  for s in "$top"/perf/results/runs/dense_bed_*/summary.json "$out/flowing/summary.json" "$out/wet/summary.json"; do
    [ -f "$s" ] && python3 -c "import json,sys; s=json.load(open(sys.argv[1])); print('[gpu-check] %s: %d grains, %.3g particle-steps/s, %.0f B/particle, fluid share %s' % (sys.argv[1], s['n_particles'], s['particle_steps_per_second'], s['bytes_per_particle'], s.get('fluid_and_coupling_share', '-')))" "$s"
  done
  exit $rc
fi
