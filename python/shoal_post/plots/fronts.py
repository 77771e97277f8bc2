"""plot-fronts RESULTS [RESULTS ...] [--out FILE.png]: the fronts of several column-collapse
runs on one chart.

Each RESULTS is a results folder of a scene with [runout]; the front is shown as
(x_f - origin)/L_i against the time since the gate opened (the first gate's open_time in the
resolved scene, 0 if none). Wet runs (a fluid in the summary) solid, dry dashed; a run still
going is drawn to its last row. Default --out: fronts.png in the first folder.
"""
import os

from ..deposit import Rule
from ..results import Results
from . import plt, report, save


def add_arguments(parser):
    parser.add_argument("runs", nargs="+", metavar="RESULTS")
    parser.add_argument("--out", help="figure path (default RESULTS/fronts.png of the first run)")


def main(args):
    fig, ax = plt.subplots(figsize=(6.5, 4))
    for run in args.runs:
        results = Results(run)
        rule = Rule(results)
        ts = results.timeseries
        s = results.summary or {}
        wet = "fluid_steps" in s or "fluid" in results.scene
        name = results.name
        folder = os.path.basename(os.path.normpath(run))
        if folder != name:  # labelled by scene, and by the folder when it says more (one scene dry and wet)
            name = "%s: %s" % (folder, name)
        label = "%s (L_f/L_i %.2f)" % (name, s["runout_Lf_over_Li"]) if "runout_Lf_over_Li" in s else \
            "%s (running, t = %.3f s)" % (name, ts["time_s"][-1])
        ax.plot(ts["time_s"] - results.gate_time(), rule.runout(ts["front_position_m"]), "-" if wet else "--",
                label=label)
    ax.set_xlim(left=0)
    ax.set_xlabel("time since the gate opened [s]")
    ax.set_ylabel("front (x_f - x_0) / L_i")
    ax.legend(fontsize=8)
    fig.tight_layout()
    written = []
    save(fig, args.out or os.path.join(args.runs[0], "fronts.png"), written)
    return report(written)
