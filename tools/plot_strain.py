#!/usr/bin/env python3
"""Accumulated shear and volumetric strain of a column collapse since its gate opened.

usage: /usr/bin/python3 tools/plot_strain.py RESULTS_DIR [RESULTS_DIR ...] [--after 0.1 0.8]
                                              [--patch "3 d"] [--out FIGURE] [--print]

The reference state is the last particle frame at or before the gate's opening time (the
column at rest; the first frame if none is that early); the grains are grouped into material patches by their reference position
(squares of side --patch in the flow-vertical plane, through the whole depth of the slab).
For each frame nearest gate + each --after time, every patch's deformation gradient F (2-D,
flow and vertical axes) is the least-squares fit x = F X + c over its grains (matched by id),
and each grain is drawn at its current position coloured by its patch's
  equivalent shear strain  gamma = sqrt(2 E_dev : E_dev),  E = (F^T F - I) / 2
  (gamma for a small simple shear), and its
  volumetric strain        det F - 1  (> 0 dilation, < 0 compaction; drawn only where
                           gamma <= 1: a patch sheared further has come apart along the flow).
The shear bands of the failure and the dilation of a dense column against the compaction of
a loose one show directly. Rows: each run at each time; columns: shear, volume.
--print: per run and time, the share of the column's patches past gamma = 0.1 and 0.5 and the
mean and median det F - 1 of the patches with gamma <= 1, to stdout.
"""
import argparse
import os
import sys

import matplotlib

matplotlib.use("Agg")
import h5py  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from plot_collapse import frames  # noqa: E402  (time, path) of every particle frame
from plot_fronts import gate_time  # noqa: E402
from plot_timeseries import length_in_metres, read_resolved_scene, vertical_axis  # noqa: E402

AXES = {"x": 0, "y": 1, "z": 2}


def read(path):
    with h5py.File(path, "r") as h:
        ids = np.asarray(h["id"][:])
        pos = np.asarray(h["position"][:])
    order = np.argsort(ids)
    return ids[order], pos[order]


def patch_strain(X, x, patch_of, npatch, min_grains=6):
    """Per patch: (gamma, detF - 1) of the least-squares F with x - <x> = F (X - <X>)."""
    count = np.bincount(patch_of, minlength=npatch).astype(float)
    ok = count >= min_grains
    safe = np.where(ok, count, 1.0)
    mX = np.stack([np.bincount(patch_of, X[:, a], npatch) / safe for a in range(2)], 1)
    mx = np.stack([np.bincount(patch_of, x[:, a], npatch) / safe for a in range(2)], 1)
    dX = X - mX[patch_of]
    dx = x - mx[patch_of]
    # Normal equations per patch: F = (sum dx dX^T) (sum dX dX^T)^-1
    A = np.zeros((npatch, 2, 2))
    B = np.zeros((npatch, 2, 2))
    for a in range(2):
        for b in range(2):
            A[:, a, b] = np.bincount(patch_of, dX[:, a] * dX[:, b], npatch)
            B[:, a, b] = np.bincount(patch_of, dx[:, a] * dX[:, b], npatch)
    det_a = A[:, 0, 0] * A[:, 1, 1] - A[:, 0, 1] * A[:, 1, 0]
    ok &= det_a > 1e-6 * (0.5 * (A[:, 0, 0] + A[:, 1, 1])) ** 2  # not (nearly) collinear
    det_a = np.where(ok, det_a, 1.0)
    inv = np.empty_like(A)
    inv[:, 0, 0] = A[:, 1, 1] / det_a
    inv[:, 1, 1] = A[:, 0, 0] / det_a
    inv[:, 0, 1] = -A[:, 0, 1] / det_a
    inv[:, 1, 0] = -A[:, 1, 0] / det_a
    F = np.einsum("pab,pbc->pac", B, inv)
    C = np.einsum("pba,pbc->pac", F, F)
    E = 0.5 * (C - np.eye(2))
    tr = 0.5 * (E[:, 0, 0] + E[:, 1, 1])
    dev = E - tr[:, None, None] * np.eye(2)
    gamma = np.sqrt(2.0 * np.einsum("pab,pab->p", dev, dev))
    vol = F[:, 0, 0] * F[:, 1, 1] - F[:, 0, 1] * F[:, 1, 0] - 1.0
    gamma[~ok] = np.nan
    vol[~ok] = np.nan
    return gamma, vol


