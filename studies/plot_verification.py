#!/usr/bin/env python3
"""Figures of docs/validation.md from the numbers the verification tests record.

Commands (docs/figures/fluid_convergence.png, poisson_iterations.png, cavity_re100.png,
cavity_re1000.png, suspensions.png from docs/data/*_OpenMP.csv):
    SHOAL_VALIDATION_DIR=docs/data build/tests/verification_openmp --gtest_filter='Poisson*:Fluid*:Cavity*'
    /usr/bin/python3 studies/plot_verification.py docs/data docs/figures

    SHOAL_VALIDATION_DIR=docs/data build/tests/verification_openmp --gtest_filter='Suspension*'

Reads <table>_<Backend>.csv files (the first backend found per table) and writes
fluid_convergence.png, poisson_iterations.png, cavity_re100.png, cavity_re1000.png and,
from the CFD-DEM suspension tests, suspensions.png (hindered settling, fixed bed vs Ergun).
"""
import csv
import glob
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "python"))
from shoal_post.plots import plt  # noqa: E402


def table(folder, name):
    """The rows of the first <name>_<Backend>.csv in folder (strings, as the test wrote them), or None."""
    files = sorted(glob.glob(os.path.join(folder, name + "_*.csv")))
    if not files:
        return None
    with open(files[0], newline="") as f:
        return list(csv.DictReader(f))


def slope_guide(ax, hs, e0, order, label):
    h0 = max(hs)
    ax.loglog([h0, min(hs)], [e0, e0 * (min(hs) / h0) ** order], "k:", lw=1, label=label)


def convergence(folder, out):
    fig, ax = plt.subplots(figsize=(6.2, 4.6))
    hs_all = []
    rows = table(folder, "poisson_convergence")
    if rows:
        for case, label in (("variable_eps_walls", "Poisson, variable eps, walls"),
                            ("anisotropic_periodic", "Poisson, 3:2:1 cells, periodic")):
            pts = [(float(r["h"]), float(r["max_error"])) for r in rows if r["case"] == case]
            if pts:
                ax.loglog(*zip(*pts), "o-", label=label)
                hs_all += [p[0] for p in pts]
    rows = table(folder, "poiseuille")
    if rows:
        pts = [(1.0 / float(r["n"]), float(r["max_error_over_umax"])) for r in rows]
        ax.loglog(*zip(*pts), "s-", label="plane Poiseuille (error / u_max)")
        hs_all += [p[0] for p in pts]
    rows = table(folder, "taylor_green")
    if rows:
        for lim, label in (("van_leer", "Taylor-Green, van Leer"), ("none", "Taylor-Green, unlimited")):
            pts = [(1.0 / float(r["n"]), float(r["velocity_error"]))
                   for r in rows if r["limiter"] == lim]
            if pts:
                ax.loglog(*zip(*pts), "^-", label=label + " (velocity, t = 1)")
    if hs_all:
        slope_guide(ax, hs_all, 0.5 * max(1e-2, 1e-3), 2, "second order")
    ax.set_xlabel("h / L (cells across: 1/h)")
    ax.set_ylabel("max error")
    ax.set_title("shoal fluid solver: error vs grid spacing")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(os.path.join(out, "fluid_convergence.png"), dpi=130)
    plt.close(fig)


def iterations(folder, out):
    rows = table(folder, "poisson_iterations")
    if not rows:
        return
    n = [int(r["n"]) for r in rows]
    it = [int(r["iterations"]) for r in rows]
    fig, ax = plt.subplots(figsize=(5.2, 3.8))
    ax.semilogx(n, it, "o-", base=2, label="MG-preconditioned CG")
    jac = table(folder, "poisson_jacobi")
    if jac:
        ax.semilogx([32], [int(jac[0]["jacobi_cg_iterations"])], "rs", base=2, label="Jacobi-preconditioned CG")
    ax.set_xlabel("cells per axis (n^3 grid)")
    ax.set_ylabel("iterations to |r|/|b| = 1e-10")
    ax.set_ylim(0, None)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title("pressure solve: iterations vs grid")
    fig.tight_layout()
    fig.savefig(os.path.join(out, "poisson_iterations.png"), dpi=130)
    plt.close(fig)


