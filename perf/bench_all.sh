#!/usr/bin/env bash
# `make bench`: the benchmarks that fit this machine in about ten minutes, one results table.
#   perf/bench_all.sh [BUILD_DIR] [OUT_DIR]     (defaults: build, perf/results/bench)
# Runs, each once, in this order: the STREAM triad on 1 and 2 threads; the settled beds of
# 10^4, 10^5 and 10^6 grains at rest (perf/scenes/dense_bed_*.toml) on 2 threads and the 10^5
# bed on 1; the study-size dry dense column flowing (its first 0.03 s after the gate, 84 517
# grains, list rebuilds every ~0.3 ms) on 2 threads; where MPI is built, the 10^5 bed on 2
# processes x 1 thread; where LIGGGHTS and LAMMPS are installed, one round of
# perf/peers/run_peers.sh on the 10^5 bed. Writes OUT_DIR/bench.csv, bench.md (the table, with
# each row's fraction of the bandwidth bound from perf/bandwidth_bound.py) and bench.png
# (throughput against grain count; shoal against the peers). One run per row: on a VM the
# scatter between runs is +-5-25% (docs/performance.md); compare rows of one invocation.
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build}
out=${2:-perf/results/bench}
shoal=$(realpath "$build/shoal")
py=/usr/bin/python3; [ -x "$py" ] || py=python3
[ "$(id -u)" = 0 ] && export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
mkdir -p "$out/runs"
rm -f "$out/rows.jsonl"
cmake --build "$build" --target stream_triad -j "$(nproc)" > /dev/null

echo "[bench] STREAM triad"
for t in 1 2; do
  OMP_NUM_THREADS=$t "$build/perf/stream_triad" | tail -1 > "$out/stream_$t.csv"
done
stream() { "$py" -c "import sys; print(sys.argv[1].split(',')[3])" "$(cat "$out/stream_$1.csv")"; }

# The settled 10^4 bed the bed scenes tile (perf/run_benchmarks.sh prepares it once).
[ -f perf/results/packings/bed_1e4.h5 ] || bash perf/run_benchmarks.sh "$build" 1e4 > /dev/null

row() {  # NAME THREADS PROCESSES SUMMARY
  "$py" - "$@" "$(stream $(( $2 * $3 )))" >> "$out/rows.jsonl" <<'PY'
import json, sys
sys.path.insert(0, "perf")
from bandwidth_bound import bound
name, threads, procs, path, rate = sys.argv[1:6]
s = json.load(open(path))
passes, total, epg, limit, achieved = bound(s, float(rate))
t = s["time_split_s"]
print(json.dumps(dict(name=name, grains=s["n_particles"], backend=s["backend"], threads=int(threads), processes=int(procs),
                      mps=achieved / 1e6, bytes_per_particle=s["bytes_per_particle"], neighbor_s=t["neighbor"],
                      contact_s=t["contact"], integrate_s=t["integrate"], builds=s["neighbor_rebuilds"], steps=s["steps"],
                      bytes_per_particle_step=total, stream_gbps=float(rate), bound_mps=limit / 1e6,
                      bound_fraction=achieved / limit, commit=s.get("git_commit", ""))))
PY
  tail -1 "$out/rows.jsonl" | "$py" -c "import json,sys; r=json.loads(sys.stdin.read()); print('[bench] %-28s %8d grains %2d x %d: %7.2f 1e6 particle-steps/s, %3.0f%% of the bandwidth bound' % (r['name'], r['grains'], r['processes'], r['threads'], r['mps'], 100 * r['bound_fraction']))"
}

for n in 1e4 1e5 1e6; do
  OMP_NUM_THREADS=2 "$shoal" run "perf/scenes/dense_bed_$n.toml" --out "$out/runs/bed_$n" -q > /dev/null
  row "bed $n at rest" 2 1 "$out/runs/bed_$n/summary.json"
done
OMP_NUM_THREADS=1 "$shoal" run perf/scenes/dense_bed_1e5.toml --out "$out/runs/bed_1e5_t1" -q > /dev/null
row "bed 1e5 at rest" 1 1 "$out/runs/bed_1e5_t1/summary.json"
OMP_NUM_THREADS=2 "$shoal" run cases/column_collapse/dry_dense.toml --out "$out/runs/flowing" -q \
  --set particles.from=packings/dense.h5 --set time.t_end=0.03 --set output.interval=0 > /dev/null
row "dry dense column flowing" 2 1 "$out/runs/flowing/summary.json"
if "$shoal" info | grep -q '"ranks"' && command -v mpirun > /dev/null; then
  OMP_NUM_THREADS=1 mpirun --oversubscribe --bind-to core -np 2 "$shoal" run perf/scenes/dense_bed_1e5.toml \
    --out "$out/runs/bed_1e5_np2" -q > /dev/null
  row "bed 1e5 at rest" 1 2 "$out/runs/bed_1e5_np2/summary.json"
