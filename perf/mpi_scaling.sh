#!/usr/bin/env bash
# Strong scaling on the same cores: one process with 2 threads against 2 processes with one
# thread each, alternating in the same minutes (a virtual machine drifts by tens of percent).
#   perf/mpi_scaling.sh ROUNDS [SHOAL]
# SCENE (default perf/scenes/dense_bed_1e5.toml) and ARGS (more `shoal run` arguments) apply.
# One line per round: particle-steps/s in 1e6 for 1x2 and 2x1 and their ratio, then for the
# 2-process run (largest over processes): the share of its stepping time in the ghosts' refresh
# and the step's reductions (communicate_s, the wait for the slower process included) and in the
# builds' migration and ghost exchange (redistribute_s), its ghost count, its imbalance, the
# bytes and messages it sent per step, and the list builds.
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
echo "# 1x2_Mps 2x1_Mps ratio communicate_share redistribute_share ghosts_max imbalance bytes_per_step messages_per_step builds"
for _ in $(seq "$rounds"); do
  OMP_NUM_THREADS=2 "$shoal" run "$scene" --out "$out/a" -q ${ARGS:-} > /dev/null
  OMP_NUM_THREADS=1 "${mpi[@]}" -np 2 --bind-to core "$shoal" run "$scene" --out "$out/b" -q ${ARGS:-} > /dev/null
  "$py" - "$out/a/summary.json" "$out/b/summary.json" <<'PY'
import json, sys
a, b = (json.load(open(p)) for p in sys.argv[1:3])
par = b["parallel"]
t = b["stepping_time_s"]
print("%.3f %.3f %.3f %.3f %.3f %d %.3f %.0f %.2f %d" % (
    a["particle_steps_per_second"] / 1e6, b["particle_steps_per_second"] / 1e6,
    b["particle_steps_per_second"] / a["particle_steps_per_second"], par["communicate_s"] / t,
    par.get("redistribute_s", 0) / t, par["ghosts_max"], par["imbalance_max_over_mean"],
    par.get("bytes_sent_per_step_max", 0), par.get("messages_sent_per_step_max", 0), b["neighbor_rebuilds"]))
PY
done
