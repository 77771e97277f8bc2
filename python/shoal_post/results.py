"""The one reader of a shoal results folder (what `shoal run --out DIR` writes; docs/user-guide.md,
"Outputs").

    from shoal_post import Results
    r = Results("results/quick_dry_dense")
    r.summary["runout_Lf_over_Li"]        # summary.json (None while the run goes on)
    r.timeseries["front_position_m"]      # timeseries.csv, a Table: column name -> numpy array
    r.scene["runout"]["column_length"]    # scene.resolved.toml (tomllib)
    r.length("10 d")                      # a resolved scene's length in metres
    r.frames()                            # [(time, path)] of particles_*.h5, in order
    r.nearest_frame("fields", 0.4)        # the fields_*.h5 nearest t = 0.4 s
    r.checkpoint()                        # checkpoint.bin's arrays by name

Every file name of the results contract is spelled here once (the constants below); the rest of
the package and the studies go through this module.
"""
import csv
import glob
import json
import math
import os
import re
import xml.etree.ElementTree as ET

import numpy as np

SCENE = "scene.resolved.toml"
SUMMARY = "summary.json"
TIMESERIES = "timeseries.csv"
PROBES = "probes.csv"
CHECKPOINT = "checkpoint.bin"
PACKING = "packing.h5"
ANALYSIS = "analysis"  # `shoal analyze DIR` writes DIR/analysis/
FRAME_KINDS = ("particles", "fields", "cg")  # <kind>_NNNNNN.h5, indexed by <kind>.xmf
AXES = "xyz"

# How a run that did not run to its end says so in summary.json's stopped_by.
UNFINISHED = (None, "", "interrupted", "non_finite")


class DataError(Exception):
    """A results file that is missing, empty or not what the contract says."""


class Table(dict):
    """A CSV table with a header row: column name -> numpy array (float where every value of the
    column parses as a number, empty cells as NaN; else an array of strings), in header order."""

    def __init__(self, path, header, rows):
        super().__init__()
        self.path = path
        self.header = list(header)
        self.n = len(rows)
        for i, name in enumerate(self.header):
            cells = [row[i] for row in rows]
            try:
                self[name] = np.array([float(c) if c.strip() else math.nan for c in cells], dtype=float)
            except ValueError:
                self[name] = np.array(cells, dtype=object)

    def __len__(self):  # rows, not columns
        return self.n

    def row(self, i):
        """Row i (negative from the end) as {column: value}."""
        return {name: self[name][i] for name in self.header}

    def last(self):
        return self.row(-1) if self.n else None

    def rows(self):
        return [self.row(i) for i in range(self.n)]

    def where(self, mask):
        """The rows where mask (a boolean array) holds, as a new Table."""
        t = Table.__new__(Table)
        dict.__init__(t, {k: v[mask] for k, v in self.items()})
        t.path, t.header, t.n = self.path, self.header, int(np.count_nonzero(mask))
        return t


def read_table(path, allow_empty=False):
    """A CSV file with a header row as a Table; DataError when it is missing, empty, has no rows
    (unless allow_empty) or rows of another width than the header (but for a last row cut short:
    a running run's table may end in the row being written, which is left out)."""
    try:
        with open(path, newline="") as f:
            rows = list(csv.reader(f))
    except OSError as error:
        raise DataError("cannot read %s: %s" % (path, error.strerror or error))
    if not rows:
        raise DataError("%s is empty" % path)
    header, data = rows[0], [r for r in rows[1:] if r]
    if data and len(data[-1]) != len(header):
        data.pop()  # a row the run is writing right now (the tables are appended as it goes)
    if not data and not allow_empty:
        raise DataError("%s has a header but no rows" % path)
    for k, r in enumerate(data):
        if len(r) != len(header):
            raise DataError("%s: %d columns in the header, %d in row %d" % (path, len(header), len(r), k + 1))
    return Table(path, header, data)


def read_json(path):
    try:
        with open(path) as f:
            return json.load(f)
    except OSError as error:
        raise DataError("cannot read %s: %s" % (path, error.strerror or error))
    except ValueError as error:
        raise DataError("%s: %s" % (path, error))


def read_summary(folder):
    """FOLDER/summary.json as a dict (DataError when it is missing or malformed)."""
    return read_json(os.path.join(folder, SUMMARY))


def read_scene(path):
    """A TOML scene file (e.g. scene.resolved.toml) as a dict."""
    import tomllib

    try:
        with open(path, "rb") as f:
            return tomllib.load(f)
    except OSError as error:
        raise DataError("cannot read %s: %s" % (path, error.strerror or error))
    except ValueError as error:
        raise DataError("%s: %s" % (path, error))


def finished(summary):
    """Whether a summary (or None) is that of a run that ran to its own end."""
    return bool(summary) and summary.get("stopped_by") not in UNFINISHED