def analyse(run, after, patch_spec):
    scene = read_resolved_scene(run)
    ro = scene.get("runout", {})
    flow = AXES[ro.get("flow_axis", "x")]
    up = vertical_axis(scene)
    try:
        patch = float(patch_spec)
    except ValueError:
        patch = length_in_metres(patch_spec, scene)
    t_gate = gate_time(run)
    fr = frames(run)
    if not fr:
        raise SystemExit("plot_strain: no particle frames in %s" % run)
    before = [f for f in fr if f[0] <= t_gate + 1e-9]
    ref_t, ref_path = before[-1] if before else fr[0]
    ids0, pos0 = read(ref_path)
    X = pos0[:, [flow, up]]
    lo = X.min(0)
    cell = np.floor((X - lo) / patch).astype(int)
    nx = cell[:, 0].max() + 1
    patch_of = cell[:, 0] + nx * cell[:, 1]
    npatch = int(patch_of.max()) + 1
    out = []
    for dt in after:
        t, path = min(fr, key=lambda f: abs(f[0] - (t_gate + dt)))
        ids, pos = read(path)
        keep = np.isin(ids0, ids)
        sel = np.searchsorted(ids, ids0[keep])
        x = pos[sel][:, [flow, up]]
        g, v = patch_strain(X[keep], x, patch_of[keep], npatch)
        out.append({"after": t - t_gate, "x": x, "gamma": g[patch_of[keep]], "vol": v[patch_of[keep]],
                    "patch_gamma": g, "patch_vol": v})
    return {"run": run, "scene": scene, "ref_t": ref_t, "patch": patch, "frames": out,
            "length": length_in_metres(ro.get("column_length", 0.0), scene),
            "height": length_in_metres(ro.get("column_height", 0.0), scene)}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", nargs="+")
    ap.add_argument("--after", nargs="+", type=float, default=[0.1, 0.8],
                    help="times after the gate opens [s] (default 0.1 0.8)")
    ap.add_argument("--patch", default="3 d", help='patch side, e.g. "3 d" or 0.003 (default 3 d)')
    ap.add_argument("--out", help="figure path (default RESULTS_DIR/strain.png for one run)")
    ap.add_argument("--print", action="store_true", help="print the patch statistics")
    a = ap.parse_args(argv)
    results = [analyse(r, a.after, a.patch) for r in a.runs]
    nt = len(a.after)
    nrow = len(results) * nt
    fig, axes = plt.subplots(nrow, 2, figsize=(11, 1.75 * nrow + 0.4), squeeze=False, constrained_layout=True)
    for n, res in enumerate(results):
        name = res["scene"].get("scene", {}).get("name", os.path.basename(os.path.normpath(res["run"])))
        L = res["length"] or 1.0
        H = res["height"] or 1.0
        for m, fr in enumerate(res["frames"]):
            for kind in range(2):
                ax = axes[n * nt + m][kind]
                x = fr["x"]
                if kind == 0:
                    sc = ax.scatter(x[:, 0] / L, x[:, 1] / H, c=fr["gamma"], s=0.15, cmap="magma_r", vmin=0,
                                    vmax=1.0, rasterized=True)
                    label = "shear strain γ"
                else:
                    # A patch sheared past gamma = 1 has come apart (its grains spread along the
                    # flow) and its det F no longer measures a volume change: drawn grey, as
                    # are patches without a fit (fewer than 6 grains, or nearly collinear).
                    coherent = fr["gamma"] <= 1.0
                    ax.scatter(x[~coherent, 0] / L, x[~coherent, 1] / H, c="0.8", s=0.15, rasterized=True)
                    sc = ax.scatter(x[coherent, 0] / L, x[coherent, 1] / H, c=fr["vol"][coherent], s=0.15,
                                    cmap="coolwarm", vmin=-0.25, vmax=0.25, rasterized=True)
                    label = "det F − 1 (grey: γ > 1 or no fit)"
                ax.set_aspect(H / L)
                ax.set_xlim(0, max(4.2, x[:, 0].max() / L))
                ax.set_ylim(0, 1.05)
                ax.set_title("%s, %.2f s after the gate" % (name, fr["after"]), fontsize=9)
                ax.set_xlabel("x / L_i", fontsize=8)
                ax.set_ylabel("y / H_i", fontsize=8)
                ax.tick_params(labelsize=7)
                cb = fig.colorbar(sc, ax=ax, shrink=0.9, aspect=10)
                cb.set_label(label, fontsize=8)
                cb.ax.tick_params(labelsize=7)
        if a.print:
            for fr in res["frames"]:
                g = fr["patch_gamma"][np.isfinite(fr["patch_gamma"])]
                v = fr["patch_vol"][np.isfinite(fr["patch_vol"]) & (fr["patch_gamma"] <= 1.0)]
                print("%s  %.3f s after the gate (reference frame t = %.3f s, patches %.4g m): patches %d, "
                      "gamma > 0.1: %.0f%%, > 0.5: %.0f%%; det F - 1 where gamma <= 1: mean %+.3f, median %+.3f" %
                      (res["run"], fr["after"], res["ref_t"], res["patch"], len(g), 100 * np.mean(g > 0.1),
                       100 * np.mean(g > 0.5), np.mean(v), np.median(v)))
    out = a.out or os.path.join(results[0]["run"], "strain.png")
    fig.savefig(out, dpi=130)
    print("plot_strain: wrote %s" % out)


if __name__ == "__main__":
    main()
