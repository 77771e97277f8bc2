#!/usr/bin/env python3
"""Plot the time series and the last particle frame of a shoal results folder.

Usage: /usr/bin/python3 tools/plot_timeseries.py RESULTS_DIR

Reads RESULTS_DIR/timeseries.csv (written by `shoal run`) and writes
  * RESULTS_DIR/energy.png   kinetic energy, translational and rotational, vs time (log y);
  * RESULTS_DIR/walls.png    vertical force on each wall (columns wall_<name>_f{x,y,z}_N) vs time;
  * RESULTS_DIR/snapshot.png if particles_*.h5 exist: side view (x horizontal, y vertical) of the
                             last frame, grains drawn to scale and coloured by speed.
"Vertical" is the axis of domain.gravity in scene.resolved.toml (y when it is absent).
Prints the paths it wrote. Exit status: 0 on success, 1 on unreadable data, 2 on a usage error
or missing numpy/matplotlib (h5py only for the snapshot).
"""

import argparse
import csv
import glob
import importlib.util
import json
import os
import sys
import xml.etree.ElementTree as ET

try:
    import numpy as np
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import EllipseCollection
    from matplotlib.patches import Rectangle
except ImportError as error:  # e.g. a pyenv python without Debian's python3-matplotlib
    sys.stderr.write("plot_timeseries: needs numpy and matplotlib (%s); try /usr/bin/python3 %s\n"
                     % (error, sys.argv[0]))
    sys.exit(2)

AXES = "xyz"


class DataError(Exception):
    pass


def read_timeseries(path):
    """Returns {column: np.array} from a shoal timeseries.csv."""
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    if not rows:
        raise DataError("%s is empty" % path)
    header, data = rows[0], [r for r in rows[1:] if r]
    if not data:
        raise DataError("%s has a header but no rows" % path)
    try:
        values = np.array([[float(x) for x in row] for row in data], dtype=float)
    except ValueError as error:
        raise DataError("%s: %s" % (path, error))
    if values.shape[1] != len(header):
        raise DataError("%s: %d columns in the header, %d in the rows" % (path, len(header), values.shape[1]))
    return {name: values[:, i] for i, name in enumerate(header)}


def read_resolved_scene(results):
    path = os.path.join(results, "scene.resolved.toml")
    if not os.path.exists(path):
        return {}
    try:
        import tomllib
    except ImportError:  # Python < 3.11
        return {}
    try:
        with open(path, "rb") as f:
            return tomllib.load(f)
    except (OSError, ValueError):
        return {}


def scene_title(results, scene):
    name = scene.get("scene", {}).get("name")
    summary = os.path.join(results, "summary.json")
    if os.path.exists(summary):
        try:
            with open(summary) as f:
                s = json.load(f)
            name = name or s.get("scene")
            return "%s (%s grains)" % (name or os.path.basename(os.path.abspath(results)),
                                       s.get("n_particles", "?"))
        except (OSError, ValueError):
            pass
    return name or os.path.basename(os.path.abspath(results))


def vertical_axis(scene):
    g = scene.get("domain", {}).get("gravity")
    try:
        g = [float(x) for x in g]
    except (TypeError, ValueError):
        return 1
    if len(g) != 3 or not any(g):
        return 1
    return int(np.argmax(np.abs(g)))


def length_in_metres(value, scene):
    """A resolved-scene length: a number in metres or a string "N d"."""
    if isinstance(value, (int, float)):
        return float(value)
    text = str(value).strip()
    if text.endswith("d"):
        d = scene.get("scene", {}).get("reference_diameter")
        if d is not None:
            return float(text[:-1]) * float(d)
    raise ValueError(text)


def domain_box(scene):
    try:
        lo = [length_in_metres(v, scene) for v in scene["domain"]["lo"]]
        hi = [length_in_metres(v, scene) for v in scene["domain"]["hi"]]
        return np.array(lo), np.array(hi)
    except (KeyError, TypeError, ValueError):
        return None


