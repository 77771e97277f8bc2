"""plot-rheology --dry RESULTS ... --wet RESULTS ... [--out DIR] [--shoal build/shoal]:
rheology figures of column collapses from `shoal analyze` folders.

Reads each RESULTS/analysis/rheology_samples.csv and cg_probes.csv (run `shoal analyze RESULTS`
first) and draws, mirroring the study's figures:
  rheology_mu_I.png       mu vs I (dry) and mu vs I_v (wet), porosity vs I and I_v
  rheology_mu_K.png       mu vs K = I_v + alpha I^2 for all runs with the mu(K) fit (`shoal fit`)
  rheology_regimes.png    mu and phi vs x = log10(I/I_v) (wet), the viscous (x < 0) and inertial
                          (x > 0) regimes shaded
  rheology_probes.png     mu and p/sigma'_n vs time at the probes; shear stress vs deviatoric strain
Writes OUT/rheology_mu_K_fit.json (the fit, beside the study's mu_1 = 0.378, mu_2 = 0.583,
sqrt(K_0) = 0.69, alpha = 1.232) and prints it.
"""
import json
import math
import os
import subprocess
import tempfile

import numpy as np

from ..results import ANALYSIS, Results
from . import plt, report


def load(run):
    """(rheology_samples columns, cg_probes columns or {}) of RUN/analysis."""
    results = Results(run)
    cols = results.table(ANALYSIS, "rheology_samples.csv", allow_empty=True)
    pcols = results.table(ANALYSIS, "cg_probes.csv", allow_empty=True) if results.has(ANALYSIS, "cg_probes.csv") else {}
    return (cols if len(cols) else {}), (pcols if len(pcols) else {})


def add_arguments(parser):
    parser.add_argument("--dry", nargs="*", default=[], metavar="RESULTS", help="dry runs (mu vs I)")
    parser.add_argument("--wet", nargs="*", default=[], metavar="RESULTS", help="submerged runs (mu vs I_v)")
    parser.add_argument("--out", default="docs/figures", help="folder of the figures and the fit (default docs/figures)")
    parser.add_argument("--shoal", default="build/shoal", help="the shoal binary, for `shoal fit`")
    parser.add_argument("--alpha", type=float, default=1.232, help="K = I_v + alpha I^2")