def length_in_metres(value, scene):
    """A resolved-scene length: a number in metres or a string "N d" (scene.reference_diameter)."""
    if isinstance(value, (int, float)):
        return float(value)
    text = str(value).strip()
    if text.endswith("d"):
        d = scene.get("scene", {}).get("reference_diameter")
        if d is not None:
            return float(text[:-1]) * float(d)
    try:
        return float(text)
    except ValueError:
        raise ValueError("%r is not a length (a number, or \"N d\" with scene.reference_diameter)" % text)


def frame_number(path):
    m = re.search(r"_(\d+)\.h5$", path)
    return int(m.group(1)) if m else -1


def frame_time(path):
    import h5py

    with h5py.File(path, "r") as h:
        return float(h.attrs["time"])


class Results:
    """A shoal results folder. Files are read when first asked for and kept."""

    def __init__(self, folder):
        self.folder = folder
        self._cache = {}

    def __repr__(self):
        return "Results(%r)" % self.folder

    # -- paths -------------------------------------------------------------------------------------

    def path(self, *names):
        return os.path.join(self.folder, *names)

    def has(self, *names):
        return os.path.exists(self.path(*names))

    def _cached(self, key, load):
        if key not in self._cache:
            self._cache[key] = load()
        return self._cache[key]

    # -- scene and summary -------------------------------------------------------------------------

    @property
    def scene(self):
        """scene.resolved.toml as a dict ({} when it is missing or unreadable)."""
        def load():
            try:
                return read_scene(self.path(SCENE))
            except (DataError, ImportError):
                return {}
        return self._cached("scene", load)

    def require_scene(self):
        scene = self.scene
        if not scene:
            raise DataError("%s has no readable %s (is it a shoal results folder?)" % (self.folder, SCENE))
        return scene

    @property
    def summary(self):
        """summary.json as a dict, or None where the run has not written one (still going, or
        killed); DataError when the file is malformed."""
        def load():
            return read_summary(self.folder) if self.has(SUMMARY) else None
        return self._cached("summary", load)

    def require_summary(self):
        if self.summary is None:
            raise DataError("%s has no %s (still running?)" % (self.folder, SUMMARY))
        return self.summary

    @property
    def finished(self):
        return finished(self.summary)

    @property
    def stopped_by(self):
        return (self.summary or {}).get("stopped_by")

    @property
    def name(self):
        """The scene's name (resolved scene, else summary.json), else the folder's name."""
        return (self.scene.get("scene", {}).get("name") or (self.summary or {}).get("scene")
                or os.path.basename(os.path.normpath(self.folder)))

    def title(self):
        """"<scene> (<n> grains)" for plot titles."""
        n = (self.summary or {}).get("n_particles")
        return "%s (%s grains)" % (self.name, n) if n is not None else self.name

    # -- tables ------------------------------------------------------------------------------------

    @property
    def timeseries(self):
        """timeseries.csv (DataError when missing or empty)."""
        return self._cached("timeseries", lambda: read_table(self.path(TIMESERIES)))

    @property
    def probes(self):
        """probes.csv, or None for a run without [[probe]]s."""
        return self._cached("probes", lambda: read_table(self.path(PROBES)) if self.has(PROBES) else None)

    def table(self, *names, allow_empty=False):
        """Any other CSV of the folder, e.g. table("triaxial.csv"), table("analysis", "cg_probes.csv")."""
        return self._cached(("table",) + names, lambda: read_table(self.path(*names), allow_empty))

    def json(self, *names):
        """Any other JSON of the folder, e.g. json("analysis", "breaching.json")."""
        return self._cached(("json",) + names, lambda: read_json(self.path(*names)))

    # -- the scene's geometry ----------------------------------------------------------------------

    def length(self, value):
        return length_in_metres(value, self.scene)

    def domain_box(self):
        """(lo, hi) numpy 3-vectors of the domain in metres, or None."""
        try:
            lo = [self.length(v) for v in self.scene["domain"]["lo"]]
            hi = [self.length(v) for v in self.scene["domain"]["hi"]]
            return np.array(lo), np.array(hi)
        except (KeyError, TypeError, ValueError):
            return None

    def vertical_axis(self):
        """The axis of domain.gravity (0, 1, 2; y when it is absent or zero)."""
        g = self.scene.get("domain", {}).get("gravity")
        try:
            g = [float(x) for x in g]
        except (TypeError, ValueError):
            return 1
        if len(g) != 3 or not any(g):
            return 1
        return int(np.argmax(np.abs(g)))

    def gate_time(self):
        """The earliest open_time of the scene's walls (the gate), 0 when no wall opens."""
        times = []
        for wall in self.scene.get("wall", []) or []:
            t = wall.get("open_time") if isinstance(wall, dict) else None
            if isinstance(t, (int, float)) and math.isfinite(t):
                times.append(float(t))
        return min(times) if times else 0.0

    def runout(self):
        """The deposit rule and column geometry of a scene with [runout], as summary.json's
        `runout` names them (origin_m, column_length_m, column_height_m, bin_m, packing,
        threshold_m, median_bins) plus flow_axis and up_axis (0, 1, 2). From summary.json where the
        run has one, else from the resolved scene (a run still going). DataError without [runout]."""
        ro = self.scene.get("runout")
        summary = self.summary
        if summary is not None and "runout" in summary:
            out = dict(summary["runout"])
        elif ro is not None:
            box = self.domain_box()
            out = {"column_length_m": self.length(ro["column_length"]),
                   "column_height_m": self.length(ro["column_height"])}
            out["origin_m"] = self.length(ro["origin"]) if "origin" in ro else (
                float(box[0][0]) if box is not None else 0.0)
            for key, name in (("bin", "bin_m"), ("threshold", "threshold_m")):
                if key in ro:
                    out[name] = self.length(ro[key])
            if "packing" in ro:
                out["packing"] = float(ro["packing"])
            if "median_bins" in ro:
                out["median_bins"] = int(ro["median_bins"])
        else:
            raise DataError("%s: the scene has no [runout] section" % self.folder)
        ro = ro or {}
        out["flow_axis"] = AXES.index(ro.get("flow_axis", "x"))
        out["up_axis"] = AXES.index(ro.get("up_axis", "y"))
        return out

    # -- frames ------------------------------------------------------------------------------------

    def frame_paths(self, kind="particles"):
        """<kind>_NNNNNN.h5 of the folder in frame order; for "cg", those of `shoal analyze`'s
        analysis/ folder where the run wrote none itself."""
        paths = sorted(glob.glob(self.path("%s_*.h5" % kind)), key=frame_number)
        if not paths and kind == "cg":
            paths = sorted(glob.glob(self.path(ANALYSIS, "cg_*.h5")), key=frame_number)
        return paths

    def frames(self, kind="particles"):
        """[(time, path)] of the folder's <kind> frames, in frame order."""
        return self._cached(("frames", kind), lambda: [(frame_time(p), p) for p in self.frame_paths(kind)])

    def nearest_frame(self, kind, t):
        """The path of the <kind> frame nearest time t, or None."""
        frames = self.frames(kind)
        return min(frames, key=lambda f: abs(f[0] - t))[1] if frames else None

    def last_frame(self, kind="particles"):
        """The run's last frame: the last file <kind>.xmf references, else the highest number."""
        xmf = self.path("%s.xmf" % kind)
        if os.path.exists(xmf):
            try:
                names = [item.text.strip().split(":", 1)[0] for item in ET.parse(xmf).getroot().iter("DataItem")
                         if item.attrib.get("Format", "").upper() == "HDF" and item.text]
                if names and self.has(names[-1]):
                    return self.path(names[-1])
            except ET.ParseError:
                pass
        paths = self.frame_paths(kind)
        return paths[-1] if paths else None

    def checkpoint(self):
        """checkpoint.bin's arrays by name (shoal_post.checkpoint)."""
        from .checkpoint import read_checkpoint

        return read_checkpoint(self.path(CHECKPOINT))


