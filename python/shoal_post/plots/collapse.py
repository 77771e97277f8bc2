"""plot-collapse RESULTS [--times 0.04 0.4] [--figures DIR]: a column-collapse run (a scene
with [runout]).

Writes into RESULTS:
  front.png         front position and deposit height vs time (timeseries.csv), over L_i, H_i
  deposit.png       the deposit thickness vs x of the last particle frame, binned by shoal's own
                    rule (shoal_post.deposit: grain volume / (bin x domain width x packing)),
                    with the front summary.json reports
  snapshot_<t>.png  side views coloured by speed at the frames nearest the given times
A run still going (no summary.json yet) gets its side views only. With --figures DIR, also
copies each PNG to DIR/<scene name>_<file> (e.g. docs/figures/quick_dry_dense_front.png).
"""
import re
import sys

from ..deposit import Rule
from ..results import DataError, Results, read_particles
from . import copy_to_figures, plt, report, save


def snapshots(results, times, written):
    """Side views coloured by speed at the frames nearest `times`."""
    frames = results.frames()
    for want in times if frames else []:
        tf, path = min(frames, key=lambda f: abs(f[0] - want))
        g, _ = read_particles(path, "position", "speed")
        x = g["position"]
        fig, ax = plt.subplots(figsize=(8, 2.6))
        sc = ax.scatter(x[:, 0], x[:, 1], c=g["speed"], s=4, cmap="viridis")
        ax.set_aspect("equal")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.set_title("t = %.3f s (frame nearest %.3f s)" % (tf, want))
        fig.colorbar(sc, ax=ax, label="speed [m/s]")
        fig.tight_layout()
        save(fig, results.path("snapshot_%s.png" % re.sub(r"\W", "_", "%.3f" % want)), written)


def add_arguments(parser):
    parser.add_argument("results", metavar="RESULTS")
    parser.add_argument("--times", type=float, nargs="*", default=[0.04, 0.4],
                        help="times of the side views [s] (default 0.04 0.4, the study's figure times)")
    parser.add_argument("--figures", metavar="DIR", help="also copy the PNGs here, prefixed with the scene name")


def main(args):
    results = Results(args.results)
    written = []
    summary = results.summary
    if summary is None:
        results.require_scene()
        print("plot-collapse: %s has no summary.json (still running?): side views only" % args.results,
              file=sys.stderr)
        snapshots(results, args.times, written)
        return report(copy_to_figures(written, args.figures, results.name))
    if "runout" not in summary:
        raise DataError("%s has no runout section (a scene without [runout])" % args.results)
    rule = Rule(results)
    ts = results.timeseries
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot(ts["time_s"], rule.runout(ts["front_position_m"]), label="front  L(t)/L_i")
    ax.plot(ts["time_s"], ts["deposit_height_m"] / rule.column_height, label="height  H(t)/H_i")
    ax.set_xlabel("t [s]")
    ax.legend()
    ax.set_title("%s: L_f/L_i = %.2f, H_f/H_i = %.2f" % (summary["scene"], summary["runout_Lf_over_Li"],
                                                          summary["height_Hf_over_Hi"]))
    fig.tight_layout()
    save(fig, results.path("front.png"), written)

    last = results.last_frame()
    if last:
        g, t = read_particles(last, "position", "radius")
        thick, edges = rule.profile(g["position"], g["radius"])
        fig, ax = plt.subplots(figsize=(7, 3))
        ax.step(rule.runout(edges[:-1]), thick / rule.column_height, where="post")
        ax.axvline(rule.runout(summary["front_position_final_m"]), color="k", ls="--", label="front")
        ax.set_xlabel("(x - x_0) / L_i")
        ax.set_ylabel("deposit thickness / H_i")
        ax.set_title("deposit at t = %.3f s" % t, fontsize=9)
        ax.legend()
        fig.tight_layout()
        save(fig, results.path("deposit.png"), written)
        snapshots(results, args.times, written)
    return report(copy_to_figures(written, args.figures, summary["scene"]))
