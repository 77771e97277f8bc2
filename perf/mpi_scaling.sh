#!/usr/bin/env bash
# Strong scaling on the same cores: one process with 2 threads against 2 processes with one
# thread each, alternating in the same minutes (a virtual machine drifts by tens of percent).
#   perf/mpi_scaling.sh ROUNDS [SHOAL]
# SCENE (default perf/scenes/dense_bed_1e5.toml) and ARGS (more `shoal run` arguments) apply.
# One line per round: particle-steps/s in 1e6 for 1x2 and 2x1, then the 2-process run's ghost
# refresh time (largest over processes) over its stepping time, its largest ghost count and
# its imbalance.
set -euo pipefail
[ $# -ge 1 ] || { echo "usage: perf/mpi_scaling.sh ROUNDS [SHOAL]" >&2; exit 2; }
rounds=$1
shoal=$(realpath "${2:-build/shoal}")
cd "$(dirname "$0")/.."
scene=${SCENE:-perf/scenes/dense_bed_1e5.toml}
py=/usr/bin/python3; [ -x "$py" ] || py=python3
mpi=(mpirun --oversubscribe)
[ "$(id -u)" = 0 ] && export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
out=$(mktemp -d /tmp/shoal-mpi-scaling.XXXXXX)
trap 'rm -rf "$out"' EXIT
echo "# 1x2_Mps 2x1_Mps 2x1_refresh_share 2x1_ghosts_max 2x1_imbalance"
for _ in $(seq "$rounds"); do
  OMP_NUM_THREADS=2 "$shoal" run "$scene" --out "$out/a" -q ${ARGS:-} > /dev/null
  OMP_NUM_THREADS=1 "${mpi[@]}" -np 2 --bind-to core "$shoal" run "$scene" --out "$out/b" -q ${ARGS:-} > /dev/null
  "$py" - "$out/a/summary.json" "$out/b/summary.json" <<'PY'
import json, sys
a, b = (json.load(open(p)) for p in sys.argv[1:3])
par = b["parallel"]
print("%.3f %.3f %.3f %d %.3f" % (a["particle_steps_per_second"] / 1e6, b["particle_steps_per_second"] / 1e6,
      par["communicate_s"] / b["stepping_time_s"], par["ghosts_max"], par["imbalance_max_over_mean"]))
PY
done
