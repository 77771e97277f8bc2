#!/usr/bin/env bash
# Alternates perf_poisson builds so that they are compared in the same minutes (the VM's
# speed drifts by tens of percent), then prints, per build and grid, the median and range of
# solve_in_sweeps and the median solve time over the rounds.
#   perf/ab_poisson.sh ROUNDS PERF_POISSON_A [PERF_POISSON_B ...]
# SIZES (default "32 64 128") and OMP_NUM_THREADS (default 2) apply. A build of another
# commit: build it in a separate build folder and pass its perf/perf_poisson.
set -euo pipefail
[ $# -ge 2 ] || { echo "usage: perf/ab_poisson.sh ROUNDS PERF_POISSON_A [PERF_POISSON_B ...]" >&2; exit 2; }
rounds=$1
shift
py=/usr/bin/python3; [ -x "$py" ] || py=python3
out=$(mktemp /tmp/shoal-ab-poisson.XXXXXX)
trap 'rm -f "$out"' EXIT
for _ in $(seq "$rounds"); do
  for b in "$@"; do
    # shellcheck disable=SC2086
    OMP_NUM_THREADS=${OMP_NUM_THREADS:-2} "$b" ${SIZES:-32 64 128} | tail -n +2 | sed "s|^|$b,|" >> "$out"
  done
done
"$py" - "$out" <<'PY'
import collections, statistics, sys
ratio, solve, its = collections.defaultdict(list), collections.defaultdict(list), {}
for line in open(sys.argv[1]):
    f = line.strip().split(",")
    key = (f[0], int(f[3]))
    ratio[key].append(float(f[10])); solve[key].append(float(f[8])); its[key] = f[6]
print("build,n,iterations,solve_in_sweeps_median,min,max,solve_s_median")
for key in sorted(ratio):
    r = ratio[key]
    print("%s,%d,%s,%.1f,%.1f,%.1f,%.5f" % (key[0], key[1], its[key], statistics.median(r), min(r), max(r), statistics.median(solve[key])))
PY
