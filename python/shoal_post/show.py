"""show RESULTS [--get KEY]: what a results folder holds, or one value of its summary.json.

Without --get: the scene, how the run stopped (or that it has not, and how far its timeseries.csv
goes), simulated and wall time, grains, steps, the frames of each kind, the checkpoint, and the
runout of a collapse. --get KEY prints one value of summary.json (a dotted path, e.g. stopped_by,
runout.bin_m, probes.base.excess_pressure_early_mean_Pa; JSON for a list or a table) and an empty
line where the folder has no summary.json or the summary no such key: the form scripts read
(studies/full_geometry.sh waits on stopped_by).
"""
import json
import os

from .results import CHECKPOINT, FRAME_KINDS, TIMESERIES, DataError, Results


def lookup(summary, key):
    value = summary
    for part in key.split("."):
        if isinstance(value, dict) and part in value:
            value = value[part]
        elif isinstance(value, list) and part.lstrip("-").isdigit() and -len(value) <= int(part) < len(value):
            value = value[int(part)]
        else:
            return None
    return value


def add_arguments(parser):
    parser.add_argument("results", metavar="RESULTS")
    parser.add_argument("--get", metavar="KEY", help="print one value of summary.json (dotted path); empty if absent")


def main(args):
    results = Results(args.results)
    if args.get:
        try:
            summary = results.summary
        except DataError:
            summary = None
        value = lookup(summary, args.get) if summary is not None else None
        if value is None:
            print("")
        elif isinstance(value, (dict, list)):
            print(json.dumps(value))
        else:
            print(value)
        return 0
    if not os.path.isdir(args.results):
        raise DataError("%s is not a folder" % args.results)
    s = results.summary
    print("results   %s" % results.folder)
    print("scene     %s" % results.name)
    if s is None:
        line = "no summary.json (running, or killed)"
        if results.has(TIMESERIES):
            try:
                line += "; timeseries.csv to t = %.6g s" % results.timeseries["time_s"][-1]
            except (DataError, KeyError):
                pass
        print("state     %s" % line)
    else:
        print("stopped   %s%s" % (s.get("stopped_by"), "" if results.finished else " (unfinished)"))
        for key, label in (("simulated_time_s", "simulated"), ("wall_time_s", "wall time"),
                           ("n_particles", "grains"), ("steps", "steps"), ("threads", "threads"),
                           ("backend", "backend")):
            if key in s:
                print("%-9s %s%s" % (label, s[key], " s" if key.endswith("_s") else ""))
        if "runout_Lf_over_Li" in s:
            print("runout    L_f/L_i = %.3f, H_f/H_i = %.3f" % (s["runout_Lf_over_Li"], s["height_Hf_over_Hi"]))
        if "restarted_from" in s:
            print("restarted %s" % s["restarted_from"])
    for kind in FRAME_KINDS:
        paths = results.frame_paths(kind)
        if paths:
            print("frames    %d %s (%s ... %s)" % (len(paths), kind, os.path.relpath(paths[0], results.folder),
                                                  os.path.relpath(paths[-1], results.folder)))
    if results.has(CHECKPOINT):
        print("checkpoint %s (restart: shoal run SCENE --out %s --restart %s)"
              % (CHECKPOINT, results.folder, results.path(CHECKPOINT)))
    return 0
