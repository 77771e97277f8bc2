#!/usr/bin/env python3
"""Pore pressure and effective stress of a submerged run (CFD-DEM with [[probe]]s).

usage: /usr/bin/python3 tools/plot_pore_pressure.py RESULTS_DIR [--times 0.15 0.4] [--figures DIR]

Writes into RESULTS_DIR:
  pore_pressure.png    excess pore pressure at every probe vs time (probes.csv), the gate's
                       opening marked
  fields_<t>.png       side views (x-y, the middle z slice) at the frames nearest each time:
                       fluid excess pressure and viscous dissipation psi (fields_*.h5), and,
                       with [coarse_grain] (or after `shoal analyze RESULTS_DIR`, whose
                       RESULTS_DIR/analysis/cg_*.h5 are read too), the effective normal
                       stress sigma'_n and the normalised pore pressure (cg_*.h5)
With --figures DIR, also copies them to DIR/<scene name>_<file>.
"""
import argparse
import csv
import glob
import json
import os
import shutil
import sys

import matplotlib

matplotlib.use("Agg")
import h5py  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def nearest(folder, prefix, t):
    best = None
    for path in sorted(glob.glob(os.path.join(folder, prefix + "_*.h5"))):
        with h5py.File(path, "r") as h:
            dt = abs(float(h.attrs["time"]) - t)
        if best is None or dt < best[0]:
            best = (dt, path)
    return best[1] if best else None


def slice_of(path, name):
    with h5py.File(path, "r") as h:
        a = np.array(h[name])
        cells, origin, spacing = h.attrs["cells"], h.attrs["origin"], h.attrs["spacing"]
        t = float(h.attrs["time"])
    a = a.reshape(int(cells[2]), int(cells[1]), int(cells[0]))  # (nz, ny, nx)
    extent = [origin[0], origin[0] + cells[0] * spacing[0], origin[1], origin[1] + cells[1] * spacing[1]]
    return a[a.shape[0] // 2], extent, t


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("results")
    ap.add_argument("--times", type=float, nargs="*", default=[0.15, 0.4])
    ap.add_argument("--figures")
    args = ap.parse_args()
    d = args.results
    summary = json.load(open(os.path.join(d, "summary.json")))
    written = []
    probes = os.path.join(d, "probes.csv")
    if os.path.exists(probes):
        rows = list(csv.DictReader(open(probes)))
        t = np.array([float(r["time_s"]) for r in rows])
        fig, ax = plt.subplots(figsize=(6.5, 4))
        for key in rows[0]:
            if key.endswith("_excess_pressure_Pa"):
                ax.plot(t, [float(r[key]) for r in rows], label=key[: -len("_excess_pressure_Pa")])
        gates = [w for w in summary.get("probes", {}).values()]
        if gates:
            ax.axvline(gates[0]["early_window_s"][0], color="k", lw=0.6, ls="--", label="gate opens")
        ax.set_xlabel("t [s]")
        ax.set_ylabel("excess pore pressure [Pa]")
        ax.set_title(summary["scene"])
        ax.legend(fontsize=8)
        fig.tight_layout()
        out = os.path.join(d, "pore_pressure.png")
        fig.savefig(out, dpi=110)
        plt.close(fig)
        written.append(out)
    for t in args.times:
        panels = []
        f = nearest(d, "fields", t)
        if f:
            panels += [(f, "pressure_excess", "fluid excess pressure [Pa]", "RdBu_r"),
                       (f, "viscous_dissipation", "viscous dissipation psi [W/m3]", "magma")]
        c = nearest(d, "cg", t) or nearest(os.path.join(d, "analysis"), "cg", t)  # or `shoal analyze`'s
        if c:
            panels += [(c, "effective_normal_stress", "sigma'_n [Pa] (RVE)", "viridis"),
                       (c, "normalised_pore_pressure", "p_excess / sigma'_n (RVE)", "RdBu_r")]
        if not panels:
            continue
        fig, axes = plt.subplots(len(panels), 1, figsize=(8, 1.9 * len(panels)), squeeze=False)
        for ax, (path, name, title, cmap) in zip(axes[:, 0], panels):
            a, extent, tf = slice_of(path, name)
            if name == "normalised_pore_pressure":
                # p_excess / sigma'_n runs away where the grains carry almost nothing; 1 is
                # liquefaction, so the scale stops at 2
                im = ax.imshow(np.clip(a, -2, 2), origin="lower", extent=extent, cmap=cmap, vmin=-2, vmax=2,
                               aspect="equal")
            elif cmap == "RdBu_r":
                m = np.nanmax(np.abs(a)) if np.isfinite(a).any() else 1
                im = ax.imshow(a, origin="lower", extent=extent, cmap=cmap, vmin=-m, vmax=m, aspect="equal")
            else:
                im = ax.imshow(a, origin="lower", extent=extent, cmap=cmap, aspect="equal")
            ax.set_title("%s, t = %.3f s" % (title, tf), fontsize=8)
            fig.colorbar(im, ax=ax, fraction=0.02)
        fig.tight_layout()
        out = os.path.join(d, "fields_%s.png" % ("%.3f" % t).replace(".", "_"))
        fig.savefig(out, dpi=110)
        plt.close(fig)
        written.append(out)
    if args.figures:
        os.makedirs(args.figures, exist_ok=True)
        for w in written:
            shutil.copy(w, os.path.join(args.figures, summary["scene"] + "_" + os.path.basename(w)))
    for w in written:
        print("plot_pore_pressure:", w)
    return 0


if __name__ == "__main__":
    sys.exit(main())
