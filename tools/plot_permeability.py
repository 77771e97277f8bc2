#!/usr/bin/env python3
"""Local permeability at the probes of a submerged run vs time (issue 9, the study's
supplementary figure), from probes.csv.

usage: /usr/bin/python3 tools/plot_permeability.py RUN [RUN ...] [--d 1e-3] [--out FILE.png]

Per probe: k from the local Darcy flux, -mu_f (q . grad p')/|grad p'|^2 with q = eps (u_f - u_s)
(noisy where the excess-pressure gradient is small: NaN below 1e-4 rho_f g), and the drag law's
own k = mu_f eps^2 / beta, beside Kozeny-Carman d^2 eps^3 / (180 (1 - eps)^2) at the probe's eps.
The gate's opening is marked. Prints, per probe, the median of each k before the gate opens and
in the 0.1 s after it (the window of summary.json's early excess pressure).
"""
import argparse
import csv
import json
import os

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

ap = argparse.ArgumentParser()
ap.add_argument("runs", nargs="+")
ap.add_argument("--d", type=float, default=1e-3, help="grain diameter for Kozeny-Carman [m]")
ap.add_argument("--out")
args = ap.parse_args()

fig, axes = plt.subplots(len(args.runs), 1, figsize=(7, 3.2 * len(args.runs)), squeeze=False)
for ax, run in zip(axes[:, 0], args.runs):
    summary = json.load(open(os.path.join(run, "summary.json")))
    rows = list(csv.DictReader(open(os.path.join(run, "probes.csv"))))
    if not rows or not any(k.endswith("_permeability_drag_m2") for k in rows[0]):
        raise SystemExit("%s: probes.csv has no permeability columns (a run older than the feature)" % run)
    t = np.array([float(r["time_s"]) for r in rows])
    names = [k[: -len("_permeability_drag_m2")] for k in rows[0] if k.endswith("_permeability_drag_m2")]
    gate = None
    for p in summary.get("probes", {}).values():
        gate = p["early_window_s"]
    for c, name in enumerate(names):
        col = "C%d" % c
        darcy = np.array([float(r[name + "_permeability_darcy_m2"]) for r in rows])
        drag = np.array([float(r[name + "_permeability_drag_m2"]) for r in rows])
        eps = np.array([float(r[name + "_fluid_fraction"]) for r in rows])
        kc = args.d ** 2 * eps ** 3 / (180 * (1 - eps) ** 2)
        ok = np.isfinite(darcy) & (darcy > 0)
        ax.semilogy(t[ok], darcy[ok], ".", ms=2, color=col, alpha=0.5)
        ax.semilogy(t, drag, "-", lw=1.2, color=col, label="%s: drag law (dots: Darcy flux)" % name)
        ax.semilogy(t, kc, ":", lw=1, color=col)
        if gate:
            before, early = t < gate[0], (t >= gate[0]) & (t <= gate[1])
            med = lambda a, m: float(np.nanmedian(np.where(m & np.isfinite(a) & (a > 0), a, np.nan))) if np.any(m) else float("nan")  # noqa: E731
            print("%s %s: k drag law %.3e -> %.3e m2, Darcy flux %.3e -> %.3e m2, Kozeny-Carman %.3e -> %.3e m2 "
                  "(median before the gate opens -> in the 0.1 s after)" % (
                      summary["scene"], name, med(drag, before), med(drag, early), med(darcy, before),
                      med(darcy, early), med(kc, before), med(kc, early)))
    if gate:
        ax.axvline(gate[0], color="k", lw=0.6, ls="--")
    ax.set_ylim(1e-11, 1e-6)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("k [m$^2$]")
    ax.set_title("%s: local permeability at the probes (dotted: Kozeny-Carman)" % summary["scene"], fontsize=9)
    ax.legend(fontsize=7, loc="upper right")
fig.tight_layout()
out = args.out or os.path.join(args.runs[0], "permeability.png")
fig.savefig(out, dpi=130)
print("wrote", out)
