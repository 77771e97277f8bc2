#!/usr/bin/env python3
"""How the lubrication criterion's log10 X = log10(A v / U_T) depends on the choices the study
does not state: the velocity scale (per grain or averaged over an RVE), the terminal velocity
(the drag law's at the grain's Reynolds number, or Stokes's), and the statistic (the largest
value or the 95th percentile over grains and frames).

    /usr/bin/python3 studies/lubrication_statistic.py RUN [RUN ...] [--rve 4] [--after 0 1.5]

RUN is a wet collapse's results folder (particles_*.h5 frames, summary.json with its
`lubrication` block, which holds shoal's own statistic: every grain's |u_f - v_p| at every log
row over the drag law's U_T, A = 1). The frames carry the grains' velocities, not the fluid's at
each grain, so this script uses |v_p| (the fluid's own speed is a few per cent of the grains'
in these collapses) per grain and averaged over cubic RVEs of `--rve` mean diameters (the
study's coarse-graining: 3-5 d), over frames from t_gate + after[0] to t_gate + after[1].
"""
import argparse
import math
import os
import sys

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "python"))
from shoal_post.results import Results, read_particles  # noqa: E402


def rve_means(x, speed, lo, size):
    """The mean speed of the grains in each occupied cubic RVE of edge `size`."""
    idx = np.floor((x - lo) / size).astype(np.int64)
    key = (idx[:, 0] * 100003 + idx[:, 1]) * 100003 + idx[:, 2]
    _, inverse, counts = np.unique(key, return_inverse=True, return_counts=True)
    sums = np.bincount(inverse, weights=speed)
    return sums / counts


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("runs", nargs="+")
    ap.add_argument("--rve", type=float, default=4.0)
    ap.add_argument("--after", type=float, nargs=2, default=[0.0, 1.5])
    a = ap.parse_args()
    print("run,velocity,terminal_velocity,U_T_m_per_s,max_log10_X,p95_log10_X")
    for run in a.runs:
        res = Results(run)
        s = res.require_summary()
        lub = s.get("lubrication", {})
        scene = res.require_scene()
        rho_s = scene["particles"]["material"]["density"]
        rho_f = scene["fluid"]["density"]
        mu_f = scene["fluid"]["viscosity"]
        t_gate = res.gate_time()
        lo = np.array(res.domain_box()[0])
        per_grain, per_rve = [], []
        d_mean = None
        for t, frame in res.frames():
            if not (t_gate + a.after[0] <= t <= t_gate + a.after[1]):
                continue
            g, _ = read_particles(frame, "position", "radius", "velocity")
            speed = np.linalg.norm(g["velocity"], axis=1)
            d_mean = 2 * g["radius"].mean()
            per_grain.append(speed)
            per_rve.append(rve_means(g["position"], speed, lo, a.rve * d_mean))
        if not per_grain:
            print("%s: no frames in the window" % run, file=sys.stderr)
            continue
        per_grain, per_rve = np.concatenate(per_grain), np.concatenate(per_rve)
        u_drag = lub.get("terminal_velocity_m_per_s")
        u_stokes = (rho_s - rho_f) * 9.81 * d_mean ** 2 / (18 * mu_f)
        name = os.path.normpath(run)
        if u_drag:
            print("%s,|u_f - v_p| per grain (shoal's),drag law,%.4f,%.2f,%.2f"
                  % (name, u_drag, lub.get("max_log10_X", math.nan), lub.get("p95_log10_X", math.nan)))
        for label, v in (("|v_p| per grain", per_grain), ("|v_p| RVE mean", per_rve)):
            v = v[v > 0]
            for ut_name, ut in (("drag law", u_drag), ("Stokes", u_stokes)):
                if not ut:
                    continue
                lx = np.log10(v / ut)
                print("%s,%s,%s,%.4f,%.2f,%.2f" % (name, label, ut_name, ut, lx.max(), np.percentile(lx, 95)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
