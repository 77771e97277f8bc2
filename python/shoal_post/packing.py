"""Packings: a finished preparation's packing stored compactly for the repository
(`shoal-post store-packing`), and the bulk packing fraction of a collapsing column's back region
frame by frame (`shoal-post column-packing`).

store-packing: a study-size preparation costs hours (docs/validation.md, "Full geometry"), and a
new checkout has no results/. This keeps what a collapse scene reads from a packing file
(/position, /radius, /id: src/dem/packing.cpp, read_packing; and the grain-grain contact
springs, /contacts/ids and /contacts/spring, which the collapse loads) at full precision,
gzip-compressed, with the preparation's summary figures as attributes; velocities are left
out (a packing at rest: the collapse scenes start from zero velocity). A packing.h5 written
before shoal kept the springs in it gets them from the run's final checkpoint.bin.

    python/shoal-post store-packing results/prepare_dense cases/column_collapse/packings/dense.h5

packing-stats: the contact network of a packing or a frame: grain-grain contacts (pairs that
overlap, |x_i - x_j| < r_i + r_j), contacts with the wall planes given (`--walls x=0,y=0,z=0,z=W`,
a grain touching the plane where its centre is nearer than its radius), the coordination
z = 2 N_c / N (the grain-grain contacts per grain, as log.csv's `coordination`), the rattlers
(grains with fewer than 2 contacts, walls included: they carry no load) and the mechanical
coordination z* = 2 N_c* / (N - N_rattlers) over the contacts between non-rattlers.

    python/shoal-post packing-stats cases/column_collapse/packings/loose.h5 --walls x=0,y=0,z=0,z=0.025

column-packing: the region runs from `margin` d off the back wall (x = 0) to `x-max` L_i,
`margin` d off the floor and the side walls, up to `below-top` d under the region's top surface
(the 99.5th percentile of the grains' heights there). Far behind the gate this part of the
column does not flow in the first tenths of a second, so its packing fraction shows whether the
column compacts or dilates as a whole. Prints run, time, the top of the region in d and the
packing fraction (grain volume with centres inside over the region's volume) as CSV.
"""
import json
import os
import sys

import numpy as np

from .checkpoint import springs_from_checkpoint
from .results import PACKING, DataError, Results, read_particles


def store_packing(prepared, stored):
    """Writes the compact copy of prepared/packing.h5 to `stored`; returns (grains, springs, time,
    packing fraction). DataError unless prepared/summary.json is a completed preparation."""
    import h5py

    results = Results(prepared)
    summary = results.require_summary()
    if not summary.get("preparation", {}).get("completed"):
        raise DataError("%s is not a completed preparation (stopped_by = %r): store only a finished one"
                        % (prepared, summary.get("stopped_by")))
    src = results.path(PACKING)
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
            pairs, springs = springs_from_checkpoint(results.path("checkpoint.bin"))
    if position.ndim != 2 or position.shape[1] != 3 or len(radius) != len(position):
        raise DataError("%s: /position must be (n, 3) and /radius (n)" % src)
    prep = summary.get("preparation", {})
    os.makedirs(os.path.dirname(os.path.abspath(stored)), exist_ok=True)
    tmp = stored + ".tmp"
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
    os.replace(tmp, stored)
    return len(radius), len(pairs), time, prep.get("packing_fraction")


def store_arguments(parser):
    parser.add_argument("prepared", help="a preparation's output folder (packing.h5, summary.json)")
    parser.add_argument("stored", help="the compact packing file to write")


def store_main(args):
    grains, springs, time, phi = store_packing(args.prepared, args.stored)
    print("store-packing: %d grains, %d contact springs, t = %.4f s, phi = %s -> %s (%.2f MB)"
          % (grains, springs, time, phi, args.stored, os.path.getsize(args.stored) / 1e6))
    return 0


def column_series(run, x_max=0.4, margin=3.0, below_top=5.0):
    """[(time, top / d, packing fraction)] of one run's frames (see the module's doc)."""
    results = run if isinstance(run, Results) else Results(run)
    scene = results.require_scene()
    frames = results.frames()
    if not frames:
        raise DataError("no particles_*.h5 in %s" % results.folder)
    d = scene.get("scene", {}).get("reference_diameter")
    if d is None:  # a scene in metres: the first frame's mean diameter
        g, _ = read_particles(frames[0][1], "radius")
        d = 2.0 * float(np.mean(g["radius"]))
    d = float(d)
    runout = scene["runout"]
    if (runout.get("flow_axis", "x"), runout.get("up_axis", "y")) != ("x", "y"):
        raise DataError("column-packing expects runout.flow_axis = \"x\" and up_axis = \"y\" (width along z)")
    li = results.length(runout["column_length"])
    lo, hi = results.domain_box()
    x0 = results.length(runout.get("origin", lo[0]))  # the back wall
    m = margin * d
    width = hi[2] - lo[2]
    series = []
    for t, path in frames:
        g, _ = read_particles(path, "position", "radius")
        x, r = g["position"] - np.array([x0, lo[1], lo[2]]), g["radius"]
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


