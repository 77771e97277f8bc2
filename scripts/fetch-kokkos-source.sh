#!/usr/bin/env bash
# Fetches the Kokkos 3.4.01 and Kokkos Kernels 3.4.01 sources from Debian's
# trilinos source package and packs them as DEST (default
# third_party/kokkos-3.4.01-src.tar.gz, git-ignored), so that a machine without
# network (the GPU machine) can build them. Skipped when DEST exists.
set -euo pipefail
dest=${1:-third_party/kokkos-3.4.01-src.tar.gz}
[ -f "$dest" ] && { echo "[fetch-kokkos] $dest present"; exit 0; }
mkdir -p "$(dirname "$dest")"
work=$(mktemp -d /tmp/shoal-kokkos-src.XXXXXX)
trap 'rm -rf "$work"' EXIT
mkdir -p "$work/lists/partial" "$work/parts" "$work/src"
sed 's/^Types: deb$/Types: deb-src/' /etc/apt/sources.list.d/debian.sources > "$work/parts/src.sources"
o="-oDir::Etc::SourceList=/dev/null -oDir::Etc::SourceParts=$work/parts -oDir::State::Lists=$work/lists"
( cd "$work/src"
  # shellcheck disable=SC2086
  apt-get $o update -qq 2>/dev/null
  # shellcheck disable=SC2086
  apt-get $o source -d -qq trilinos=13.2.0-4 2>/dev/null
  tar -xzf trilinos_13.2.0.orig.tar.gz --wildcards '*/packages/kokkos/*' '*/packages/kokkos-kernels/*' )
tree=$(find "$work/src" -maxdepth 1 -mindepth 1 -type d -iname 'trilinos*' | head -n1)
[ -d "$tree/packages/kokkos" ] || { echo "fetch-kokkos: Kokkos source not found" >&2; exit 1; }
tar -C "$tree/packages" -czf "$dest" kokkos kokkos-kernels
echo "[fetch-kokkos] wrote $dest ($(du -h "$dest" | cut -f1))"
