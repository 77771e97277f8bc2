#!/usr/bin/env bash
# shoal beside LIGGGHTS 3.8 (Debian `liggghts`) on the same settled bed, contact law and step,
# alternating in the same minutes (a virtual machine drifts by tens of percent):
#   perf/peers/run_peers.sh ROUNDS [SIZE] [SHOAL]
# SIZE 1e4 or 1e5 (default): perf/scenes/dense_bed_SIZE.toml's bed (the 1e4 packing of
# perf/run_benchmarks.sh, tiled 1 or 10 times along x), 400 steps of 2e-6 s, shoal with
# contact.damping = "tsuji" (LIGGGHTS's damping from e). One line per round: particle-steps/s in
# 1e6 of LIGGGHTS on 1 process, shoal on 1 thread, LIGGGHTS on 2 processes (processors 2 1 1,
# slabs along x), shoal on 2 threads, and the ratios shoal / LIGGGHTS at 1 and 2 cores. Before
# the rounds, the physics check: mean coordination after the 400 steps of both codes.
set -euo pipefail
[ $# -ge 1 ] || { echo "usage: perf/peers/run_peers.sh ROUNDS [1e4|1e5] [SHOAL]" >&2; exit 2; }
rounds=$1
size=${2:-1e5}
shoal=$(realpath "${3:-build/shoal}")
cd "$(dirname "$0")/../.."
command -v liggghts > /dev/null || { echo "run_peers: liggghts not installed (apt-get install liggghts)" >&2; exit 2; }
py=/usr/bin/python3; [ -x "$py" ] || py=python3
pack=perf/results/packings/bed_1e4.h5
[ -f "$pack" ] || { echo "run_peers: $pack missing: run perf/run_benchmarks.sh 1e4 first" >&2; exit 2; }
case "$size" in
  1e4) tile=1 ;;
  1e5) tile=10 ;;
  *) echo "run_peers: SIZE is 1e4 or 1e5" >&2; exit 2 ;;
esac
lx=$("$py" -c "print(0.025 * $tile)")
out=$(mktemp -d /tmp/shoal-peers.XXXXXX)
trap 'rm -rf "$out"' EXIT
[ "$(id -u)" = 0 ] && export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
"$py" perf/peers/export_packing.py "$pack" "$out/bed.data" --box "$lx" 0.06 0.025 --tile "$tile" 1 1 \
  --period 0.025 0.06 0.025 2> /dev/null
scene=perf/scenes/dense_bed_$size.toml
sargs=(--set 'contact.damping="tsuji"' --set time.t_end=0.0008 -q)
lig() {  # processes -> particle-steps/s
  local np=$1 grid="1 1 1"
  [ "$np" -gt 1 ] && grid="$np 1 1"
  sed "s/^processors .*/processors      $grid/" perf/peers/bed.liggghts > "$out/in.bed"
  OMP_NUM_THREADS=1 mpirun --oversubscribe --bind-to core -np "$np" liggghts -in "$out/in.bed" -var DATA "$out/bed.data" \
    -var LX "$lx" -var LY 0.06 -var LZ 0.025 -var STEPS 400 -log "$out/lig$np.log" -echo none -screen none
  "$py" - "$out/lig$np.log" <<'PY'
import re, sys
text = open(sys.argv[1]).read()
m = re.search(r"Loop time of ([0-9.eE+-]+) on \d+ procs for (\d+) steps with (\d+) atoms", text)
print(int(m.group(3)) * int(m.group(2)) / float(m.group(1)))
PY
}
sh() {  # threads -> particle-steps/s
  OMP_NUM_THREADS=$1 "$shoal" run "$scene" --out "$out/s$1" "${sargs[@]}" > /dev/null
  "$py" -c "import json,sys; print(json.load(open(sys.argv[1]))['particle_steps_per_second'])" "$out/s$1/summary.json"
}
lig 1 > /dev/null
sh 1 > /dev/null
"$py" - "$out/lig1.log" "$out/s1/summary.json" <<'PY'
import json, re, sys
text = open(sys.argv[1]).read()
rows = [l.split() for l in text.splitlines() if re.match(r"^\s+\d+\s+\d+\s", l)]
n, cn = int(rows[-1][1]), float(rows[-1][4])
s = json.load(open(sys.argv[2]))
print("# physics after 400 steps: mean coordination LIGGGHTS %.4f, shoal %.4f (grain-grain contacts x 2 / grains);"
      " kinetic energy LIGGGHTS %.3g J, shoal %.3g J, shoal's elastic energy %.3g J" % (
          cn / n, s["final"]["coordination"], float(rows[-1][2]) + float(rows[-1][3]),
          s["final"]["kinetic_energy_J"], s["final"]["potential_elastic_J"]))
PY
echo "# LIGGGHTS_1p shoal_1t LIGGGHTS_2p shoal_2t shoal/LIGGGHTS_1core shoal/LIGGGHTS_2cores (1e6 particle-steps/s)"
for _ in $(seq "$rounds"); do
  a=$(lig 1); b=$(sh 1); c=$(lig 2); d=$(sh 2)
  "$py" -c "import sys; a,b,c,d=map(float,sys.argv[1:]); print('%.3f %.3f %.3f %.3f %.2f %.2f' % (a/1e6,b/1e6,c/1e6,d/1e6,b/a,d/c))" "$a" "$b" "$c" "$d"
done
