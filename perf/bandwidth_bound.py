#!/usr/bin/env python3
"""The memory-bandwidth bound of a dry DEM run: the fewest bytes its passes must move per
particle-step, from the data layout and the list size, against a STREAM triad rate.

    perf/bandwidth_bound.py SUMMARY.json STREAM_GBPS [SUMMARY.json STREAM_GBPS ...]

SUMMARY.json is a `shoal run`'s summary (its particle_steps_per_second, neighbor_entries,
n_particles, walls, steps, neighbor_rebuilds, particle_reorders, force_list); STREAM_GBPS the
`build/perf/stream_triad` rate of the same backend and thread count. Prints, per run, the bytes
of each pass per particle-step, the bound (STREAM rate / bytes) and the achieved fraction of it.

The count (docs/performance.md, "Fractions of the hardware limit"): every array a pass touches
is read from memory once and every array it writes is written once (STREAM's convention: no
write-allocate); what a pass reads of a partner grain (its position, velocities, radius, the
reaction on its force) is taken to come from cache, so this is a lower bound of the traffic and
the fraction an upper bound of the efficiency. Doubles are 8 bytes, the springs and build
positions floats (4), list entries and flags ints (4).
  kick-drift, per grain: reads x, v, w, f, t (5 x 24), radius (8), the build position (12);
    writes x, v, w (72): 212 bytes.
  walls and gravity, per grain: reads x, v, w, radius (80), the touch and near-wall flags (8);
    writes f, t (48) and the touch flags (4): 140 bytes (the wall springs of grains in contact
    with a wall are left out: a few percent of the grains).
  contacts, per list row: the row offset (4), the grain's x, v, w, radius (80), its f and t read
    and written (96): 180 bytes; per list entry: the partner index (4) and the spring read and
    written (24): 28 bytes. A full list holds each pair twice, a half list once.
  list builds, per grain and build (amortised over the steps between builds): binning reads x
    (24) and writes the cell index (4) and the cell list (4); the count and the fill passes read
    x, radius, id (40) twice; the entries are written (4 + 12) and the old springs found and read
    (28): 112 bytes + 44 per entry; a reorder moves every per-grain array (read and write of the
    state, 2 x 136 bytes) and the build positions.
"""

import json
import sys

KICK_DRIFT = 212
WALLS = 140
ROW = 180
ENTRY = 28
BUILD_GRAIN = 112
BUILD_ENTRY = 44
REORDER_GRAIN = 2 * 136


def bound(summary, stream_gbps):
    n = summary["n_particles"]
    entries_per_grain = summary["neighbor_entries"] / n
    steps = max(1, summary.get("steps_this_run", summary["steps"]))
    builds_per_step = summary["neighbor_rebuilds"] / steps
    reorders_per_step = summary.get("particle_reorders", 0) / steps
    passes = {
        "kick_drift": KICK_DRIFT,
        "walls": WALLS,
        "contacts": ROW + ENTRY * entries_per_grain,
        "builds": builds_per_step * (BUILD_GRAIN + BUILD_ENTRY * entries_per_grain) + reorders_per_step * REORDER_GRAIN,
    }
    total = sum(passes.values())
    limit = stream_gbps * 1e9 / total  # particle-steps/s at the STREAM rate
    achieved = summary["particle_steps_per_second"]
    return passes, total, entries_per_grain, limit, achieved


def main():
    args = sys.argv[1:]
    if len(args) < 2 or len(args) % 2:
        sys.stderr.write(__doc__)
        return 2
    print("| run | grains | backend x threads | list entries per grain | bytes per particle-step (kick-drift / walls / "
          "contacts / builds) | STREAM [GB/s] | bound [1e6 particle-steps/s] | achieved | fraction |")
    print("|---|---|---|---|---|---|---|---|---|")
    for path, rate in zip(args[::2], args[1::2]):
        s = json.load(open(path))
        passes, total, epg, limit, achieved = bound(s, float(rate))
        print("| %s | %d | %s x %s | %.2f (%s list) | %.0f (%.0f / %.0f / %.0f / %.0f) | %.1f | %.1f | %.2f | **%.0f%%** |" % (
            s.get("scene", path), s["n_particles"], s.get("backend", "?"), s.get("threads", "?"), epg, s["force_list"],
            total, passes["kick_drift"], passes["walls"], passes["contacts"], passes["builds"], float(rate), limit / 1e6,
            achieved / 1e6, 100 * achieved / limit))
    return 0


if __name__ == "__main__":
    sys.exit(main())
