#!/usr/bin/env python3
"""mu(I) sweep of the dry shear cell, mu(I_v) sweep of the wet one.

Commands (docs/figures/shear_cell_mu_I.png and shear_cell_mu_Iv.png; the wet run's table and fit
copied to docs/data/shear_sweep_wet.csv and docs/data/mu_Iv_fit.json; docs/validation.md,
"Shear cell"):
    /usr/bin/python3 studies/shear_sweep.py --inertial 0.003,0.01,0.03,0.1,0.3 --strain 3
    /usr/bin/python3 studies/shear_sweep.py --wet --viscous 0.001,0.003,0.01,0.03,0.1 --strain 3

Runs cases/rheology/shear_cell_dry.toml at imposed inertial numbers, each for a shear strain
of `--strain` after the compression stage, collects the steady-state inertial_number,
friction_mu (tau/P), friction_shear_plane (sigma_xy/sigma_yy), friction_mu_wall and
packing_fraction from each summary.json into OUT/shear_sweep.csv, fits
mu(I) = mu_s + (mu_2 - mu_s)/(1 + I_0/I) with `shoal fit` (to both friction definitions) and
writes OUT/mu_I_fit.json and (with matplotlib) docs/figures/shear_cell_mu_I.png.

  /usr/bin/python3 studies/shear_sweep.py --out results/shear_sweep [--inertial 0.003,0.01,0.03,0.1,0.3]

--wet: cases/rheology/shear_cell_wet.toml (affine liquid of mu_f = 1 Pa s) at imposed viscous numbers (--viscous),
OUT = results/shear_sweep_wet, viscous_number in the table, mu(I_v) fitted with the contact part of
Boyer et al. (2011), mu_1 + (mu_2 - mu_1)/(1 + I_0/I_v) (the contact stress leaves out the fluid's
own I_v + 5/2 phi_m I_v^1/2), figure docs/figures/shear_cell_mu_Iv.png.
"""
import argparse
import csv
import json
import math
import os
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(ROOT, "python"))
from shoal_post.results import Results  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--wet", action="store_true", help="the wet cell at imposed viscous numbers")
    ap.add_argument("--out", default=None)
    ap.add_argument("--shoal", default=os.path.join(ROOT, "build", "shoal"))
    ap.add_argument("--scene", default=None)
    ap.add_argument("--inertial", default="0.003,0.01,0.03,0.1,0.3")
    ap.add_argument("--viscous", default="0.001,0.003,0.01,0.03,0.1", help="--wet: imposed viscous numbers")
    ap.add_argument("--viscosity", type=float, default=1.0, help="--wet: the scene's fluid viscosity [Pa s]")
    ap.add_argument("--strain", type=float, default=3.0, help="shear strain per run (averages from strain 1)")
    ap.add_argument("--threads", default="2")
    ap.add_argument("--rerun", action="store_true", help="rerun even where a finished run of the same length exists")
    ap.add_argument("--figure", default=os.path.join(ROOT, "docs", "figures", "shear_cell_mu_I.png"))
    args = ap.parse_args()
    wet = args.wet
    args.out = args.out or os.path.join(ROOT, "results", "shear_sweep_wet" if wet else "shear_sweep")
    args.scene = args.scene or os.path.join(ROOT, "cases", "rheology", "shear_cell_%s.toml" % ("wet" if wet else "dry"))
    if wet:
        args.figure = args.figure.replace("shear_cell_mu_I.png", "shear_cell_mu_Iv.png")
    os.makedirs(args.out, exist_ok=True)
    rows = []
    pressure, density, diameter, gap, compress = 1000.0, 2500.0, 1e-3, 0.0176, 0.1
    numbers = args.viscous if wet else args.inertial
    for number in [float(s) for s in numbers.split(",")]:
        rate = number * pressure / args.viscosity if wet else number * math.sqrt(pressure / density) / diameter
        I = rate * diameter / math.sqrt(pressure / density)
        # An impulsive start: the layer needs a strain of about phi I^2 (H/d)^2 / (2 mu) to take up the
        # plate's momentum (rho phi H U / 2 per area at a shear stress mu P); averages start well after.
        accel = 0.6 * I * I * (gap / diameter) ** 2 / (2 * 0.4)
        strain = args.strain + 4 * accel
        steady = 1.0 + 3 * accel
        t_end = compress + strain / rate
        run_dir = os.path.join(args.out, ("Iv_%g" if wet else "I_%g") % number)
        key = "shear_cell.viscous_number" if wet else "shear_cell.inertial_number"
        # The contact time at the grains' relative speeds: faster shear, shorter contacts.
        impact = max(0.5, 2.0 * rate * diameter)
        cmd = [args.shoal, "run", args.scene, "-o", run_dir, "-q", "--threads", args.threads,
               "--set", "%s=%g" % (key, number), "--set", "time.t_end=%g" % t_end,
               "--set", "time.impact_velocity=%g" % impact, "--set", "shear_cell.steady_strain=%g" % steady,
               "--set", "output.log_interval=%g" % (t_end / 400), "--set", "output.interval=%g" % (t_end / 6),
               "--set", "coarse_grain.interval=%g" % (t_end / 6)]
        s = Results(run_dir).summary or {}
        # Reused when a finished run of (within 2%) this length is there (--rerun: always run).
        if abs(s.get("simulated_time_s", -1) - t_end) > 0.02 * t_end or args.rerun:
            print("[shear_sweep] %s = %g: t_end = %.3g s, averages from strain %.2f" % ("I_v" if wet else "I", number, t_end, steady), flush=True)
            subprocess.run(cmd, check=True)
            s = Results(run_dir).require_summary()
        else:
            print("[shear_sweep] %g: reusing %s" % (number, run_dir), flush=True)
        sc = s["shear_cell"]
        row = {"imposed_viscous_number": number, "viscous_number": sc.get("viscous_number", float("nan"))} if wet else {}
        rows.append(dict(row, **{"imposed_inertial_number": 0.0 if wet else number, "inertial_number": sc["inertial_number"],
                     "inertial_number_std": sc["inertial_number_std"], "friction": sc["friction_mu"],
                     "friction_std": sc["friction_mu_std"], "friction_shear_plane": sc["friction_shear_plane"],
                     "friction_mu_wall": sc["friction_mu_wall"], "packing_fraction": sc["packing_fraction"],
                     "core_pressure_Pa": sc["core_pressure_Pa"], "shear_strain": sc["shear_strain"], "steady_from_strain": steady,
                     "wall_time_s": s["wall_time_s"]}))
    table = os.path.join(args.out, "shear_sweep.csv")
    with open(table, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0].keys()))
        w.writeheader()
        w.writerows(rows)
    # Fits: tau/P (friction) and sigma_xy/sigma_yy (the usual mu of plane-shear studies).
    fits = {}
    for label, column in (("tau_over_P", "friction"), ("shear_plane", "friction_shear_plane")):
        tmp = os.path.join(args.out, "fit_%s.csv" % label)
        with open(tmp, "w") as f:
            # wet: the mu_i form in I_v is the contact part of Boyer's mu(I_v)
            f.write("inertial_number,friction\n")
            for r in rows:
                f.write("%.10g,%.10g\n" % (r["viscous_number" if wet else "inertial_number"], r[column]))
        out = subprocess.run([args.shoal, "fit", tmp, "--law", "mu_i"], capture_output=True, text=True)
        fits[label] = json.loads(out.stdout) if out.stdout.strip() else {"error": out.stderr}
        f = fits[label]
        if "I_0" in f and f["I_0"] > 10 * max(r["viscous_number" if wet else "inertial_number"] for r in rows):
            # No saturation inside the sweep: only mu_s and the initial slope are determined.
            f["degenerate"] = ("mu_2 and I_0 are not constrained (mu still rises linearly at the largest I); "
                               "the initial slope (mu_2 - mu_s)/I_0 is")
            f["slope_dmu_dI"] = (f["mu_2"] - f["mu_s"]) / f["I_0"]
    result = {"scene": os.path.relpath(args.scene, ROOT), "runs": rows, "fits": fits,
              "command": ("python3 studies/shear_sweep.py --wet --viscous %s --strain %g" % (args.viscous, args.strain) if wet
                          else "python3 studies/shear_sweep.py --inertial %s --strain %g" % (args.inertial, args.strain))}
    if wet:
        result["fit_law"] = "contact part of Boyer et al. 2011: mu_1 + (mu_2 - mu_1)/(1 + I_0/I_v) (names mu_s, mu_2, I_0)"
    with open(os.path.join(args.out, "mu_Iv_fit.json" if wet else "mu_I_fit.json"), "w") as f:
        json.dump(result, f, indent=2)
    print(json.dumps(fits, indent=2))
    try:
        import numpy as np
        from shoal_post.plots import plt
    except ImportError:
        print("[shear_sweep] no matplotlib: figure skipped")
        return
    fig, ax = plt.subplots(1, 2, figsize=(9, 3.6))
    I = np.array([r["viscous_number" if wet else "inertial_number"] for r in rows])
    name = "I_v" if wet else "I"
    grid = np.logspace(math.log10(I.min() / 2), math.log10(max(I.max() * 2, 0.5)), 100)
    for label, column, marker in (("tau/P", "friction", "o"), ("sigma_xy/sigma_yy", "friction_shear_plane", "s")):
        ax[0].plot(I, [r[column] for r in rows], marker, label="shoal " + label)
        fit = fits["tau_over_P" if column == "friction" else "shear_plane"]
        if "mu_s" in fit:
            text = ("fit: mu_s %.3f, slope %.2f (no saturation)" % (fit["mu_s"], fit["slope_dmu_dI"])
                    if "degenerate" in fit else "fit: mu_s %.3f, mu_2 %.3f, I_0 %.3f" % (fit["mu_s"], fit["mu_2"], fit["I_0"]))
            ax[0].plot(grid, fit["mu_s"] + (fit["mu_2"] - fit["mu_s"]) / (1 + fit["I_0"] / grid), "-", label=text)
    ax[0].plot(I, [r["friction_mu_wall"] for r in rows], "x", label="plate F_x/F_y")
    if wet:  # Boyer et al. 2011 (PMMA/polystyrene in a viscous fluid): contact part and total
        ax[0].plot(grid, 0.32 + (0.7 - 0.32) / (1 + 0.005 / grid), "k--", lw=0.8, label="Boyer et al. 2011, contact part")
        ax[0].plot(grid, 0.32 + (0.7 - 0.32) / (1 + 0.005 / grid) + grid + 2.5 * 0.585 * np.sqrt(grid), "k:", lw=0.8,
                   label="Boyer et al. 2011, total")
    else:
        ax[0].plot(grid, 0.383 + (0.643 - 0.383) / (1 + 0.279 / grid), "k--", lw=0.8, label="Jop et al. 2006 (glass beads)")
    if wet:
        ax[0].set_ylim(0.3, 1.0)
    ax[0].set_xscale("log"); ax[0].set_xlabel(name); ax[0].set_ylabel("mu"); ax[0].legend(fontsize=7)
    ax[1].plot(I, [r["packing_fraction"] for r in rows], "o", label="shoal (core)")
    if wet:
        ax[1].plot(grid, 0.585 / (1 + np.sqrt(grid)), "k--", lw=0.8, label="Boyer et al. 2011, phi_m/(1 + I_v^1/2)")
        ax[1].legend(fontsize=7)
    ax[1].set_xscale("log"); ax[1].set_xlabel(name); ax[1].set_ylabel("packing fraction (core)")
    fig.suptitle("Wet shear cell (cases/rheology/shear_cell_wet.toml), mu_f = %g Pa s, mu_p = 0.5, P = 1 kPa" % args.viscosity
                 if wet else "Dry shear cell (cases/rheology/shear_cell_dry.toml), mu_p = 0.5, P = 1 kPa", fontsize=9)
    fig.tight_layout()
    os.makedirs(os.path.dirname(args.figure), exist_ok=True)
    fig.savefig(args.figure, dpi=120)
    print("[shear_sweep] figure", args.figure)


if __name__ == "__main__":
    sys.exit(main())