def column_arguments(parser):
    parser.add_argument("runs", nargs="+", metavar="RESULTS")
    parser.add_argument("--x-max", type=float, default=0.4, help="region's far end, in L_i (default 0.4)")
    parser.add_argument("--margin", type=float, default=3.0, help="distance from the walls and floor, in d")
    parser.add_argument("--below-top", type=float, default=5.0, help="distance under the surface, in d")
    parser.add_argument("--plot", metavar="OUT.png", help="also chart packing fraction vs time, one line per run")


def column_main(args):
    print("run,time_s,top_d,packing_fraction")
    all_series = {}
    for run in args.runs:
        name = os.path.normpath(run)
        all_series[name] = column_series(run, args.x_max, args.margin, args.below_top)
        for t, top, phi in all_series[name]:
            print(f"{name},{t:.4f},{top:.2f},{phi:.4f}")
    if args.plot:
        from .plots import plt

        fig, ax = plt.subplots(figsize=(5, 3.2))
        for name, series in all_series.items():
            ax.plot([s[0] for s in series], [s[2] for s in series], "o-", ms=3, label=name)
        ax.set_xlabel("t [s]")
        ax.set_ylabel(f"packing fraction, x < {args.x_max:g} L_i")
        ax.grid(alpha=0.3)
        ax.legend()
        fig.tight_layout()
        fig.savefig(args.plot, dpi=130)
        print(f"column-packing: {args.plot}", file=sys.stderr)
    return 0


def contact_stats(position, radius, walls=()):
    """The contact network of one packing (see the module's doc): a dict of grains, contacts,
    wall_contacts, coordination, coordination_with_walls, rattler_fraction, mechanical_coordination.
    walls: (axis 0-2, position) planes."""
    from scipy.spatial import cKDTree

    x = np.asarray(position, dtype=np.float64)
    r = np.asarray(radius, dtype=np.float64)
    n = len(r)
    if n == 0:
        raise DataError("no grains")
    pairs = cKDTree(x).query_pairs(2.0 * float(r.max()), output_type="ndarray")
    if len(pairs):
        gap = np.linalg.norm(x[pairs[:, 0]] - x[pairs[:, 1]], axis=1) - r[pairs[:, 0]] - r[pairs[:, 1]]
        pairs = pairs[gap < 0]
    count = np.bincount(pairs.ravel(), minlength=n) if len(pairs) else np.zeros(n, dtype=np.int64)
    wall = np.zeros(n, dtype=np.int64)
    for axis, plane in walls:
        wall += (np.abs(x[:, axis] - plane) < r).astype(np.int64)
    rattler = (count + wall) < 2
    keep = ~rattler
    inner = pairs[keep[pairs[:, 0]] & keep[pairs[:, 1]]] if len(pairs) else pairs
    n_keep = int(keep.sum())
    return dict(grains=n, contacts=int(len(pairs)), wall_contacts=int(wall.sum()),
                coordination=2.0 * len(pairs) / n, coordination_with_walls=(2.0 * len(pairs) + wall.sum()) / n,
                rattler_fraction=float(rattler.mean()),
                mechanical_coordination=(2.0 * len(inner) / n_keep) if n_keep else 0.0)


def parse_walls(text):
    """'x=0,y=0,z=0.025' -> [(0, 0.0), (1, 0.0), (2, 0.025)]."""
    walls = []
    for item in filter(None, (t.strip() for t in (text or "").split(","))):
        axis, _, value = item.partition("=")
        if axis not in ("x", "y", "z") or not value:
            raise DataError("--walls: expected AXIS=POSITION items (x=0,y=0,...), got %r" % item)
        walls.append(("xyz".index(axis), float(value)))
    return walls


def stats_arguments(parser):
    parser.add_argument("files", nargs="+", metavar="H5", help="packing.h5 or particles_*.h5 files")
    parser.add_argument("--walls", default="", help="wall planes AXIS=POSITION[,...] in metres, e.g. x=0,y=0,z=0,z=0.006")


def stats_main(args):
    walls = parse_walls(args.walls)
    print("file,grains,contacts,wall_contacts,coordination,coordination_with_walls,rattler_fraction,"
          "mechanical_coordination")
    for path in args.files:
        g, _ = read_particles(path, "position", "radius")
        s = contact_stats(g["position"], g["radius"], walls)
        print("%s,%d,%d,%d,%.3f,%.3f,%.4f,%.3f" % (path, s["grains"], s["contacts"], s["wall_contacts"],
                                                  s["coordination"], s["coordination_with_walls"],
                                                  s["rattler_fraction"], s["mechanical_coordination"]))
    return 0
