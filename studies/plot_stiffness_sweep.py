#!/usr/bin/env python3
"""Runout and cost of a dry column collapse vs Young's modulus (stiffness sweep).

Command (docs/figures/stiffness_sweep.png and the stiffness table of docs/validation.md, "Stiffness
sweep"; the runs: cases/column_collapse/README.md, "Stiffness sweep"):
    /usr/bin/python3 studies/plot_stiffness_sweep.py results/sweep/E1e* --table --out docs/figures/stiffness_sweep.png

usage: /usr/bin/python3 studies/plot_stiffness_sweep.py RUN_DIR [RUN_DIR ...]
           [--out docs/figures/stiffness_sweep.png] [--table] [--at 0.3]

Each RUN_DIR is a `shoal run` output of the same collapse scene at a different
`particles.material.youngs_modulus` (read back from scene.resolved.toml). Draws
L_f/L_i and H_f/H_i vs E (left; the band: deposit thresholds 1 d ... 0.25 d)
and the cost vs E (right: wall time per simulated second, steps to the stop,
steps per simulated second). With
--table, prints a Markdown table (E, dt, steps, simulated time, wall time,
threads, L_f/L_i, H_f/H_i, the front's mean and range over the last 0.1 s, front
and height at a common time (--at, default 0.3 s: runs capped by t_end), and
L_f/L_i recomputed from the last frame (shoal_post.deposit) with
deposit thresholds of 0.25, 0.5 and 1 mean diameters, to show how much the
front definition moves the number).
"""
import argparse
import os
import sys

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "python"))
from shoal_post.deposit import Rule  # noqa: E402
from shoal_post.plots import plt  # noqa: E402
from shoal_post.results import read_particles  # noqa: E402


def load(d, at):
    rule = Rule(d)
    results = rule.results
    s = results.require_summary()
    E = float(results.scene["particles"]["material"]["youngs_modulus"])
    alt = {}
    last = results.last_frame()
    if last:
        g, _ = read_particles(last, "position", "radius")
        dmean = 2.0 * float(np.mean(g["radius"]))
        for m in (0.25, 0.5, 1.0):
            alt[m] = rule.runout(rule.front(g["position"], g["radius"], m * dmean))
    # the front over the last 0.1 s before the stop (stop_when_still's window): it
    # flickers by a few bins as grains at the tip start and stop rolling
    ts = results.timeseries
    t = ts["time_s"]
    front = rule.runout(ts["front_position_m"])
    tail = front[t >= t[-1] - 0.1]
    near = int(np.argmin(np.abs(t - at)))
    at_t = (float(front[near]), float(ts["deposit_height_m"][near]) / rule.column_height)
    return dict(E=E, dir=d, at=at_t, tail=(float(np.mean(tail)), float(tail.min()), float(tail.max())), dt=s["dt_s"],
                steps=s["steps"], t=s["simulated_time_s"], wall=s["wall_time_s"], threads=s["threads"],
                n=s["n_particles"], Lf=s["runout_Lf_over_Li"], Hf=s["height_Hf_over_Hi"], stopped=s["stopped_by"],
                alt=alt)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", nargs="+")
    ap.add_argument("--out", default="docs/figures/stiffness_sweep.png")
    ap.add_argument("--table", action="store_true")
    ap.add_argument("--at", type=float, default=0.3, help="also tabulate the front and height at this time [s]")
    args = ap.parse_args()
    rows = sorted((load(d, args.at) for d in args.runs), key=lambda r: r["E"])
    E = np.array([r["E"] for r in rows])

    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 3.8))
    a1.semilogx(E, [r["Lf"] for r in rows], "o-", label="L_f / L_i (threshold 0.5 d)")
    if all(r["alt"] for r in rows):
        a1.fill_between(E, [r["alt"][1.0] for r in rows], [r["alt"][0.25] for r in rows], color="C0", alpha=0.15,
                        label="L_f / L_i, threshold 1 d ... 0.25 d")
    a1.semilogx(E, [r["Hf"] for r in rows], "s-", label="H_f / H_i")
    a1.axvline(1e10, color="0.6", ls=":", label="study's E (10 GPa)")
    a1.set_xlabel("Young's modulus E [Pa]")
    a1.set_ylabel("final runout / height")
    a1.set_title("dry collapse, %d grains, aspect 0.8" % rows[0]["n"])
    a1.set_ylim(0.6, 3.6)
    a1.legend(fontsize=8, loc="center right")
    a2.loglog(E, [r["wall"] / r["t"] for r in rows], "o-", label="wall time per simulated second [s]")
    a2.loglog(E, [r["steps"] / 1e3 for r in rows], "s--", label="steps / 1000 (to the stop)")
    a2.loglog(E, [1.0 / r["dt"] / 1e3 for r in rows], "^:",
              label="steps per simulated second / 1000")
    a2.set_xlabel("Young's modulus E [Pa]")
    a2.set_title("cost (%d OpenMP thread%s)" % (rows[0]["threads"], "" if rows[0]["threads"] == 1 else "s"))
    a2.legend(fontsize=8)
    fig.tight_layout()
    os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
    fig.savefig(args.out, dpi=110)
    print(args.out)
    if args.table:
        print("| E [Pa] | dt [s] | steps | simulated [s] | wall [s] | threads | L_f/L_i | H_f/H_i |"
              " L_f/L_i mean [min, max] over the last 0.1 s | L_f/L_i, H_f/H_i at t = %g s |"
              " L_f/L_i at threshold 0.25 / 0.5 / 1 d | stopped by |" % args.at)
        print("|---|---|---|---|---|---|---|---|---|---|---|---|")
        for r in rows:
            alt = " / ".join("%.2f" % r["alt"][m] for m in (0.25, 0.5, 1.0)) if r["alt"] else "-"
            print("| %.0e | %.3g | %d | %.3f | %.0f | %d | %.2f | %.2f | %.2f [%.2f, %.2f] | %.2f, %.2f | %s | %s |" % (
                r["E"], r["dt"], r["steps"], r["t"], r["wall"], r["threads"], r["Lf"], r["Hf"], r["tail"][0],
                r["tail"][1], r["tail"][2], r["at"][0], r["at"][1], alt, r["stopped"]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
