#!/usr/bin/env bash
# Installs what shoal needs on Debian bookworm; every step is skipped when its
# result is already present, so a second call costs a second or two.
#
#   SHOAL_DEPS_PREFIX   where Kokkos 3.4.01 (+Kernels) goes
#                       (default /opt/shoal-deps/kokkos-3.4.01-openmp)
#   SHOAL_SKIP_KOKKOS=1 or -DKokkos_ROOT given to make: leave Kokkos alone
set -euo pipefail

PREFIX=${SHOAL_DEPS_PREFIX:-/opt/shoal-deps/kokkos-3.4.01-openmp}
JOBS=${JOBS:-$(nproc)}
log() { printf '[install-deps] %s\n' "$*"; }

SUDO=""
if [ "$(id -u)" != 0 ]; then SUDO="sudo"; fi

# ---- Debian packages -------------------------------------------------------
pkgs=(cmake g++ make libeigen3-dev libhdf5-dev libgtest-dev libgmock-dev libbenchmark-dev
      libtomlplusplus-dev libcli11-dev nlohmann-json3-dev python3-numpy python3-matplotlib python3-h5py python3-scipy
      libopenmpi-dev openmpi-bin libhypre-dev xz-utils ca-certificates)
missing=()
for p in "${pkgs[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  log "installing Debian packages: ${missing[*]}"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
else
  log "Debian packages present"
fi

# ---- Kokkos 3.4.01 + Kokkos Kernels 3.4.01 (OpenMP + Serial) --------------
if [ "${SHOAL_SKIP_KOKKOS:-0}" = 1 ]; then
  log "SHOAL_SKIP_KOKKOS=1: Kokkos left alone"; exit 0
fi
if [ -f "$PREFIX/.shoal-complete" ]; then
  log "Kokkos present in $PREFIX"; exit 0
fi

work=$(mktemp -d /tmp/shoal-kokkos.XXXXXX)
trap 'rm -rf "$work"' EXIT
log "building Kokkos 3.4.01 + Kokkos Kernels into $PREFIX (about 6 minutes on 2 cores)"
src_tar="$work/kokkos-src.tar.gz"
bash "$(dirname "$0")/fetch-kokkos-source.sh" "$src_tar"
mkdir -p "$work/src" && tar -C "$work/src" -xzf "$src_tar"
tree="$work/src"

$SUDO mkdir -p "$PREFIX"
cmake -S "$tree/kokkos" -B "$work/b-kokkos" -DKokkos_ENABLE_OPENMP=ON -DKokkos_ENABLE_SERIAL=ON \
  -DCMAKE_CXX_STANDARD=17 -DBUILD_SHARED_LIBS=ON -DCMAKE_BUILD_TYPE=Release \
  -DCMAKE_INSTALL_PREFIX="$PREFIX" > "$work/kokkos-cmake.log"
cmake --build "$work/b-kokkos" -j "$JOBS" > "$work/kokkos-build.log"
$SUDO cmake --install "$work/b-kokkos" > /dev/null
log "Kokkos core installed"

cmake -S "$tree/kokkos-kernels" -B "$work/b-kk" -DKokkos_ROOT="$PREFIX" \
  -DCMAKE_CXX_STANDARD=17 \
  -DKokkosKernels_INST_DOUBLE=ON -DKokkosKernels_INST_LAYOUTRIGHT=ON \
  -DKokkosKernels_INST_ORDINAL_INT=ON -DKokkosKernels_INST_OFFSET_INT=ON \
  -DKokkosKernels_INST_LAYOUTLEFT=OFF -DKokkosKernels_INST_OFFSET_SIZE_T=OFF \
  -DKokkosKernels_INST_FLOAT=OFF -DKokkosKernels_INST_COMPLEX_DOUBLE=OFF \
  -DKokkosKernels_INST_COMPLEX_FLOAT=OFF -DKokkosKernels_ENABLE_TESTS=OFF \
  -DCMAKE_BUILD_TYPE=Release -DBUILD_SHARED_LIBS=ON -DCMAKE_INSTALL_PREFIX="$PREFIX" > "$work/kk-cmake.log"
cmake --build "$work/b-kk" -j "$JOBS" > "$work/kk-build.log"
$SUDO cmake --install "$work/b-kk" > /dev/null
$SUDO touch "$PREFIX/.shoal-complete"
log "Kokkos Kernels installed; done"
