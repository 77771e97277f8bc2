#!/usr/bin/env python3
"""Plots of a column-collapse run (a scene with a [runout] section).

usage: /usr/bin/python3 tools/plot_collapse.py RESULTS_DIR [--times 0.04 0.4] [--figures DIR]

Writes into RESULTS_DIR:
  front.png    front position and deposit height vs time (timeseries.csv)
  deposit.png  final deposit thickness vs x, from the last particle frame
               (binned like shoal's own front: grain volume / (bin area * packing))
  snapshot_<t>.png  side views coloured by speed at the frames nearest the given times
With --figures DIR, also copies each of them to DIR/<scene name>_<file> (e.g.
docs/figures/quick_dry_dense_front.png).
"""
import argparse
import csv
import glob
import json
import os
import re
import shutil
import sys

import matplotlib

matplotlib.use("Agg")
import h5py  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def frames(folder):
    out = []
    for path in sorted(glob.glob(os.path.join(folder, "particles_*.h5"))):
        with h5py.File(path, "r") as h:
            out.append((float(h.attrs["time"]), path))
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("results")
    ap.add_argument("--times", type=float, nargs="*", default=[0.04, 0.4])
    ap.add_argument("--figures", help="also copy the PNGs here, prefixed with the scene name")
    args = ap.parse_args()
    d = args.results
    if not os.path.exists(os.path.join(d, "summary.json")):
        # A run still going (or interrupted) has no summary yet: its side views only.
        import tomllib
        with open(os.path.join(d, "scene.resolved.toml"), "rb") as f:
            name = tomllib.load(f)["scene"]["name"]
        print("plot_collapse: %s has no summary.json (still running?): side views only" % d, file=sys.stderr)
        written = snapshots(d, frames(d), args.times)
        copy_and_print(written, args.figures, name)
        return 0
    with open(os.path.join(d, "summary.json")) as f:
        summary = json.load(f)
    if "runout" not in summary:
        print("plot_collapse: %s has no runout section (scene without [runout])" % d, file=sys.stderr)
        return 2
    ro = summary["runout"]
    rows = list(csv.DictReader(open(os.path.join(d, "timeseries.csv"))))
    t = np.array([float(r["time_s"]) for r in rows])
    front = np.array([float(r["front_position_m"]) for r in rows])
    height = np.array([float(r["deposit_height_m"]) for r in rows])
    written = []

    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot(t, (front - ro["origin_m"]) / ro["column_length_m"], label="front  L(t)/L_i")
    ax.plot(t, height / ro["column_height_m"], label="height  H(t)/H_i")
    ax.set_xlabel("t [s]")
    ax.legend()
    ax.set_title("%s: L_f/L_i = %.2f, H_f/H_i = %.2f" % (summary["scene"], summary["runout_Lf_over_Li"],
                                                          summary["height_Hf_over_Hi"]))
    fig.tight_layout()
    written.append(os.path.join(d, "front.png"))
    fig.savefig(written[-1], dpi=110)

    fr = frames(d)
    if fr:
        with h5py.File(fr[-1][1], "r") as h:
            x = h["position"][:]
            r = h["radius"][:]
        width = float(np.ptp(x[:, 2]) + 2 * r.max())
        edges = np.arange(0.0, x[:, 0].max() + ro["bin_m"], ro["bin_m"])
        vol, _ = np.histogram(x[:, 0], bins=edges, weights=4.0 / 3.0 * np.pi * r ** 3)
        thick = vol / (ro["bin_m"] * width * ro["packing"])
        fig, ax = plt.subplots(figsize=(7, 3))
        ax.step(edges[:-1] / ro["column_length_m"], thick / ro["column_height_m"], where="post")
        ax.axvline((summary["front_position_final_m"] - ro["origin_m"]) / ro["column_length_m"], color="k", ls="--",
                   label="front")
        ax.set_xlabel("x / L_i")
        ax.set_ylabel("deposit thickness / H_i")
        ax.legend()
        fig.tight_layout()
        written.append(os.path.join(d, "deposit.png"))
        fig.savefig(written[-1], dpi=110)
        written += snapshots(d, fr, args.times)
    copy_and_print(written, args.figures, summary["scene"])
    return 0


def snapshots(d, fr, times):
    """Side views coloured by speed at the frames nearest `times`; the PNGs written."""
    written = []
    for want in times if fr else []:
        tf, path = min(fr, key=lambda f: abs(f[0] - want))
        with h5py.File(path, "r") as h:
            x = h["position"][:]
            s = h["speed"][:]
        fig, ax = plt.subplots(figsize=(8, 2.6))
        sc = ax.scatter(x[:, 0], x[:, 1], c=s, s=4, cmap="viridis")
        ax.set_aspect("equal")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.set_title("t = %.3f s (frame nearest %.3f s)" % (tf, want))
        fig.colorbar(sc, ax=ax, label="speed [m/s]")
        fig.tight_layout()
        written.append(os.path.join(d, "snapshot_%s.png" % re.sub(r"\W", "_", "%.3f" % want)))
        fig.savefig(written[-1], dpi=110)
        plt.close(fig)
    return written


def copy_and_print(written, figures, scene):
    """Copies the PNGs into `figures` (prefixed with the scene's name) and prints every path."""
    if figures:
        os.makedirs(figures, exist_ok=True)
        for w in list(written):
            copy = os.path.join(figures, "%s_%s" % (scene, os.path.basename(w)))
            shutil.copyfile(w, copy)
            written.append(copy)
    for w in written:
        print(w)


if __name__ == "__main__":
    sys.exit(main())
