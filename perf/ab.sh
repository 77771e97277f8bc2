#!/usr/bin/env bash
# Alternates builds on one benchmark scene, so that they are compared in the same minutes
# (a shared or virtual machine drifts by tens of percent over an hour).
#   perf/ab.sh ROUNDS SHOAL_A [SHOAL_B ...]
# One line per round: each binary's particle_steps_per_second in 1e6, in the order given.
# SCENE (default perf/scenes/dense_bed_1e5.toml), ARGS (more `shoal run` arguments, e.g.
# "--set time.t_end=0.0025 --set output.interval=0") and OMP_NUM_THREADS (default 2) apply.
set -euo pipefail
[ $# -ge 2 ] || { echo "usage: perf/ab.sh ROUNDS SHOAL_A [SHOAL_B ...]" >&2; exit 2; }
rounds=$1
shift
bins=()
for b in "$@"; do bins+=("$(realpath "$b")"); done  # before the cd: paths relative to the caller
cd "$(dirname "$0")/.."
scene=${SCENE:-perf/scenes/dense_bed_1e5.toml}
py=/usr/bin/python3; [ -x "$py" ] || py=python3
out=$(mktemp -d /tmp/shoal-ab.XXXXXX)
trap 'rm -rf "$out"' EXIT
for _ in $(seq "$rounds"); do
  line=""
  for b in "${bins[@]}"; do
    OMP_NUM_THREADS=${OMP_NUM_THREADS:-2} "$b" run "$scene" --out "$out/run" -q ${ARGS:-} > /dev/null
    line="$line $("$py" -c "import json,sys; print('%.3f' % (json.load(open(sys.argv[1]))['particle_steps_per_second'] / 1e6))" "$out/run/summary.json")"
  done
  echo "${line# }"
done