fi
peers=""
if command -v liggghts > /dev/null && command -v lmp > /dev/null; then
  echo "[bench] peers (one round of perf/peers/run_peers.sh on the 1e5 bed)"
  bash perf/peers/run_peers.sh 1 1e5 "$shoal" | tee "$out/peers.txt"
  peers="$out/peers.txt"
else
  echo "[bench] LIGGGHTS/LAMMPS not installed (apt-get install liggghts lammps): no peer rows"
fi

"$py" - "$out" "$peers" <<'PY'
import csv, json, os, subprocess, sys
out, peers = sys.argv[1], sys.argv[2]
rows = [json.loads(l) for l in open(os.path.join(out, "rows.jsonl"))]
machine = "%s x %s" % (os.cpu_count(), next(l.split(":", 1)[1].strip() for l in open("/proc/cpuinfo") if l.startswith("model name")))
date = subprocess.run(["date", "-u", "+%Y-%m-%d %H:%M UTC"], capture_output=True, text=True).stdout.strip()
keys = list(rows[0].keys())
with open(os.path.join(out, "bench.csv"), "w", newline="") as f:
    w = csv.DictWriter(f, fieldnames=["date", "machine"] + keys)
    w.writeheader()
    for r in rows:
        w.writerow(dict(r, date=date, machine=machine))
peer_rows = []
if peers:
    for line in open(peers):
        if line.startswith("#") or not line.strip():
            continue
        v = line.split()
        try:
            peer_rows.append([float(x) for x in v[:6]])
        except ValueError:
            pass
with open(os.path.join(out, "bench.md"), "w") as f:
    f.write("`make bench` (perf/bench_all.sh), %s, %s, commit %s; one run per row.\n\n" % (date, machine, rows[0]["commit"]))
    f.write("| run | grains | processes x threads | 10^6 particle-steps/s | neighbour / contact / integrate [s] | list builds / steps | "
            "B/particle | B moved per particle-step (lower bound) | STREAM [GB/s] | bandwidth bound [10^6 /s] | fraction |\n")
    f.write("|---|---|---|---|---|---|---|---|---|---|---|\n")
    for r in rows:
        f.write("| %s | %d | %d x %d | %.2f | %.2f / %.2f / %.2f | %d / %d | %.0f | %.0f | %.1f | %.1f | %.0f%% |\n" % (
            r["name"], r["grains"], r["processes"], r["threads"], r["mps"], r["neighbor_s"], r["contact_s"], r["integrate_s"],
            r["builds"], r["steps"], r["bytes_per_particle"], r["bytes_per_particle_step"], r["stream_gbps"], r["bound_mps"],
            100 * r["bound_fraction"]))
    if peer_rows:
        f.write("\nPeers, the 10^5 bed (perf/peers/run_peers.sh 1 1e5): 10^6 particle-steps/s\n\n")
        f.write("| cores | LIGGGHTS | LAMMPS | shoal |\n|---|---|---|---|\n")
        p = peer_rows[-1]
        f.write("| 1 | %.2f | %.2f | %.2f |\n| 2 | %.2f | %.2f | %.2f |\n" % tuple(p[:6]))
try:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
except ImportError:
    print("[bench] no matplotlib: no chart")
    sys.exit(0)
fig, axes = plt.subplots(1, 2 if peer_rows else 1, figsize=(11 if peer_rows else 6, 4.2))
ax = axes[0] if peer_rows else axes
rest = [r for r in rows if r["name"].startswith("bed") and r["threads"] == 2 and r["processes"] == 1]
ax.semilogx([r["grains"] for r in rest], [r["mps"] for r in rest], "o-", label="bed at rest, 2 threads")
ax.semilogx([r["grains"] for r in rest], [r["bound_mps"] for r in rest], "k--", lw=0.8, label="bandwidth bound (2 threads)")
for r in rows:
    if r not in rest:
        ax.semilogx([r["grains"]], [r["mps"]], "s", label="%s, %d x %d" % (r["name"], r["processes"], r["threads"]))
ax.set_xlabel("grains")
ax.set_ylabel("10^6 particle-steps/s")
ax.set_ylim(bottom=0)
ax.legend(fontsize=7)
ax.set_title("shoal throughput (%s)" % rows[0]["backend"], fontsize=9)
if peer_rows:
    p = peer_rows[-1]
    ax2 = axes[1]
    xs = [0, 1]
    for k, (name, off) in enumerate((("LIGGGHTS", -0.25), ("LAMMPS", 0), ("shoal", 0.25))):
        ax2.bar([x + off for x in xs], [p[k], p[3 + k]], width=0.25, label=name)
    ax2.set_xticks(xs, ["1 core", "2 cores"])
    ax2.set_ylabel("10^6 particle-steps/s")
    ax2.set_title("the 10^5 bed, same law and step", fontsize=9)
    ax2.legend(fontsize=8)
fig.suptitle("%s, %s" % (machine, date), fontsize=8)
fig.tight_layout()
fig.savefig(os.path.join(out, "bench.png"), dpi=110)
print("[bench] wrote %s/bench.csv, bench.md, bench.png" % out)
PY
