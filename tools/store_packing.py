#!/usr/bin/env python3
"""Store a finished preparation's packing compactly, for committing to the repository.

A study-size preparation costs hours (docs/validation.md, "Full geometry"), and a new
checkout has no results/. This keeps what a collapse scene reads from a packing file
(/position, /radius, /id: src/dem/packing.cpp, read_packing; and the grain-grain contact
springs, /contacts/ids and /contacts/spring, which the collapse loads) at full precision,
gzip-compressed, with the preparation's summary figures as attributes; velocities are left
out (a packing at rest: the collapse scenes start from zero velocity). A packing.h5 written
before shoal kept the springs in it gets them from the run's final checkpoint.bin.

    /usr/bin/python3 tools/store_packing.py results/prepare_dense \
        cases/column_collapse/packings/dense.h5

tools/full_geometry.sh seeds results/prepare_<kind>/ from
cases/column_collapse/packings/<kind>.h5 when no preparation has run there.
"""
import argparse
import json
import os
import struct
import sys

import h5py
import numpy as np


def read_checkpoint(path):
    """The arrays of a shoal checkpoint (src/io/checkpoint.cpp): name -> numpy array."""
    out = {}
    with open(path, "rb") as f:
        if f.read(8) != b"SHOALCK1":
            raise ValueError(f"{path} is not a shoal checkpoint")
        (entries,) = struct.unpack("<Q", f.read(8))
        for _ in range(entries):
            kind = f.read(1)
            (length,) = struct.unpack("<I", f.read(4))
            name = f.read(length).decode()
            (count,) = struct.unpack("<Q", f.read(8))
            dtype = np.float64 if kind == b"d" else np.int64
            out[name] = np.frombuffer(f.read(8 * count), dtype=dtype)
    return out


def springs_from_checkpoint(path):
    """The grain-grain contacts of a checkpoint's list (touching entries, neighbour code < 0),
    each pair once by id (the smaller first) with its spring of the smaller-id grain, as
    DemSystem::contact_springs writes them: (ids (m, 2), spring (m, 3))."""
    c = read_checkpoint(path)
    ids, offsets, codes = c["dem.id"], c["dem.list.offsets"], c["dem.list.neighbors"]
    hist = c["dem.list.history"].reshape(-1, 3)
    rows = np.repeat(np.arange(len(ids)), np.diff(offsets))
    touching = codes < 0
    a, b = ids[rows[touching]], ids[~codes[touching]]
    s = hist[touching] * np.where(a < b, 1.0, -1.0)[:, None]
    pairs = np.stack([np.minimum(a, b), np.maximum(a, b)], axis=1)
    _, first = np.unique(pairs, axis=0, return_index=True)  # a full list holds each pair twice
    first.sort()
    return pairs[first], s[first]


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
        if "contacts" in f:
            pairs = np.asarray(f["contacts/ids"], dtype=np.int64)
            springs = np.asarray(f["contacts/spring"], dtype=np.float64)
        else:
            pairs, springs = springs_from_checkpoint(os.path.join(a.prepared, "checkpoint.bin"))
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
        g.create_dataset("contacts/ids", data=pairs, **opts)
        g.create_dataset("contacts/spring", data=springs, **opts)
        g.attrs["time"] = time
        g.attrs["step"] = np.int64(step)
        g.attrs["scene"] = str(summary.get("scene", ""))
        g.attrs["preparation_summary"] = json.dumps(prep, sort_keys=True)
    os.replace(tmp, a.stored)
    phi = prep.get("packing_fraction")
    print(f"store_packing: {len(radius)} grains, {len(pairs)} contact springs, t = {time:.4f} s, phi = {phi} -> {a.stored} "
          f"({os.path.getsize(a.stored) / 1e6:.2f} MB)")


if __name__ == "__main__":
    main()
