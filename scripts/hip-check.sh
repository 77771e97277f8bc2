#!/usr/bin/env bash
# The HIP compile check (no AMD GPU needed): builds Kokkos 3.4.01 with its HIP backend from
# third_party/kokkos-3.4.01-src.tar.gz with Debian's hipcc (ROCm 5.2.3: `apt-get install hipcc
# libamdhip64-dev`), then shoal's targets against it. Everything it prints goes to
# ${OUT:-/tmp/shoal-hip}/hip-check.log as well.
#   bash scripts/hip-check.sh [ARCH]     ARCH: a Kokkos_ARCH_* name, default VEGA908 (MI100)
# SHOAL_HIP_TARGETS: the CMake targets to build (default: shoal and the HIP unit and verification
# test binaries, compiled, not run).
set -uo pipefail
arch=${1:-VEGA908}
out=${OUT:-/tmp/shoal-hip}
mkdir -p "$out"
exec > >(tee "$out/hip-check.log") 2>&1
top=$(cd "$(dirname "$0")/.." && pwd)
work=${SHOAL_HIP_WORK:-/tmp/shoal-hip-work}
prefix=$work/kokkos-hip
build=$top/build-hip
mkdir -p "$work/src"
hipcc=$(command -v hipcc) || { echo "hipcc not found (apt-get install hipcc libamdhip64-dev)"; exit 2; }
"$hipcc" --version | head -3
if [ ! -f "$prefix/lib/cmake/Kokkos/KokkosConfig.cmake" ] && [ ! -f "$prefix/lib64/cmake/Kokkos/KokkosConfig.cmake" ]; then
  [ -d "$work/src/kokkos" ] || tar -C "$work/src" -xzf "$top/third_party/kokkos-3.4.01-src.tar.gz"
  cmake -S "$work/src/kokkos" -B "$work/b-kokkos" -DKokkos_ENABLE_HIP=ON -DKokkos_ENABLE_SERIAL=ON \
    -DKokkos_ARCH_"$arch"=ON -DCMAKE_CXX_STANDARD=17 -DCMAKE_BUILD_TYPE=Release -DCMAKE_CXX_COMPILER="$hipcc" \
    -DCMAKE_INSTALL_PREFIX="$prefix" || exit 10
  cmake --build "$work/b-kokkos" -j "$(nproc)" || exit 11
  cmake --install "$work/b-kokkos" > /dev/null || exit 12
fi
cmake -S "$top" -B "$build" -DKokkos_ROOT="$prefix" -DCMAKE_CXX_COMPILER="$hipcc" -DSHOAL_NATIVE=OFF \
  -DSHOAL_ENABLE_PERF=OFF -DSHOAL_ENABLE_MPI=OFF -DCMAKE_BUILD_TYPE=Release || exit 20
# shellcheck disable=SC2086
cmake --build "$build" -j "$(nproc)" --target ${SHOAL_HIP_TARGETS:-shoal unit_hip verification_hip} || exit 21
echo "[hip-check] built ${SHOAL_HIP_TARGETS:-shoal unit_hip verification_hip} with HIP (Kokkos_ARCH_$arch): compile only, no AMD GPU here"
