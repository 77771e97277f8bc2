#!/usr/bin/env python3
"""Numerical sensitivity of a quick submerged collapse: runout and early excess pore
pressure with the CFD cell halved and doubled (and halved in x and y only, which keeps the
thin z axis's cells over 3 d), the DEM step factor halved and doubled, and the fluid step's
CFL limits halved and doubled, each with its cost.

Command (docs/data/sensitivity_quick_wet_loose.csv and sensitivity_quick_wet_dense.csv, charted
by studies/plot_sensitivity.py into docs/figures/sensitivity_quick_wet_*.png; docs/validation.md,
"Numerical sensitivity"):

    /usr/bin/python3 studies/sensitivity.py build/shoal cases/column_collapse/quick_wet_loose.toml \
        results/sensitivity docs/data/sensitivity_quick_wet_loose.csv

Every run is `shoal run SCENE --set ...` with one knob changed (OMP_NUM_THREADS from the
environment, default 1). "fluid CFL" scales all three limits of the fluid step together
(fluid.cfl, coupling.particle_cfl, coupling.relaxation_cfl): which one binds depends on the
scene, and summary.json counts the steps each limited. The scene's own fluid.cells are read
from the scene file (halving the cell doubles every count; doubling it halves them, at least 1).
Writes a CSV and prints a Markdown table. Wall times are only comparable between runs made
under the same load; the step counts are not load-dependent.

Environment: SENSITIVITY_ONLY="name;name" runs only those variants; SENSITIVITY_JOBS=N runs N
variants at once (each with OMP_NUM_THREADS threads: on 2 cores, 2 jobs of 1 thread). A variant
whose folder already holds a finished run (summary.json not stopped by "interrupted" or
"non_finite") is read, not rerun, so an interrupted sweep resumes where it stopped.
"""
import csv
import os
import re
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "python"))
from shoal_post.results import DataError, Results  # noqa: E402

shoal, scene, outdir, csv_path = sys.argv[1:5]
text = open(scene).read()
cells = [int(c) for c in re.search(r"^cells\s*=\s*\[([^\]]*)\]", text, re.M).group(1).split(",")]
cfl = {"fluid.cfl": 0.5, "coupling.particle_cfl": 0.1, "coupling.relaxation_cfl": 0.1}  # the defaults
dt_factor = 50.0


def fmt_cells(cs):
    return "fluid.cells=[%s]" % ", ".join(str(max(1, c)) for c in cs)


variants = [
    ("baseline", []),
    ("CFD cell x0.5", [fmt_cells([2 * c for c in cells])]),
    ("CFD cell x2", [fmt_cells([(c + 1) // 2 for c in cells])]),
    ("CFD cell x0.5 in x, y", [fmt_cells([2 * cells[0], 2 * cells[1], cells[2]])]),
    ("DEM step x0.5 (dt_factor x2)", ["time.dt_factor=%g" % (2 * dt_factor)]),
    ("DEM step x2 (dt_factor x0.5)", ["time.dt_factor=%g" % (0.5 * dt_factor)]),
    ("fluid CFL x0.5", ["%s=%g" % (k, 0.5 * v) for k, v in cfl.items()]),
    ("fluid CFL x2", ["%s=%g" % (k, min(1.0, 2 * v)) for k, v in cfl.items()]),
]
only = os.environ.get("SENSITIVITY_ONLY")
jobs = int(os.environ.get("SENSITIVITY_JOBS", "1"))


def finished(out):
    """The summary of a finished run in out, else None."""
    try:
        results = Results(out)
        return results.summary if results.finished else None
    except DataError:
        return None


def run_variant(name, sets):
    out = os.path.join(outdir, re.sub(r"[^a-z0-9]+", "_", name.lower()).strip("_"))
    s = finished(out)
    wall = None
    if s is None:
        args = [shoal, "run", scene, "--out", out, "-q"]
        for a in sets:
            args += ["--set", a]
        t0 = time.time()
        p = subprocess.run(args, capture_output=True, text=True,
                           env=dict(os.environ, OMP_NUM_THREADS=os.environ.get("OMP_NUM_THREADS", "1")))
        wall = time.time() - t0
        if p.returncode != 0:
            print("%s: failed (%d) %s" % (name, p.returncode, p.stderr[-400:]), file=sys.stderr, flush=True)
            return {"variant": name, "sets": " ".join(sets), "status": "failed"}
        s = Results(out).require_summary()
    base = s["probes"]["base"]
    row = {
        "variant": name, "sets": " ".join(sets), "status": "ok",
        "Lf_over_Li": s["runout_Lf_over_Li"], "Hf_over_Hi": s["height_Hf_over_Hi"],
        "base_early_mean_Pa": base["excess_pressure_early_mean_Pa"],
        "base_min_Pa": base["excess_pressure_min_Pa"], "base_max_Pa": base["excess_pressure_max_Pa"],
        "t_stop_s": s.get("t_stop_s"), "dem_steps": s["steps"], "fluid_steps": s["fluid_steps"],
        "fluid_cells": s["fluid_cells"], "dt_s": s["dt_s"],
        "wall_s": round(wall if wall is not None else s["wall_time_s"], 1),
        "stepping_s": round(s["stepping_time_s"], 1), "threads": s["threads"],
    }
    for probe, v in s["probes"].items():
        if probe != "base":
            row["%s_early_mean_Pa" % probe] = v["excess_pressure_early_mean_Pa"]
            row["%s_min_Pa" % probe] = v["excess_pressure_min_Pa"]
    print("%-30s L_f/L_i %.2f  H_f/H_i %.2f  base %+.2f Pa  %d DEM / %d fluid steps  %.0f s%s" % (
        name, row["Lf_over_Li"], row["Hf_over_Hi"], row["base_early_mean_Pa"],
        row["dem_steps"], row["fluid_steps"], row["wall_s"], "" if wall is not None else " (earlier run)"),
        flush=True)
    return row


todo = [(n, a) for n, a in variants if not only or n in only.split(";")]
with ThreadPoolExecutor(max_workers=max(1, jobs)) as pool:
    rows = list(pool.map(lambda v: run_variant(*v), todo))

keys = ["variant", "sets", "status", "Lf_over_Li", "Hf_over_Hi", "base_early_mean_Pa", "base_min_Pa", "base_max_Pa",
        "t_stop_s", "dem_steps", "fluid_steps", "fluid_cells", "dt_s", "wall_s", "stepping_s", "threads"]
keys += sorted({k for r in rows for k in r if k not in keys})  # the other probes
os.makedirs(os.path.dirname(os.path.abspath(csv_path)), exist_ok=True)
with open(csv_path, "w", newline="") as f:
    w = csv.DictWriter(f, fieldnames=keys)
    w.writeheader()
    for r in rows:
        w.writerow({k: r.get(k, "") for k in keys})
print("\n| variant | L_f/L_i | H_f/H_i | base early mean [Pa] | DEM steps | fluid steps | wall [s] |")
print("|---|---|---|---|---|---|---|")
for r in rows:
    if r["status"] == "ok":
        print("| %s | %.2f | %.2f | %+.2f | %d | %d | %.0f |" % (r["variant"], r["Lf_over_Li"], r["Hf_over_Hi"],
              r["base_early_mean_Pa"], r["dem_steps"], r["fluid_steps"], r["wall_s"]))
    else:
        print("| %s | failed | | | | | |" % r["variant"])
