#!/usr/bin/env python3
"""Bulk packing fraction of a collapsing column's back region, frame by frame.

    /usr/bin/python3 tools/column_packing.py RUN_DIR [RUN_DIR ...] [--x-max 0.4] [--margin 3]
        [--below-top 5] [--plot OUT.png]

Reads RUN_DIR/particles_*.h5 and RUN_DIR/scene.resolved.toml (column length L_i, the
reference diameter d, flow axis x, up axis y, width along z). The region: from `margin` d off
the back wall (x = 0) to `x-max` L_i, `margin` d off the floor and the side walls, up to
`below-top` d under the region's top surface (the 99.5th percentile of the grains' heights
there). Far behind the gate this part of the column does not flow in the first tenths of a
second, so its packing fraction shows whether the column compacts or dilates as a whole
(the study's loose column keeps a porosity of 0.54-0.56, its dense one dilates). Prints
run, time, the top of the region in d and the packing fraction (grain volume with centres
inside over the region's volume); --plot charts the packing fraction against time, one line
per run.
"""
import argparse
import glob
import os
import sys
import tomllib

import h5py
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from plot_timeseries import length_in_metres  # noqa: E402  (a resolved scene's "N d" lengths)


def column_series(run, x_max, margin, below_top):
    """[(time, top, phi)] of one run's frames."""
    with open(os.path.join(run, "scene.resolved.toml"), "rb") as f:
        scene = tomllib.load(f)
    frames = sorted(glob.glob(os.path.join(run, "particles_*.h5")))
    if not frames:
        sys.exit(f"column_packing: no particles_*.h5 in {run}")
    d = scene.get("scene", {}).get("reference_diameter")
    if d is None:  # a scene in metres: the first frame's mean diameter
        with h5py.File(frames[0], "r") as h:
            d = 2.0 * float(np.mean(h["radius"][:]))
    d = float(d)
    runout = scene["runout"]
    if (runout.get("flow_axis", "x"), runout.get("up_axis", "y")) != ("x", "y"):
        sys.exit("column_packing: expects runout.flow_axis = \"x\" and up_axis = \"y\" (width along z)")
    li = length_in_metres(runout["column_length"], scene)
    lo = [length_in_metres(v, scene) for v in scene["domain"]["lo"]]
    hi = [length_in_metres(v, scene) for v in scene["domain"]["hi"]]
    x0 = length_in_metres(runout.get("origin", lo[0]), scene)  # the back wall
    m = margin * d
    series = []
    for path in frames:
        with h5py.File(path, "r") as h:
            x, r, t = h["position"][:], h["radius"][:], float(h.attrs["time"])
        x = x - np.array([x0, lo[1], lo[2]])
        width = hi[2] - lo[2]
        inside = (x[:, 0] > m) & (x[:, 0] < x_max * li) & (x[:, 2] > m) & (x[:, 2] < width - m)
        if not inside.any():
            continue
        top = np.percentile(x[inside, 1], 99.5)  # above the floor
        y1 = top - below_top * d
        sel = inside & (x[:, 1] > m) & (x[:, 1] < y1)
        volume = (x_max * li - m) * (y1 - m) * (width - 2 * m)
        if volume <= 0:
            continue
        series.append((t, top / d, (4.0 / 3.0 * np.pi * r[sel] ** 3).sum() / volume))
    return series


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("runs", nargs="+")
    ap.add_argument("--x-max", type=float, default=0.4, help="region's far end, in L_i (default 0.4)")
    ap.add_argument("--margin", type=float, default=3.0, help="distance from the walls and floor, in d")
    ap.add_argument("--below-top", type=float, default=5.0, help="distance under the surface, in d")
    ap.add_argument("--plot", help="write a PNG of packing fraction vs time")
    a = ap.parse_args()
    print("run,time_s,top_d,packing_fraction")
    all_series = {}
    for run in a.runs:
        name = os.path.normpath(run)
        all_series[name] = column_series(run, a.x_max, a.margin, a.below_top)
        for t, top, phi in all_series[name]:
            print(f"{name},{t:.4f},{top:.2f},{phi:.4f}")
    if a.plot:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        fig, ax = plt.subplots(figsize=(5, 3.2))
        for name, series in all_series.items():
            ax.plot([s[0] for s in series], [s[2] for s in series], "o-", ms=3, label=name)
        ax.set_xlabel("t [s]")
        ax.set_ylabel(f"packing fraction, x < {a.x_max:g} L_i")
        ax.grid(alpha=0.3)
        ax.legend()
        fig.tight_layout()
        fig.savefig(a.plot, dpi=130)
        print(f"column_packing: {a.plot}", file=sys.stderr)


if __name__ == "__main__":
    main()