def plot_energy(ts, title, path):
    t = ts["time_s"]
    fig, ax = plt.subplots(figsize=(7, 4.5), constrained_layout=True)
    curves = [("kinetic_translational_J", "translational", "-"),
              ("kinetic_rotational_J", "rotational", "-")]
    total = np.zeros_like(t)
    for column, label, style in curves:
        if column in ts:
            y = ts[column]
            total = total + y
            ax.plot(t, np.where(y > 0, y, np.nan), style, lw=1.5, label=label)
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
    fig.savefig(path, dpi=120)
    plt.close(fig)


def wall_columns(ts):
    """Wall names in header order, from columns wall_<name>_f{x,y,z}_N."""
    names = []
    for column in ts:
        if column.startswith("wall_") and column.endswith("_fx_N"):
            names.append(column[len("wall_"):-len("_fx_N")])
    return names


def total_weight(frame_path, scene, vertical):
    """Vertical component of the weight of all grains of a frame [N], or None."""
    try:
        import h5py

        density = float(scene["particles"]["material"]["density"])
        g = float(scene["domain"]["gravity"][vertical])
        with h5py.File(frame_path, "r") as h:
            radius = h["radius"][()]
    except (ImportError, KeyError, TypeError, ValueError, OSError):
        return None
    return density * 4.0 / 3.0 * np.pi * float(np.sum(radius ** 3)) * g


def plot_walls(ts, title, vertical, path, weight=None):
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
    fig.savefig(path, dpi=120)
    plt.close(fig)


def last_frame(results):
    """The last frame of the run: the last file particles.xmf references, else the highest number."""
    xmf = os.path.join(results, "particles.xmf")
    if os.path.exists(xmf):
        try:
            names = []
            for item in ET.parse(xmf).getroot().iter("DataItem"):
                if item.attrib.get("Format", "").upper() == "HDF" and item.text:
                    names.append(item.text.strip().split(":", 1)[0])
            if names and os.path.exists(os.path.join(results, names[-1])):
                return os.path.join(results, names[-1])
        except ET.ParseError:
            pass
    frames = sorted(glob.glob(os.path.join(results, "particles_*.h5")))
    return frames[-1] if frames else None


def plot_snapshot(frame_path, scene, title, path):
    import h5py

    with h5py.File(frame_path, "r") as h:
        pos = h["position"][()]
        radius = h["radius"][()]
        if "speed" in h:
            speed = h["speed"][()]
        else:
            speed = np.linalg.norm(h["velocity"][()], axis=1)
        t = float(h.attrs.get("time", np.nan))
    box = domain_box(scene)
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
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("results", metavar="RESULTS_DIR", help="output folder of shoal run")
    args = parser.parse_args(argv)
    results = args.results
    csv_path = os.path.join(results, "timeseries.csv")
    if not os.path.isfile(csv_path):
        sys.stderr.write("plot_timeseries: %s not found (is %s a shoal results folder?)\n" % (csv_path, results))
        return 2
    try:
        ts = read_timeseries(csv_path)
        if "time_s" not in ts:
            raise DataError("%s has no time_s column" % csv_path)
        scene = read_resolved_scene(results)
        title = scene_title(results, scene)
        written = []
        energy = os.path.join(results, "energy.png")
        plot_energy(ts, title, energy)
        written.append(energy)
        frame = last_frame(results)
        vertical = vertical_axis(scene)
        walls = os.path.join(results, "walls.png")
        plot_walls(ts, title, vertical, walls, total_weight(frame, scene, vertical) if frame else None)
        written.append(walls)
        if frame:
            if importlib.util.find_spec("h5py") is None:
                sys.stderr.write("plot_timeseries: cannot draw %s: h5py is missing; try /usr/bin/python3\n"
                                 % frame)
                return 2
            snapshot = os.path.join(results, "snapshot.png")
            plot_snapshot(frame, scene, title, snapshot)
            written.append(snapshot)
    except (DataError, OSError, KeyError) as error:
        sys.stderr.write("plot_timeseries: %s\n" % error)
        return 1
    for path in written:
        print(path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
