#!/usr/bin/env python3
"""A collapse's front under every definition, at chosen times after the gate and at the end.

Commands (the front tables of docs/validation.md, "Full geometry" and "Fronts under every
definition"; no figure):
    /usr/bin/python3 studies/front_thresholds.py results/dry_dense results/dry_loose
    /usr/bin/python3 studies/front_thresholds.py --csv --after 0.4 -- results/q/*/

usage: /usr/bin/python3 studies/front_thresholds.py [--csv] [--after T [T ...] --] RUN [RUN ...]

Each RUN is a results folder of a scene with [runout] (summary.json, scene.resolved.toml,
particles_*.h5). For the last frame and, with --after, the frame nearest each time T after the
gate opened, it reports, as L_f/L_i from the back wall (the origin of the study's L_f/L_i) and as
the distance past the gate in metres (L_f - L_i: the origin of the study's Fig. 3 runouts at 0.4 s,
docs/validation.md):
  * the deposit front of shoal's rule (shoal_post.deposit, the port of DemSystem::deposit_profile)
    at thickness thresholds 0.1, 0.25, 0.5, 0.75, 1 and 2 mean diameters, raw bins and the
    scene's median filter;
  * x95, x99 and x99.9 of the grain volume;
  * the furthest grain (its far edge);
  * the far edge of the largest connected cluster (grains joined when their gap is under
    0.1 mean diameters, so a flowing layer with momentary gaps stays one body).
"""
import argparse
import os
import sys

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "python"))
from shoal_post.deposit import Rule, volume_quantile  # noqa: E402
from shoal_post.results import read_particles  # noqa: E402

THRESHOLDS_D = (0.1, 0.25, 0.5, 0.75, 1.0, 2.0)
CLUSTER_GAP_D = 0.1


def largest_cluster_front(x, r, flow, gap):
    """The far edge (x + r along flow) of the largest connected cluster of grains."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial import cKDTree

    pairs = cKDTree(x).query_pairs(2.0 * float(r.max()) + gap, output_type="ndarray")
    if len(pairs):
        dist = np.linalg.norm(x[pairs[:, 0]] - x[pairs[:, 1]], axis=1)
        pairs = pairs[dist < r[pairs[:, 0]] + r[pairs[:, 1]] + gap]
    n = len(r)
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n)) if len(pairs) else \
        coo_matrix((n, n))
    _, label = connected_components(graph, directed=False)
    biggest = np.argmax(np.bincount(label))
    sel = label == biggest
    return float((x[sel, flow] + r[sel]).max()), int(sel.sum())


def fronts(rule, frame):
    """{name: front position along the flow axis [m]} of one frame, and its time."""
    g, t = read_particles(frame, "position", "radius")
    x, r = g["position"], g["radius"]
    d = 2 * r.mean()
    out = {}
    for bins in (1, rule.median_bins):
        for k in THRESHOLDS_D:
            out["%g d%s" % (k, "" if bins == 1 else " median")] = rule.front(x, r, k * d, bins)
    for q in (0.95, 0.99, 0.999):
        out["x%g" % (100 * q)] = volume_quantile(x, r, q, rule.flow)
    out["furthest grain"] = float((x[:, rule.flow] + r).max())
    out["largest cluster"], size = largest_cluster_front(x, r, rule.flow, CLUSTER_GAP_D * d)
    return out, t, size / len(r)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("runs", nargs="+", metavar="RUN")
    ap.add_argument("--after", type=float, nargs="+", default=[], help="times after the gate [s]")
    ap.add_argument("--csv", action="store_true", help="one CSV row per run, time and definition")
    a = ap.parse_args()
    if a.csv:
        print("run,time_s,after_gate_s,definition,Lf_over_Li,past_gate_m")
    for run in a.runs:
        rule = Rule(run)
        results = rule.results
        t_gate = results.gate_time()
        frames = [(None, results.last_frame())]
        for dt in a.after:
            path = results.nearest_frame("particles", t_gate + dt)
            frames.insert(-1, (dt, path))
        origin_gate = rule.origin + rule.column_length
        for dt, frame in frames:
            out, t, cluster_share = fronts(rule, frame)
            if a.csv:
                for name, f in out.items():
                    print("%s,%.4f,%.4f,%s,%.3f,%.4f" % (os.path.normpath(run), t, t - t_gate, name, rule.runout(f),
                                                          f - origin_gate))
                continue
            print("%s, t = %.3f s (%.3f s after the gate), largest cluster %.0f%% of the grains:"
                  % (os.path.normpath(run), t, t - t_gate, 100 * cluster_share))
            for name, f in out.items():
                print("  %-16s L_f/L_i %.2f   past the gate %.4f m" % (name, rule.runout(f), f - origin_gate))
    return 0


if __name__ == "__main__":
    sys.exit(main())
