"""plot-permeability RESULTS [RESULTS ...] [--d 1e-3] [--out FILE.png]: local permeability at
the probes of a submerged run vs time (the study's supplementary figure), from probes.csv.

Per probe: k from the local Darcy flux, -mu_f (q . grad p')/|grad p'|^2 with q = eps (u_f - u_s)
(noisy where the excess-pressure gradient is small: NaN below 1e-4 rho_f g), and the drag law's
own k = mu_f eps^2 / beta, beside Kozeny-Carman d^2 eps^3 / (180 (1 - eps)^2) at the probe's eps.
The gate's opening is marked. Prints, per probe, the median of each k before the gate opens and
in the 0.1 s after it (the window of summary.json's early excess pressure).
Default --out: permeability.png in the first folder.
"""
import os

import numpy as np

from ..results import DataError, Results
from . import plt, report, save

DRAG = "_permeability_drag_m2"


def median_where(a, mask):
    if not np.any(mask):
        return float("nan")
    return float(np.nanmedian(np.where(mask & np.isfinite(a) & (a > 0), a, np.nan)))


def add_arguments(parser):
    parser.add_argument("runs", nargs="+", metavar="RESULTS")
    parser.add_argument("--d", type=float, default=1e-3, help="grain diameter for Kozeny-Carman [m]")
    parser.add_argument("--out", help="figure path (default RESULTS/permeability.png of the first run)")


def main(args):
    fig, axes = plt.subplots(len(args.runs), 1, figsize=(7, 3.2 * len(args.runs)), squeeze=False)
    for ax, run in zip(axes[:, 0], args.runs):
        results = Results(run)
        summary = results.summary or {}
        pr = results.probes
        if pr is None or not any(k.endswith(DRAG) for k in pr.header):
            raise DataError("%s: no probes.csv with permeability columns" % run)
        t = pr["time_s"]
        names = [k[: -len(DRAG)] for k in pr.header if k.endswith(DRAG)]
        gate = None
        for p in summary.get("probes", {}).values():
            gate = p.get("early_window_s", gate)
        for c, name in enumerate(names):
            col = "C%d" % c
            darcy, drag = pr[name + "_permeability_darcy_m2"], pr[name + DRAG]
            eps = pr[name + "_fluid_fraction"]
            kc = args.d ** 2 * eps ** 3 / (180 * (1 - eps) ** 2)
            ok = np.isfinite(darcy) & (darcy > 0)
            ax.semilogy(t[ok], darcy[ok], ".", ms=2, color=col, alpha=0.5)
            ax.semilogy(t, drag, "-", lw=1.2, color=col, label="%s: drag law (dots: Darcy flux)" % name)
            ax.semilogy(t, kc, ":", lw=1, color=col)
            if gate:
                before, early = t < gate[0], (t >= gate[0]) & (t <= gate[1])
                print("%s %s: k drag law %.3e -> %.3e m2, Darcy flux %.3e -> %.3e m2, Kozeny-Carman %.3e -> %.3e m2 "
                      "(median before the gate opens -> in the 0.1 s after)" % (
                          results.name, name, median_where(drag, before), median_where(drag, early),
                          median_where(darcy, before), median_where(darcy, early), median_where(kc, before),
                          median_where(kc, early)))
        if gate:
            ax.axvline(gate[0], color="k", lw=0.6, ls="--")
        ax.set_ylim(1e-11, 1e-6)
        ax.set_xlabel("t [s]")
        ax.set_ylabel("k [m$^2$]")
        ax.set_title("%s: local permeability at the probes (dotted: Kozeny-Carman)" % results.name, fontsize=9)
        ax.legend(fontsize=7, loc="upper right")
    fig.tight_layout()
    written = []
    save(fig, args.out or os.path.join(args.runs[0], "permeability.png"), written, dpi=130)
    return report(written)
