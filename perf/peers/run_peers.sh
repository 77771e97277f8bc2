#!/usr/bin/env bash
# shoal beside LIGGGHTS 3.8 (Debian `liggghts`) and LAMMPS (Debian `lammps`, pair_style granular)
# on the same settled bed, contact law and step,
# alternating in the same minutes (a virtual machine drifts by tens of percent):
#   perf/peers/run_peers.sh ROUNDS [SIZE] [SHOAL]
# SIZE 1e4 or 1e5 (default): perf/scenes/dense_bed_SIZE.toml's bed (the 1e4 packing of
# perf/run_benchmarks.sh, tiled 1 or 10 times along x), 400 steps of 2e-6 s, shoal with
# contact.damping = "tsuji" (the peers' damping from e; perf/peers/bed.liggghts, bed.lammps). One
# line per round: particle-steps/s in 1e6 of LIGGGHTS, LAMMPS and shoal on 1 core (1 process, 1
# thread), the same on 2 cores (the peers on 2 processes, processors 2 1 1: slabs along x;
# shoal on 2 threads), and the ratios shoal / LIGGGHTS and shoal / LAMMPS at 1 and 2 cores.
# Before the rounds, the physics check: mean coordination and kinetic energy after the 400 steps.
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
peer() {  # liggghts|lmp processes -> particle-steps/s
  local code=$1 np=$2 grid="1 1 1" input=perf/peers/bed.liggghts
  [ "$code" = lmp ] && input=perf/peers/bed.lammps
  [ "$np" -gt 1 ] && grid="$np 1 1"
  sed "s/^processors .*/processors      $grid/" "$input" > "$out/in.$code"
  OMP_NUM_THREADS=1 mpirun --oversubscribe --bind-to core -np "$np" "$code" -in "$out/in.$code" -var DATA "$out/bed.data" \
    -var LX "$lx" -var LY 0.06 -var LZ 0.025 -var STEPS 400 -log "$out/$code$np.log" -echo none -screen none
  "$py" - "$out/$code$np.log" <<'PY'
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
peer liggghts 1 > /dev/null
peer lmp 1 > /dev/null
sh 1 > /dev/null
"$py" - "$out/liggghts1.log" "$out/lmp1.log" "$out/s1/summary.json" <<'PY'
import json, re, sys
def last(path):
    rows = [l.split() for l in open(path).read().splitlines() if re.match(r"^\s+\d+\s+\d+\s", l)]
    n = int(rows[-1][1])
    return float(rows[-1][4]) / n, float(rows[-1][2]) + float(rows[-1][3])
(cl, kl), (cm, km) = last(sys.argv[1]), last(sys.argv[2])
s = json.load(open(sys.argv[3]))["final"]
print("# physics after 400 steps: mean coordination LIGGGHTS %.4f, LAMMPS %.4f, shoal %.4f; kinetic energy "
      "%.3g, %.3g, %.3g J (shoal's elastic energy %.3g J)" % (cl, cm, s["coordination"], kl, km,
                                                             s["kinetic_energy_J"], s["potential_elastic_J"]))
PY
echo "# LIGGGHTS_1 LAMMPS_1 shoal_1 LIGGGHTS_2 LAMMPS_2 shoal_2 (1e6 particle-steps/s) shoal/LIGGGHTS_1 shoal/LAMMPS_1 shoal/LIGGGHTS_2 shoal/LAMMPS_2"
for _ in $(seq "$rounds"); do
  a=$(peer liggghts 1); b=$(peer lmp 1); c=$(sh 1); d=$(peer liggghts 2); e=$(peer lmp 2); f=$(sh 2)
  "$py" -c "import sys; a,b,c,d,e,f=map(float,sys.argv[1:]); print('%.3f %.3f %.3f %.3f %.3f %.3f %.2f %.2f %.2f %.2f' % (a/1e6,b/1e6,c/1e6,d/1e6,e/1e6,f/1e6,c/a,c/b,f/d,f/e))" "$a" "$b" "$c" "$d" "$e" "$f"
done
