"""plot-triaxial RESULTS[=LABEL] [RESULTS[=LABEL] ...] [--out FILE.png]: triaxial tests
(cases/poromechanics/triaxial_*.toml), one curve per run: the isotropic unloading (eps_v against
p', stage means and the E fit) and the drained shear (eps_v against q, with the slope the
summary's beta uses).

Each RESULTS holds a finished run's triaxial.csv and summary.json. Default --out:
triaxial.png in the first folder.
"""
import os

import numpy as np

from ..results import Results
from . import plt, report, save


def add_arguments(parser):
    parser.add_argument("runs", nargs="+", metavar="RESULTS[=LABEL]")
    parser.add_argument("--out", help="figure path (default RESULTS/triaxial.png of the first run)")


def main(args):
    fig, (ax_p, ax_q) = plt.subplots(1, 2, figsize=(11, 4.2))
    first = None
    for spec in args.runs:
        run, _, label = spec.partition("=")
        first = first or run
        label = label or os.path.basename(os.path.normpath(run))
        results = Results(run)
        tri = results.require_summary()["triaxial"]
        cols = results.table("triaxial.csv", allow_empty=True)
        stages = tri.get("isotropic_stages", [])
        p = np.array([s["mean_stress_Pa"] for s in stages]) / 1e3
        ev = np.array([s["eps_v"] for s in stages])
        # null where the run has no such stage (e.g. a specimen compacted but not unloaded)
        e_fit, beta, phi = (float("nan") if tri.get(k) is None else tri[k] for k in (
            "compressibility_E_per_Pa", "dilation_strength_beta", "packing_fraction_loaded"))
        line, = ax_p.plot(p, ev * 1e3, "o-", label="%s: phi %.3f, E %.2e 1/Pa" % (label, phi, e_fit))
        if len(p) > 1 and np.isfinite(e_fit):
            # the summary's least-squares line through the stage means
            pp = np.linspace(p.min(), p.max(), 2)
            b = np.mean(ev) - e_fit * np.mean(p * 1e3)
            ax_p.plot(pp, (e_fit * pp * 1e3 + b) * 1e3, "--", color=line.get_color(), lw=1)
        if len(cols):
            shear = cols["stage"] >= len(stages)
            # without the file's last row: written as the shear stops, its wall forces are
            # those of walls already halted (q drops by a half there)
            shear[-1] = False
            if shear.any():
                q = cols["q_Pa"][shear] / 1e3
                evs = cols["eps_v"][shear] - cols["eps_v"][shear][0]
                ax_q.plot(q, evs * 1e3, "-", color=line.get_color(), lw=1,
                          label="%s: beta %.2f, peak q %.1f kPa" % (label, beta, (tri.get("peak_q_Pa") or 0) / 1e3))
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
    written = []
    save(fig, args.out or os.path.join(first, "triaxial.png"), written, dpi=120)
    return report(written)
