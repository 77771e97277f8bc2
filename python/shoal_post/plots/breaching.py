"""plot-breaching ANALYSIS [--times 0.01 0.1 0.4 0.8] [--out FILE.png]: excess pore pressure
ahead of the retreating face vs You et al. (2012).

ANALYSIS is the folder `shoal analyze RUN --breaching ...` wrote (RUN/analysis, or RUN itself):
its breaching.csv and breaching.json. Plots the measured excess pore pressure of the examined
bin row against the distance x_hat from the face (Lagrangian, moving with the face) at the frames
nearest the given times after the gate opened, with the analytic curve for the measured v, fitted
eta, s0 and the given E, beta, k; prints the RMS difference measured - analytic per frame as CSV.
Default --out: ANALYSIS/breaching.png.
"""
import os

import numpy as np

from ..results import ANALYSIS, DataError, Results
from . import plt, report, save


def add_arguments(parser):
    parser.add_argument("analysis", metavar="ANALYSIS", help="RUN/analysis (or RUN) after shoal analyze --breaching")
    parser.add_argument("--times", type=float, nargs="*", default=[0.01, 0.1, 0.4, 0.8],
                        help="times after the gate opened [s]")
    parser.add_argument("--out", help="figure path (default ANALYSIS/breaching.png)")


def main(args):
    folder = args.analysis
    if not os.path.exists(os.path.join(folder, "breaching.json")) and os.path.isdir(os.path.join(folder, ANALYSIS)):
        folder = os.path.join(folder, ANALYSIS)
    results = Results(folder)
    info = results.json("breaching.json")
    if not results.has("breaching.csv"):
        raise DataError("%s: no breaching.csv (%s)" % (folder, info.get("error", "shoal analyze --breaching?")))
    rows = results.table("breaching.csv")
    t = rows["time_s"]
    times = sorted(set(t.tolist()))
    t0 = info["face_times_s"][0]
    fig, ax = plt.subplots(figsize=(6.5, 4))
    for want in args.times:
        tt = min(times, key=lambda x: abs(x - t0 - want))
        sel = rows.where(t == tt)
        ax.plot(sel["x_hat_m"] * 1e3, sel["excess_pore_pressure_Pa"], "o-", label="shoal t - t_gate = %.2f s" % (tt - t0))
        ax.plot(sel["x_hat_m"] * 1e3, sel["analytic_Pa"], "k--", lw=0.8)
    ax.plot([], [], "k--", lw=0.8, label="You et al. (2012), delta = %.2g" % info.get("delta", float("nan")))
    ax.set_xlabel("distance from the face x_hat [mm]")
    ax.set_ylabel("excess pore pressure [Pa]")
    ax.set_title("row at %.1f mm: v = %.3g m/s, E = %.3g 1/Pa, beta = %.3g, k = %.3g m2" % (
        info["row_height_m"] * 1e3, -info["face_velocity_m_per_s"], info["compressibility_E_per_Pa"],
        info["dilation_strength_beta"], info["permeability_m2"]), fontsize=7)
    ax.legend(fontsize=7)
    fig.tight_layout()
    # RMS difference measured - analytic per frame (the quantified comparison).
    print("time_after_gate_s,rms_difference_Pa,points")
    for tt in times:
        sel = rows.where(t == tt)
        d = sel["excess_pore_pressure_Pa"] - sel["analytic_Pa"]
        if d.size:
            print("%.3f,%.4g,%d" % (tt - t0, float(np.sqrt(np.mean(d * d))), d.size))
    written = []
    save(fig, args.out or os.path.join(folder, "breaching.png"), written)
    return report(written)
