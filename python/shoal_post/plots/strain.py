"""plot-strain RESULTS [RESULTS ...] [--after 0.1 0.8] [--patch "3 d"] [--out FIGURE] [--print]:
accumulated shear and volumetric strain of a column collapse since its gate opened
(shoal_post.strain: patches of side --patch, their least-squares deformation gradient F).

Each grain is drawn at its current position coloured by its patch's equivalent shear strain
gamma and its volumetric strain det F - 1 (drawn only where gamma <= 1: a patch sheared further
has come apart along the flow). The shear bands of the failure and the dilation of a dense
column against the compaction of a loose one show directly. Rows: each run at each time;
columns: shear, volume. --print: per run and time, the share of the column's patches past
gamma = 0.1 and 0.5 and the mean and median det F - 1 of the patches with gamma <= 1.
"""
import os

import numpy as np

from ..strain import analyse
from . import plt, report, save


def add_arguments(parser):
    parser.add_argument("runs", nargs="+", metavar="RESULTS")
    parser.add_argument("--after", nargs="+", type=float, default=[0.1, 0.8],
                        help="times after the gate opens [s] (default 0.1 0.8)")
    parser.add_argument("--patch", default="3 d", help='patch side, e.g. "3 d" or 0.003 (default 3 d)')
    parser.add_argument("--out", help="figure path (default RESULTS/strain.png of the first run)")
    parser.add_argument("--print", action="store_true", help="print the patch statistics")


def main(args):
    results = [analyse(r, args.after, args.patch) for r in args.runs]
    nt = len(args.after)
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
        if args.print:
            for fr in res["frames"]:
                g = fr["patch_gamma"][np.isfinite(fr["patch_gamma"])]
                v = fr["patch_vol"][np.isfinite(fr["patch_vol"]) & (fr["patch_gamma"] <= 1.0)]
                print("%s  %.3f s after the gate (reference frame t = %.3f s, patches %.4g m): patches %d, "
                      "gamma > 0.1: %.0f%%, > 0.5: %.0f%%; det F - 1 where gamma <= 1: mean %+.3f, median %+.3f" %
                      (res["run"], fr["after"], res["ref_t"], res["patch"], len(g), 100 * np.mean(g > 0.1),
                       100 * np.mean(g > 0.5), np.mean(v), np.median(v)))
    written = []
    save(fig, args.out or os.path.join(results[0]["run"], "strain.png"), written, dpi=130)
    return report(written)
