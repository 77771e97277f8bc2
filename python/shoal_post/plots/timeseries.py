"""plot-timeseries RESULTS: the time series and the last particle frame of any results folder.

Writes
  * RESULTS/energy.png   kinetic energy, translational and rotational, vs time (log y);
  * RESULTS/walls.png    vertical force on each wall (columns wall_<name>_f{x,y,z}_N) vs time,
                         with the weight of all grains of the last frame;
  * RESULTS/snapshot.png if particles_*.h5 exist: side view (x horizontal, y vertical) of the
                         last frame, grains drawn to scale and coloured by speed.
"Vertical" is the axis of domain.gravity in scene.resolved.toml (y when it is absent).
"""
import os

import numpy as np
from matplotlib.collections import EllipseCollection
from matplotlib.patches import Rectangle

from ..results import AXES, TIMESERIES, DataError, Results, read_particles
from . import plt, report, save


def plot_energy(ts, title, path, written):
    t = ts["time_s"]
    fig, ax = plt.subplots(figsize=(7, 4.5), constrained_layout=True)
    total = np.zeros_like(t)
    for column, label in (("kinetic_translational_J", "translational"), ("kinetic_rotational_J", "rotational")):
        if column in ts:
            y = ts[column]
            total = total + y
            ax.plot(t, np.where(y > 0, y, np.nan), "-", lw=1.5, label=label)
    ax.plot(t, np.where(total > 0, total, np.nan), "k--", lw=1, label="total kinetic")
    ax.set_yscale("log")
    if len(t) and t[-1] > t[0]:
        ax.set_xlim(t[0], t[-1])
    if not np.any(total > 0):
        ax.text(0.5, 0.5, "kinetic energy is zero throughout", transform=ax.transAxes, ha="center")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("kinetic energy [J]")
    ax.set_title("Kinetic energy: " + title)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    save(fig, path, written, dpi=120)


def wall_columns(ts):
    """Wall names in header order, from columns wall_<name>_f{x,y,z}_N."""
    return [c[len("wall_"):-len("_fx_N")] for c in ts.header if c.startswith("wall_") and c.endswith("_fx_N")]


def total_weight(frame_path, scene, vertical):
    """Vertical component of the weight of all grains of a frame [N], or None."""
    try:
        density = float(scene["particles"]["material"]["density"])
        g = float(scene["domain"]["gravity"][vertical])
        radius = read_particles(frame_path, "radius")[0]["radius"]
    except (KeyError, TypeError, ValueError, OSError):
        return None
    return density * 4.0 / 3.0 * np.pi * float(np.sum(radius ** 3)) * g


def plot_walls(ts, title, vertical, path, written, weight=None):
    t = ts["time_s"]
    c = AXES[vertical]
    fig, ax = plt.subplots(figsize=(7, 4.5), constrained_layout=True)
    names = wall_columns(ts)
    for name in names:
        column = "wall_%s_f%s_N" % (name, c)
        if column in ts:
            ax.plot(t, ts[column], lw=1.3, label=name)
    ax.axhline(0.0, color="0.5", lw=0.8)
    if weight:
        ax.axhline(weight, color="k", ls="--", lw=1, label="weight of all grains")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("force on wall, %s component (vertical) [N]" % c)
    ax.set_title("Wall forces: " + title)
    ax.grid(True, alpha=0.3)
    if names or weight:
        ax.legend(ncol=2 if len(names) > 4 else 1, fontsize="small")
    else:
        ax.text(0.5, 0.5, "no walls", transform=ax.transAxes, ha="center")
    save(fig, path, written, dpi=120)


def plot_snapshot(results, frame_path, title, path, written):
    g, t = read_particles(frame_path, "position", "radius", "speed")
    pos, radius, speed = g["position"], g["radius"], g["speed"]
    box = results.domain_box()
    aspect = 1.0
    if box is not None and box[1][0] > box[0][0]:
        aspect = (box[1][1] - box[0][1]) / (box[1][0] - box[0][0])
    height = 6.5
    width = float(np.clip(0.85 * height / max(aspect, 1e-3) + 2.4, 5.0, 14.0))
    fig, ax = plt.subplots(figsize=(width, height), constrained_layout=True)
    if len(pos):
        order = np.argsort(pos[:, 2])  # draw the grains nearest the viewer (largest z) last
        grains = EllipseCollection(2 * radius[order], 2 * radius[order], np.zeros(len(order)),
                                   units="xy", offsets=pos[order, :2], offset_transform=ax.transData,
                                   cmap="viridis", edgecolors="k", linewidths=0.2)
        grains.set_array(speed[order])
        ax.add_collection(grains)
        fig.colorbar(grains, ax=ax, label="speed [m/s]", shrink=0.8)
    if box is not None:
        lo, hi = box
        ax.add_patch(Rectangle((lo[0], lo[1]), hi[0] - lo[0], hi[1] - lo[1], fill=False, ec="0.3", lw=1))
        pad = 0.02 * max(hi[0] - lo[0], hi[1] - lo[1])
        ax.set_xlim(lo[0] - pad, hi[0] + pad)
        ax.set_ylim(lo[1] - pad, hi[1] + pad)
    elif len(pos):
        r = radius.max()
        ax.set_xlim(pos[:, 0].min() - r, pos[:, 0].max() + r)
        ax.set_ylim(pos[:, 1].min() - r, pos[:, 1].max() + r)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title("%s\n%s, t = %.4g s, %d grains" % (title, os.path.basename(frame_path), t, len(pos)),
                 fontsize="medium")
    save(fig, path, written, dpi=120)


def add_arguments(parser):
    parser.add_argument("results", metavar="RESULTS", help="output folder of shoal run")


def main(args):
    results = Results(args.results)
    if not results.has(TIMESERIES):
        raise DataError("%s not found (is %s a shoal results folder?)" % (results.path(TIMESERIES), args.results))
    ts = results.timeseries
    if "time_s" not in ts:
        raise DataError("%s has no time_s column" % ts.path)
    title = results.title()
    written = []
    plot_energy(ts, title, results.path("energy.png"), written)
    frame = results.last_frame()
    vertical = results.vertical_axis()
    weight = total_weight(frame, results.scene, vertical) if frame else None
    plot_walls(ts, title, vertical, results.path("walls.png"), written, weight)
    if frame:
        plot_snapshot(results, frame, title, results.path("snapshot.png"), written)
    return report(written)
