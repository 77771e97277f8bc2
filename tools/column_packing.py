#!/usr/bin/env python3
"""Bulk packing fraction of a collapsing column's back region, frame by frame.

    /usr/bin/python3 tools/column_packing.py RUN_DIR [--x-max 0.4] [--margin 3] [--below-top 5]

Reads RUN_DIR/particles_*.h5 and RUN_DIR/scene.resolved.toml (column length L_i, the
reference diameter d, flow axis x, up axis y, width along z). The region: from `margin` d off
the back wall (x = 0) to `x-max` L_i, `margin` d off the floor and the side walls, up to
`below-top` d under the region's top surface (the 99.5th percentile of the grains' heights
there). Far behind the gate this part of the column does not flow in the first tenths of a
second, so its packing fraction shows whether the column compacts or dilates as a whole
(the study's loose column keeps a porosity of 0.54-0.56, its dense one dilates). Prints
time, the top of the region in d and the packing fraction (grain volume with centres inside
over the region's volume).
"""
import argparse
import glob
import os
import sys
import tomllib

import h5py
import numpy as np


def length(value, d):
    """A scene length: a number in m or a string "<x> d"."""
    if isinstance(value, str):
        number, unit = value.split()
        if unit != "d":
            raise ValueError(f"unknown length unit in {value!r}")
        return float(number) * d
    return float(value)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("run")
    ap.add_argument("--x-max", type=float, default=0.4, help="region's far end, in L_i (default 0.4)")
    ap.add_argument("--margin", type=float, default=3.0, help="distance from the walls and floor, in d")
    ap.add_argument("--below-top", type=float, default=5.0, help="distance under the surface, in d")
    a = ap.parse_args()
    with open(os.path.join(a.run, "scene.resolved.toml"), "rb") as f:
        scene = tomllib.load(f)
    d = float(scene["scene"]["reference_diameter"])
    li = length(scene["runout"]["column_length"], d)
    width = length(scene["domain"]["hi"][2], d) - length(scene["domain"]["lo"][2], d)
    frames = sorted(glob.glob(os.path.join(a.run, "particles_*.h5")))
    if not frames:
        sys.exit(f"column_packing: no particles_*.h5 in {a.run}")
    m = a.margin * d
    print("time_s,top_d,packing_fraction")
    for path in frames:
        with h5py.File(path, "r") as h:
            x, r, t = h["position"][:], h["radius"][:], float(h.attrs["time"])
        inside = (x[:, 0] > m) & (x[:, 0] < a.x_max * li) & (x[:, 2] > m) & (x[:, 2] < width - m)
        if not inside.any():
            continue
        top = np.percentile(x[inside, 1], 99.5)
        y1 = top - a.below_top * d
        sel = inside & (x[:, 1] > m) & (x[:, 1] < y1)
        volume = (a.x_max * li - m) * (y1 - m) * (width - 2 * m)
        if volume <= 0:
            continue
        phi = (4.0 / 3.0 * np.pi * r[sel] ** 3).sum() / volume
        print(f"{t:.4f},{top / d:.2f},{phi:.4f}")


if __name__ == "__main__":
    main()
