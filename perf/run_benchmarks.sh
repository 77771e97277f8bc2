#!/usr/bin/env bash
# DEM throughput benchmarks: scenes in perf/scenes/ run through `shoal run`.
#   perf/run_benchmarks.sh [BUILD_DIR] [SIZE ...]      SIZE in 1e4 1e5 1e6 (default: all)
# Prepares (once) a settled 10^4-grain bed, then runs dense_bed_SIZE, appending
# one row per run to perf/results/dem_throughput.csv with the machine and command.
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build}
shift || true
sizes=${*:-1e4 1e5 1e6}
shoal="$build/shoal"
py=/usr/bin/python3; [ -x "$py" ] || py=python3
out=perf/results
mkdir -p "$out/packings" "$out/runs"

pack="$out/packings/bed_1e4.h5"
if [ ! -f "$pack" ]; then
  echo "[bench] preparing the settled bed (perf/scenes/prepare_bed_1e4.toml, once)"
  "$shoal" run perf/scenes/prepare_bed_1e4.toml --out "$out/runs/prepare_bed_1e4"
  last=$("$py" -c "import json,sys; s=json.load(open(sys.argv[1])); print('particles_%06d.h5' % (s['frames']-1))" \
         "$out/runs/prepare_bed_1e4/summary.json")
  cp "$out/runs/prepare_bed_1e4/$last" "$pack"
fi

csv="$out/dem_throughput.csv"
[ -f "$csv" ] || echo "date,machine,backend,threads,n_particles,steps,particle_steps_per_second,bytes_per_particle,neighbor_s,contact_s,integrate_s,force_list,command" > "$csv"
machine="$(nproc)x $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ *//; s/,/ /g')"
for n in $sizes; do
  cmd="$shoal run perf/scenes/dense_bed_$n.toml --out $out/runs/dense_bed_$n -q ${SHOAL_BENCH_ARGS:-}"
  echo "[bench] $cmd"
  $cmd
  "$py" - "$out/runs/dense_bed_$n/summary.json" "$machine" "$cmd" >> "$csv" <<'PY'
import datetime, json, sys
s = json.load(open(sys.argv[1]))
t = s["time_split_s"]
print(",".join(str(v) for v in [datetime.datetime.now().isoformat(timespec="minutes"), sys.argv[2], s["backend"], s["threads"],
      s["n_particles"], s["steps"], "%.4g" % s["particle_steps_per_second"], "%.1f" % s["bytes_per_particle"],
      "%.3f" % t["neighbor"], "%.3f" % t["contact"], "%.3f" % t["integrate"], s["force_list"], sys.argv[3]]))
print("[bench] %d grains: %.3g particle-steps/s, %.0f B/particle" % (s["n_particles"], s["particle_steps_per_second"],
      s["bytes_per_particle"]), file=sys.stderr)
PY
done
echo "[bench] results appended to $csv"