def main(args):
    os.makedirs(args.out, exist_ok=True)
    runs = [(r, False) for r in args.dry] + [(r, True) for r in args.wet]
    data = {r: load(r) for r, _ in runs}
    label = lambda r: os.path.basename(os.path.normpath(r))  # noqa: E731

    # mu vs I (dry), mu vs I_v (wet), porosity
    fig, ax = plt.subplots(2, 2, figsize=(9, 7))
    for r, wet in runs:
        c, _ = data[r]
        if not c:
            continue
        x = c["viscous_number"] if wet else c["inertial_number"]
        col = 1 if wet else 0
        ax[0, col].loglog(x, c["friction"], ".", ms=3, alpha=0.5, label=label(r))
        ax[1, col].semilogx(x, 1 - c["packing_fraction"], ".", ms=3, alpha=0.5, label=label(r))
    ax[0, 0].set_xlabel("I"); ax[0, 0].set_ylabel("mu = tau / sigma'_n"); ax[0, 0].set_title("dry")
    ax[0, 1].set_xlabel("I_v"); ax[0, 1].set_title("submerged")
    ax[1, 0].set_xlabel("I"); ax[1, 0].set_ylabel("porosity")
    ax[1, 1].set_xlabel("I_v")
    for a in ax.ravel():
        a.legend(fontsize=7)
    fig.tight_layout(); fig.savefig(os.path.join(args.out, "rheology_mu_I.png"), dpi=110); plt.close(fig)

    # mu vs K with the fit of all runs pooled.
    tmp = tempfile.NamedTemporaryFile("w", suffix=".csv", delete=False)
    tmp.write("inertial_number,viscous_number,friction\n")
    fig, ax = plt.subplots(figsize=(5.5, 4))
    for r, wet in runs:
        c, _ = data[r]
        if not c:
            continue
        iv = c["viscous_number"] if wet else np.zeros_like(c["inertial_number"])
        iv = np.where(np.isfinite(iv), iv, 0.0)
        K = iv + args.alpha * c["inertial_number"] ** 2
        ax.loglog(K, c["friction"], ".", ms=3, alpha=0.5, label=label(r))
        for a, b, m in zip(c["inertial_number"], iv, c["friction"]):
            if np.isfinite(a) and np.isfinite(m):
                tmp.write("%.10g,%.10g,%.10g\n" % (a, b, m))
    tmp.close()
    fit = {}
    p = subprocess.run([args.shoal, "fit", tmp.name, "--law", "mu_k", "--alpha", str(args.alpha)],
                       capture_output=True, text=True)
    if p.stdout.strip():
        fit = json.loads(p.stdout)
        grid = np.logspace(-9, 0, 200)
        ax.plot(grid, fit["mu_1"] + (fit["mu_2"] - fit["mu_1"]) * grid / (grid + fit["K_0"]), "k-",
                label="fit mu_1 %.3f mu_2 %.3f sqrt(K_0) %.3f" % (fit["mu_1"], fit["mu_2"], math.sqrt(fit["K_0"])))
    ax.plot(grid if fit else [], (0.378 + (0.583 - 0.378) * grid / (grid + 0.69 ** 2)) if fit else [], "k--",
            lw=0.8, label="study: 0.378, 0.583, 0.69")
    ax.set_xlabel("K = I_v + %.3f I^2" % args.alpha); ax.set_ylabel("mu"); ax.legend(fontsize=7)
    fig.tight_layout(); fig.savefig(os.path.join(args.out, "rheology_mu_K.png"), dpi=110); plt.close(fig)
    fit["study"] = {"mu_1": 0.378, "mu_2": 0.583, "sqrt_K_0": 0.69, "alpha": 1.232}
    fit["trulsson_2012_2d"] = {"mu_1": 0.277, "mu_2": 0.85, "sqrt_K_0": 0.29, "alpha": 0.635}
    if "K_0" in fit:
        fit["sqrt_K_0"] = math.sqrt(fit["K_0"])
    fit["runs"] = [r for r, _ in runs]
    with open(os.path.join(args.out, "rheology_mu_K_fit.json"), "w") as f:
        json.dump(fit, f, indent=2)
    os.unlink(tmp.name)

    # Regimes: x = log10(I / I_v) (wet runs).
    fig, ax = plt.subplots(1, 2, figsize=(9, 3.6))
    for r, wet in runs:
        c, _ = data[r]
        if not wet or not c:
            continue
        x = c["inertial_number"] / c["viscous_number"]
        ok = np.isfinite(x) & (x > 0)
        ax[0].plot(np.log10(x[ok]), c["friction"][ok], ".", ms=3, alpha=0.5, label=label(r))
        ax[1].plot(np.log10(x[ok]), c["packing_fraction"][ok], ".", ms=3, alpha=0.5, label=label(r))
    for a, name in zip(ax, ("mu", "packing fraction")):
        a.axvspan(-6, 0, color="tab:blue", alpha=0.08, label="viscous (I < I_v)")
        a.axvspan(0, 6, color="tab:red", alpha=0.08, label="inertial (I > I_v)")
        a.set_xlim(-3, 3); a.set_xlabel("x = log10(I / I_v)"); a.set_ylabel(name); a.legend(fontsize=7)
    fig.tight_layout(); fig.savefig(os.path.join(args.out, "rheology_regimes.png"), dpi=110); plt.close(fig)

    # Probes: mu and p/sigma'_n vs time, tau vs deviatoric strain.
    fig, ax = plt.subplots(1, 3, figsize=(12, 3.6))
    for r, wet in runs:
        _, pc = data[r]
        if not pc:
            continue
        for name in sorted({k[: -len("_friction")] for k in pc if k.endswith("_friction")}):
            t = pc["time_s"]
            ax[0].plot(t, pc[name + "_friction"], label="%s %s" % (label(r), name))
            if wet:
                ax[1].plot(t, pc[name + "_normalised_pore_pressure"], label="%s %s" % (label(r), name))
            ax[2].plot(pc[name + "_deviatoric_strain"], pc[name + "_shear_stress_Pa"], label="%s %s" % (label(r), name))
    ax[0].set_xlabel("t [s]"); ax[0].set_ylabel("mu"); ax[0].set_ylim(0, 1.5)
    ax[1].set_xlabel("t [s]"); ax[1].set_ylabel("p_excess / sigma'_n")
    ax[2].set_xlabel("deviatoric strain"); ax[2].set_ylabel("shear stress [Pa]")
    for a in ax:
        a.legend(fontsize=5)
    fig.tight_layout(); fig.savefig(os.path.join(args.out, "rheology_probes.png"), dpi=110); plt.close(fig)
    print(json.dumps(fit, indent=2))
    return report([os.path.join(args.out, n) for n in (
        "rheology_mu_I.png", "rheology_mu_K.png", "rheology_regimes.png", "rheology_probes.png",
        "rheology_mu_K_fit.json")])
