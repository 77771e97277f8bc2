#!/usr/bin/env python3
"""Front position vs time of several column-collapse runs on one chart (issue 7).

usage: /usr/bin/python3 tools/plot_fronts.py RUN [RUN ...] --out FILE.png

Each RUN is a results folder of a scene with [runout] (timeseries.csv, summary.json); the
front is shown as (x_f - origin)/L_i against the time since the gate opened (the first gate's
open_time from scene.resolved.toml's summary, 0 if none).
"""
import argparse, csv, json, os, re, sys

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt


def gate_time(run):
    text = open(os.path.join(run, "scene.resolved.toml")).read()
    m = re.findall(r"open_time\s*=\s*([0-9.eE+-]+)", text)
    return min(float(x) for x in m) if m else 0.0


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", nargs="+")
    ap.add_argument("--out", required=True)
    a = ap.parse_args()
    fig, ax = plt.subplots(figsize=(6.5, 4))
    for run in a.runs:
        s = json.load(open(os.path.join(run, "summary.json")))
        ro = s["runout"]
        t0 = gate_time(run)
        rows = list(csv.DictReader(open(os.path.join(run, "timeseries.csv"))))
        t = [float(r["time_s"]) - t0 for r in rows]
        x = [(float(r["front_position_m"]) - ro["origin_m"]) / ro["column_length_m"] for r in rows]
        # Wet runs (a fluid in the summary) solid, dry dashed; labelled by scene, and by the
        # results folder when it says more (one scene run dry and wet).
        wet = "fluid_steps" in s
        name = s["scene"]
        folder = os.path.basename(os.path.normpath(run))
        if folder != name:
            name = "%s: %s" % (folder, name)
        ax.plot(t, x, "-" if wet else "--", label="%s (L_f/L_i %.2f)" % (name, s["runout_Lf_over_Li"]))
    ax.set_xlim(left=0)
    ax.set_xlabel("time since the gate opened [s]")
    ax.set_ylabel("front (x_f - x_0) / L_i")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(a.out, dpi=110)
    print("plot_fronts:", a.out)


if __name__ == "__main__":
    sys.exit(main())
