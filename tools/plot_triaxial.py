#!/usr/bin/env python3
"""Plot triaxial tests (cases/poromechanics/triaxial_*.toml): the isotropic unloading
(eps_v against p', stage means and the E fit) and the drained shear (eps_v against q, with the
slope the summary's beta uses), one curve per run.

usage: plot_triaxial.py OUT.png RUN_DIR[=LABEL] [RUN_DIR[=LABEL] ...]

Each RUN_DIR holds a finished run's triaxial.csv and summary.json. Needs numpy, matplotlib
(/usr/bin/python3 on the development machine).
"""
import csv
import json
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def load(run):
    with open(os.path.join(run, "summary.json")) as f:
        tri = json.load(f)["triaxial"]
    with open(os.path.join(run, "triaxial.csv")) as f:
        rows = list(csv.DictReader(f))
    cols = {k: np.array([float(r[k]) for r in rows]) for k in rows[0]} if rows else {}
    return tri, cols


def main(argv):
    if len(argv) < 3:
        sys.stderr.write(__doc__)
        return 2
    out, runs = argv[1], argv[2:]
    fig, (ax_p, ax_q) = plt.subplots(1, 2, figsize=(11, 4.2))
    for spec in runs:
        run, _, label = spec.partition("=")
        label = label or os.path.basename(os.path.normpath(run))
        tri, cols = load(run)
        stages = tri.get("isotropic_stages", [])
        p = np.array([s["mean_stress_Pa"] for s in stages]) / 1e3
        ev = np.array([s["eps_v"] for s in stages])
        e_fit = tri.get("compressibility_E_per_Pa", float("nan"))
        beta = tri.get("dilation_strength_beta", float("nan"))
        phi = tri.get("packing_fraction_loaded", float("nan"))
        line, = ax_p.plot(p, ev * 1e3, "o-", label="%s: phi %.3f, E %.2e 1/Pa" % (label, phi, e_fit))
        if len(p) > 1 and np.isfinite(e_fit):
            # the summary's least-squares line through the stage means
            pp = np.linspace(p.min(), p.max(), 2)
            b = np.mean(ev) - e_fit * np.mean(p * 1e3)
            ax_p.plot(pp, (e_fit * pp * 1e3 + b) * 1e3, "--", color=line.get_color(), lw=1)
        if cols:
            n_iso = len(tri.get("isotropic_stages", []))
            shear = cols["stage"] >= n_iso
            # without the file's last row: written as the shear stops, its wall forces are
            # those of walls already halted (q drops by a half there)
            shear[-1] = False
            if shear.any():
                q = cols["q_Pa"][shear] / 1e3
                e0 = cols["eps_v"][shear][0]
                evs = cols["eps_v"][shear] - e0
                ax_q.plot(q, evs * 1e3, "-", color=line.get_color(), lw=1,
                          label="%s: beta %.2f, peak q %.1f kPa" % (label, beta, tri.get("peak_q_Pa", 0) / 1e3))
                slope = tri.get("shear_dEps_v_dq_per_Pa")
                rng = tri.get("shear_fit_q_range_Pa")
                if slope and rng:
                    # the slope drawn from the first sample of the fitting range
                    at = int(np.argmax(q * 1e3 >= rng[0]))
                    qq = np.array([q[at] * 1e3, rng[1]])
                    ax_q.plot(qq / 1e3, (evs[at] + slope * (qq - qq[0])) * 1e3, "k:", lw=1)
    ax_p.set_xlabel("mean effective stress p' [kPa]")
    ax_p.set_ylabel("volumetric strain eps_v [1e-3] (compression > 0)")
    ax_p.set_title("isotropic unloading (stage means, E fit dashed)")
    ax_p.legend(fontsize=8)
    ax_q.set_xlabel("deviatoric stress q [kPa]")
    ax_q.set_ylabel("eps_v since the shear's start [1e-3]")
    ax_q.set_title("drained shear (slope for beta dotted)")
    ax_q.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    print("plot_triaxial: wrote", out)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