def read_particles(path, *names):
    """A particle frame's datasets (default: position, radius, id) and its time:
    ({name: array}, time). A missing /speed is computed from /velocity."""
    import h5py

    names = names or ("position", "radius", "id")
    out = {}
    with h5py.File(path, "r") as h:
        for name in names:
            if name == "speed" and "speed" not in h:
                out[name] = np.linalg.norm(h["velocity"][()], axis=1)
            else:
                out[name] = h[name][()]
        t = float(h.attrs.get("time", math.nan))
    return out, t


def read_grid(path, name):
    """A grid frame's field (fields_*.h5, cg_*.h5) shaped (nz, ny, nx[, 3]), with the grid:
    (array, {"origin", "spacing", "cells", "time"})."""
    import h5py

    with h5py.File(path, "r") as h:
        a = np.array(h[name])
        cells = [int(c) for c in h.attrs["cells"]]
        grid = {"origin": np.array(h.attrs["origin"], dtype=float), "spacing": np.array(h.attrs["spacing"], dtype=float),
                "cells": cells, "time": float(h.attrs["time"])}
    if a.size in (cells[0] * cells[1] * cells[2], 3 * cells[0] * cells[1] * cells[2]):
        a = a.reshape((cells[2], cells[1], cells[0]) + (() if a.size == cells[0] * cells[1] * cells[2] else (3,)))
    return a, grid


def grid_names(path):
    """Every dataset name of a grid frame (groups walked)."""
    import h5py

    names = []
    with h5py.File(path, "r") as h:
        h.visititems(lambda n, o: names.append(n) if isinstance(o, h5py.Dataset) else None)
    return names
