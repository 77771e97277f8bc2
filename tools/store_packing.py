#!/usr/bin/env python3
"""Store a finished preparation's packing compactly, for committing to the repository.

A study-size preparation costs hours (docs/validation.md, "Full geometry"), and a new
checkout has no results/. This keeps what a collapse scene reads from a packing file
(/position, /radius, /id: src/dem/packing.cpp, read_packing) at full precision, gzip-
compressed, with the preparation's summary figures as attributes; velocities are left
out (a packing at rest: the collapse scenes start from zero velocity).

    /usr/bin/python3 tools/store_packing.py results/prepare_dense \
        cases/column_collapse/packings/dense.h5

tools/full_geometry.sh seeds results/prepare_<kind>/ from
cases/column_collapse/packings/<kind>.h5 when no preparation has run there.
"""
import argparse
import json
import os
import sys

import h5py
import numpy as np


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("prepared", help="a preparation's output folder (packing.h5, summary.json)")
    ap.add_argument("stored", help="the compact packing file to write")
    a = ap.parse_args()
    src = os.path.join(a.prepared, "packing.h5")
    summary_path = os.path.join(a.prepared, "summary.json")
    try:
        summary = json.load(open(summary_path))
    except (OSError, ValueError) as e:
        sys.exit(f"store_packing: cannot read {summary_path}: {e}")
    if not summary.get("preparation", {}).get("completed"):
        sys.exit(f"store_packing: {summary_path} is not a completed preparation "
                 f"(stopped_by = {summary.get('stopped_by')!r}): store only a finished one")
    with h5py.File(src, "r") as f:
        position = np.asarray(f["position"], dtype=np.float64)
        radius = np.asarray(f["radius"], dtype=np.float64)
        ids = np.asarray(f["id"], dtype=np.int64) if "id" in f else np.arange(len(radius))
        time = float(f.attrs.get("time", summary.get("t_end_s", 0.0)))
        step = int(f.attrs.get("step", 0))
    if position.ndim != 2 or position.shape[1] != 3 or len(radius) != len(position):
        sys.exit(f"store_packing: {src}: /position must be (n, 3) and /radius (n)")
    prep = summary.get("preparation", {})
    os.makedirs(os.path.dirname(os.path.abspath(a.stored)), exist_ok=True)
    tmp = a.stored + ".tmp"
    with h5py.File(tmp, "w") as g:
        opts = dict(compression="gzip", compression_opts=9, shuffle=True)
        g.create_dataset("position", data=position, **opts)
        g.create_dataset("radius", data=radius, **opts)
        g.create_dataset("id", data=ids, **opts)
        g.attrs["time"] = time
        g.attrs["step"] = np.int64(step)
        g.attrs["scene"] = str(summary.get("scene", ""))
        g.attrs["preparation_summary"] = json.dumps(prep, sort_keys=True)
    os.replace(tmp, a.stored)
    phi = prep.get("packing_fraction")
    print(f"store_packing: {len(radius)} grains, t = {time:.4f} s, phi = {phi} -> {a.stored} "
          f"({os.path.getsize(a.stored) / 1e6:.2f} MB)")


if __name__ == "__main__":
    main()
