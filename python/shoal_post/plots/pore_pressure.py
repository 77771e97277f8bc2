"""plot-pore-pressure RESULTS [--times 0.15 0.4] [--figures DIR]: pore pressure and effective
stress of a submerged run (CFD-DEM with [[probe]]s).

Writes into RESULTS:
  pore_pressure.png    excess pore pressure at every probe vs time (probes.csv), the gate's
                       opening marked
  fields_<t>.png       side views (x-y, the middle z slice) at the frames nearest each time:
                       fluid excess pressure and viscous dissipation psi (fields_*.h5), and,
                       with [coarse_grain] (or after `shoal analyze RESULTS`, whose
                       RESULTS/analysis/cg_*.h5 are read too), the effective normal
                       stress sigma'_n and the normalised pore pressure (cg_*.h5)
With --figures DIR, also copies them to DIR/<scene name>_<file>.
"""
import numpy as np

from ..results import Results, read_grid
from . import copy_to_figures, plt, report, save

SUFFIX = "_excess_pressure_Pa"


def middle_slice(path, name):
    a, grid = read_grid(path, name)
    o, h, n = grid["origin"], grid["spacing"], grid["cells"]
    extent = [o[0], o[0] + n[0] * h[0], o[1], o[1] + n[1] * h[1]]
    return a[a.shape[0] // 2], extent, grid["time"]


def add_arguments(parser):
    parser.add_argument("results", metavar="RESULTS")
    parser.add_argument("--times", type=float, nargs="*", default=[0.15, 0.4], help="times of the field maps [s]")
    parser.add_argument("--figures", metavar="DIR", help="also copy the PNGs here, prefixed with the scene name")


def main(args):
    results = Results(args.results)
    summary = results.summary or {}
    name = results.name
    written = []
    probes = results.probes
    if probes is not None:
        fig, ax = plt.subplots(figsize=(6.5, 4))
        for key in probes.header:
            if key.endswith(SUFFIX):
                ax.plot(probes["time_s"], probes[key], label=key[: -len(SUFFIX)])
        windows = [p["early_window_s"] for p in summary.get("probes", {}).values() if "early_window_s" in p]
        if windows:
            ax.axvline(windows[0][0], color="k", lw=0.6, ls="--", label="gate opens")
        ax.set_xlabel("t [s]")
        ax.set_ylabel("excess pore pressure [Pa]")
        ax.set_title(name)
        ax.legend(fontsize=8)
        fig.tight_layout()
        save(fig, results.path("pore_pressure.png"), written)
    for t in args.times:
        panels = []
        f = results.nearest_frame("fields", t)
        if f:
            panels += [(f, "pressure_excess", "fluid excess pressure [Pa]", "RdBu_r"),
                       (f, "viscous_dissipation", "viscous dissipation psi [W/m3]", "magma")]
        c = results.nearest_frame("cg", t)  # the run's own, or `shoal analyze`'s
        if c:
            panels += [(c, "effective_normal_stress", "sigma'_n [Pa] (RVE)", "viridis"),
                       (c, "normalised_pore_pressure", "p_excess / sigma'_n (RVE)", "RdBu_r")]
        if not panels:
            continue
        fig, axes = plt.subplots(len(panels), 1, figsize=(8, 1.9 * len(panels)), squeeze=False)
        for ax, (path, field, title, cmap) in zip(axes[:, 0], panels):
            a, extent, tf = middle_slice(path, field)
            if field == "normalised_pore_pressure":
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
        save(fig, results.path("fields_%s.png" % ("%.3f" % t).replace(".", "_")), written)
    return report(copy_to_figures(written, args.figures, name))
