#!/usr/bin/env bash
# Strong scaling on the same cores: one process with 2 threads against 2 processes with one
# thread each, alternating in the same minutes (a virtual machine drifts by tens of percent).
#   perf/mpi_scaling.sh ROUNDS [SHOAL]
# SCENE (default perf/scenes/dense_bed_1e5.toml) and ARGS (more `shoal run` arguments) apply.
# One line per round: particle-steps/s in 1e6 for 1x2, for 2x1 with the pairs across the
# process boundary evaluated on both processes (parallel.boundary_pairs = "both", the default)
# and once with the reactions sent back ("once"), the ratios 2x1/1x2 and once/both, then for
# each 2-process run (largest over processes): the share of its stepping time in the ghosts'
# refresh, the reverse communication and the step's reductions (communicate_s, the wait for the
# slower process included), and in the builds' migration and ghost exchange (redistribute_s);
# then the "both" run's ghost count, imbalance, bytes and messages sent per step, list builds,
# and the "once" run's bytes and messages per step; for a coupled scene, the fluid and coupling
# share of the stepping time (fluid_and_coupling_share) of 1x2 and of the "both" run, and the
# "both" run's share in summing the deposits' cells over processes (parallel.cell_sums_s).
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
echo "# 1x2_Mps both_Mps once_Mps both/1x2 once/both comm_both redist_both comm_once redist_once ghosts_max imbalance bytes_both msgs_both builds bytes_once msgs_once [fluid_share_1x2 fluid_share_both cell_sums_both]"
for _ in $(seq "$rounds"); do
  OMP_NUM_THREADS=2 "$shoal" run "$scene" --out "$out/a" -q ${ARGS:-} > /dev/null
  OMP_NUM_THREADS=1 "${mpi[@]}" -np 2 --bind-to core "$shoal" run "$scene" --out "$out/b" -q ${ARGS:-} > /dev/null
  OMP_NUM_THREADS=1 "${mpi[@]}" -np 2 --bind-to core "$shoal" run "$scene" --out "$out/c" -q ${ARGS:-} \
    --set 'parallel.boundary_pairs="once"' > /dev/null
  "$py" - "$out/a/summary.json" "$out/b/summary.json" "$out/c/summary.json" <<'PY'
import json, sys
a, b, c = (json.load(open(p)) for p in sys.argv[1:4])
assert b["parallel"]["boundary_pairs"] == "both" and c["parallel"]["boundary_pairs"] == "once"
rate = lambda s: s["particle_steps_per_second"] / 1e6
share = lambda s, k: s["parallel"].get(k, 0) / s["stepping_time_s"]
pb, pc = b["parallel"], c["parallel"]
print("%.3f %.3f %.3f %.3f %.3f %.3f %.3f %.3f %.3f %d %.3f %.0f %.2f %d %.0f %.2f" % (
    rate(a), rate(b), rate(c), rate(b) / rate(a), rate(c) / rate(b),
    share(b, "communicate_s"), share(b, "redistribute_s"), share(c, "communicate_s"), share(c, "redistribute_s"),
    pb["ghosts_max"], pb["imbalance_max_over_mean"], pb.get("bytes_sent_per_step_max", 0),
    pb.get("messages_sent_per_step_max", 0), b["neighbor_rebuilds"], pc.get("bytes_sent_per_step_max", 0),
    pc.get("messages_sent_per_step_max", 0)) + (
    " %.3f %.3f %.4f" % (a["fluid_and_coupling_share"], b["fluid_and_coupling_share"], share(b, "cell_sums_s"))
    if "fluid_and_coupling_share" in a else ""))
PY
done
