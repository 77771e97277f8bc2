#!/usr/bin/env python3
"""Excess pore pressure ahead of the retreating face vs You et al. (2012) (issue 9).

usage: /usr/bin/python3 tools/plot_breaching.py RUN/analysis [--times 0.01 0.1 0.4 0.8] [--out FILE.png]

Reads breaching.csv and breaching.json written by
`shoal analyze RUN --breaching --triaxial T/summary.json --permeability K/summary.json`
and plots the measured excess pore pressure of the examined bin row against the distance
x_hat from the face (Lagrangian, moving with the face) at the frames nearest the given times
after the gate opened, with the analytic curve for the measured v, fitted eta, s0 and the given
E, beta, k.
"""
import argparse, csv, json, os, sys

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("analysis")
    ap.add_argument("--times", type=float, nargs="*", default=[0.01, 0.1, 0.4, 0.8])
    ap.add_argument("--out")
    a = ap.parse_args()
    info = json.load(open(os.path.join(a.analysis, "breaching.json")))
    if "error" in info and not os.path.exists(os.path.join(a.analysis, "breaching.csv")):
        print("plot_breaching:", info["error"])
        return 1
    rows = list(csv.DictReader(open(os.path.join(a.analysis, "breaching.csv"))))
    t = np.array([float(r["time_s"]) for r in rows])
    times = sorted(set(t))
    t0 = info["face_times_s"][0]
    fig, ax = plt.subplots(figsize=(6.5, 4))
    for want in a.times:
        tt = min(times, key=lambda x: abs(x - t0 - want))
        sel = [r for r in rows if float(r["time_s"]) == tt]
        x = np.array([float(r["x_hat_m"]) for r in sel])
        ax.plot(x * 1e3, [float(r["excess_pore_pressure_Pa"]) for r in sel], "o-", label="shoal t - t_gate = %.2f s" % (tt - t0))
        ax.plot(x * 1e3, [float(r["analytic_Pa"]) for r in sel], "k--", lw=0.8)
    ax.plot([], [], "k--", lw=0.8, label="You et al. (2012), delta = %.2g" % info.get("delta", float("nan")))
    ax.set_xlabel("distance from the face x_hat [mm]")
    ax.set_ylabel("excess pore pressure [Pa]")
    ax.set_title("row at %.1f mm: v = %.3g m/s, E = %.3g 1/Pa, beta = %.3g, k = %.3g m2" % (
        info["row_height_m"] * 1e3, -info["face_velocity_m_per_s"], info["compressibility_E_per_Pa"],
        info["dilation_strength_beta"], info["permeability_m2"]), fontsize=7)
    ax.legend(fontsize=7)
    fig.tight_layout()
    # RMS difference measured - analytic per frame (the "quantified" comparison).
    print("time_after_gate_s,rms_difference_Pa,points")
    for tt in times:
        sel = [r for r in rows if float(r["time_s"]) == tt]
        d = np.array([float(r["excess_pore_pressure_Pa"]) - float(r["analytic_Pa"]) for r in sel])
        if d.size:
            print("%.3f,%.4g,%d" % (tt - t0, float(np.sqrt(np.mean(d * d))), d.size))
    out = a.out or os.path.join(a.analysis, "breaching.png")
    fig.savefig(out, dpi=110)
    print("plot_breaching:", out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