def cavity(folder, out, re):
    rows = table(folder, "cavity_re%d" % re)
    if not rows:
        return
    fig, axes = plt.subplots(1, 2, figsize=(9, 4.2))
    for ax, line, xl, yl in ((axes[0], "u_vertical", "u / U on x = 0.5", "y / L"),
                             (axes[1], "v_horizontal", "x / L", "v / U on y = 0.5")):
        sim = [(float(r["coordinate"]), float(r["shoal"])) for r in rows if r["line"] == line and r["shoal"]]
        ref = [(float(r["coordinate"]), float(r["ghia"])) for r in rows if r["line"] == line and r["ghia"]]
        if line == "u_vertical":
            ax.plot([p[1] for p in sim], [p[0] for p in sim], "-", label="shoal 128^2")
            ax.plot([p[1] for p in ref], [p[0] for p in ref], "ko", mfc="none", label="Ghia et al. 1982")
        else:
            ax.plot([p[0] for p in sim], [p[1] for p in sim], "-", label="shoal 128^2")
            ax.plot([p[0] for p in ref], [p[1] for p in ref], "ko", mfc="none", label="Ghia et al. 1982")
        ax.set_xlabel(xl)
        ax.set_ylabel(yl)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle("lid-driven cavity, Re = %d" % re)
    fig.tight_layout()
    fig.savefig(os.path.join(out, "cavity_re%d.png" % re), dpi=130)
    plt.close(fig)


def suspensions(folder, out):
    hs, fb = table(folder, "hindered_settling"), table(folder, "fixed_bed")
    if not hs and not fb:
        return
    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4.4))
    if hs:
        eps = [float(r["eps"]) for r in hs]
        vt = float(hs[0]["terminal_m_per_s"])
        a.plot(eps, [float(r["settling_predicted_m_per_s"]) / vt for r in hs], "k-", label="drag law: eps s / v_t")
        a.plot(eps, [float(r["settling_measured_m_per_s"]) / vt for r in hs], "o", label="shoal: grains")
        a.plot(eps, [float(r["slip_predicted_m_per_s"]) / vt for r in hs], "k--", label="drag law: slip s / v_t")
        a.plot(eps, [float(r["slip_measured_m_per_s"]) / vt for r in hs], "s", mfc="none", label="shoal: slip")
        a.plot(eps, [float(r["richardson_zaki_slip_m_per_s"]) / vt for r in hs], ":", label="eps^4.14 (RZ, Re -> 0)")
        a.set_xlabel("fluid fraction eps")
        a.set_ylabel("velocity / v_t (isolated grain, %.3f m/s)" % vt)
        a.set_title("hindered settling, Syamlal-O'Brien, d = 1 mm in water")
        a.legend(fontsize=8)
    if fb:
        laws = []
        for r in fb:
            if r["law"] not in laws:
                laws.append(r["law"])
        for k, law in enumerate(laws):
            rows = [r for r in fb if r["law"] == law]
            re = [float(r["reynolds"]) for r in rows]
            erg = [float(r["gradient_ergun_Pa_per_m"]) for r in rows]
            line, = b.plot(re, [float(r["gradient_law_Pa_per_m"]) / e for r, e in zip(rows, erg)], "-", label=law)
            b.plot(re, [float(r["gradient_measured_Pa_per_m"]) / e for r, e in zip(rows, erg)], "o",
                   color=line.get_color())
        b.axhline(1.0, color="k", lw=0.8)
        b.axhspan(0.9, 1.1, color="0.9")
        b.set_xscale("log")
        b.set_xlabel("particle Reynolds number rho U d / mu")
        b.set_ylabel("pressure gradient / Ergun")
        b.set_title("fixed bed eps = %.3f: law (lines), shoal (dots)" % float(fb[0]["eps"]))
        b.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(os.path.join(out, "suspensions.png"), dpi=130)
    plt.close(fig)


def main():
    if len(sys.argv) != 3:
        sys.stderr.write(__doc__)
        return 2
    folder, out = sys.argv[1], sys.argv[2]
    os.makedirs(out, exist_ok=True)
    convergence(folder, out)
    iterations(folder, out)
    for re in (100, 1000):
        cavity(folder, out, re)
    suspensions(folder, out)
    print("plot_verification: figures in %s" % out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
