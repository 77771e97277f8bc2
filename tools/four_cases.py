#!/usr/bin/env python3
"""The study's four-case comparison (issue 7): dry/wet x dense/loose, as a Markdown table.

usage: /usr/bin/python3 tools/four_cases.py [--results results] [--prefix ""] [--early-pressure] [--lubrication]
                                            [--probe-windows [--far-field]] [--liquefaction]

Reads RESULTS/<prefix>{dry,wet}_{dense,loose}/ (summary.json where the run has one, else the
last row of timeseries.csv, marked as unfinished) and prints L_f/L_i and H_f/H_i beside the
study's values and Rondon et al. (2011) (FORMULAS.md). With --early-pressure the wet rows also
give the mean excess pore pressure at the probe `base` over the first 0.1 s after the gate
opened (summary.json's probes, or probes.csv while the run goes on); with --lubrication, the
max and 95th percentile of log10 X of the Carrara et al. criterion (summary.json's
`lubrication`, over the run so far); --probe-windows prints each wet run's probes in 0.1 s
windows, and --far-field also relative to the far field: shoal's excess pressure in the
closed, all-wall box is fixed by its domain mean (zero), so every probe carries the same
offset -- the pressure at the top of the far end of the tank (the top cell row's last three
cells, from the fields_*.h5 frames, linear in time between them, not across the gate's opening:
the first frame after it holds back to the opening) is the reference a free surface far from the slide would
set; a scene with a probe named `far` there gives it at every probe sample instead.
--liquefaction: per coarse-grained frame of each wet run (RUN/cg_*.h5, or RUN/analysis/ after
`shoal analyze RUN`), the share of the grain-filled RVEs (packing fraction > 0.3) whose excess
pore pressure is at least their effective normal stress (p_excess / sigma'_n >= 1: the grains
there carry no more load than the water; the excess pressure as written, with the domain-mean
gauge of --far-field, a few Pa against the ~100 Pa that liquefy a loose column). A missing run
is a row of
dashes. The front chart of the same runs: tools/plot_fronts.py.
"""
import argparse
import csv
import json
import os
import tomllib

from plot_fronts import gate_time  # the first gate's open_time (tools/ is on sys.path)
from plot_timeseries import length_in_metres  # a resolved scene's "N d" lengths

STUDY = {("dry", "dense"): 3.69, ("dry", "loose"): 4.01, ("wet", "dense"): 2.92, ("wet", "loose"): 3.21}
# Rondon et al. (2011) as quoted by the study (FORMULAS.md): immersed phi 0.60 -> 2.05,
# phi 0.55 -> 3.08, dry phi 0.60 -> 2.6.
RONDON = {("dry", "dense"): "2.6 (φ 0.60)", ("dry", "loose"): "—",
          ("wet", "dense"): "2.05 (φ 0.60)", ("wet", "loose"): "3.08 (φ 0.55)"}


def last_row(path):
    with open(path) as f:
        rows = list(csv.DictReader(f))
    return rows[-1] if rows else None


def resolved_lengths(run):
    """(origin, L_i, H_i) in metres from the run's resolved scene."""
    with open(os.path.join(run, "scene.resolved.toml"), "rb") as f:
        scene = tomllib.load(f)
    ro = scene["runout"]
    origin = length_in_metres(ro.get("origin", scene["domain"]["lo"][0]), scene)
    return origin, length_in_metres(ro["column_length"], scene), length_in_metres(ro["column_height"], scene)


def early_base_pressure(run, summary):
    if summary and "probes" in summary and "base" in summary["probes"]:
        complete = summary.get("t_stop_s", summary.get("simulated_time_s", 0.0)) >= gate_time(run) + 0.1
        return summary["probes"]["base"].get("excess_pressure_early_mean_Pa"), complete
    path = os.path.join(run, "probes.csv")
    if not os.path.exists(path):
        return None, False
    t0 = gate_time(run)
    vals, complete = [], False
    with open(path) as f:
        for r in csv.DictReader(f):
            t = float(r["time_s"])
            if t0 <= t <= t0 + 0.1:
                vals.append(float(r["base_excess_pressure_Pa"]))
            if t > t0 + 0.1:
                complete = True
    return (sum(vals) / len(vals) if vals else None), complete


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--results", default="results")
    ap.add_argument("--prefix", default="")
    ap.add_argument("--early-pressure", action="store_true")
    ap.add_argument("--lubrication", action="store_true", help="also max / p95 of log10 X (wet runs)")
    ap.add_argument("--probe-windows", action="store_true",
                    help="also the wet runs' excess pressure per probe in 0.1 s windows: mean [min, max]")
    ap.add_argument("--liquefaction", action="store_true",
                    help="share of the RVEs with p_excess >= sigma'_n per frame (wet runs, cg_*.h5)")
    ap.add_argument("--far-field", action="store_true",
                    help="with --probe-windows: also the probes minus the far-field top pressure")
    a = ap.parse_args()
    head = "| case | shoal L_f/L_i | shoal H_f/H_i | state | study L_f/L_i | Rondon et al. (2011) |"
    if a.early_pressure:
        head += " base excess pressure, first 0.1 s [Pa] |"
    if a.lubrication:
        head += " lubrication log10 X, max / p95 |"
    print(head)
    print("|" + "---|" * (head.count("|") - 1))
    for env in ("dry", "wet"):
        for kind in ("dense", "loose"):
            run = os.path.join(a.results, "%s%s_%s" % (a.prefix, env, kind))
            summary = None
            if os.path.exists(os.path.join(run, "summary.json")):
                summary = json.load(open(os.path.join(run, "summary.json")))
            lf = hf = state = None
            if summary and summary.get("stopped_by") not in (None, "interrupted", "non_finite"):
                lf, hf = summary.get("runout_Lf_over_Li"), summary.get("height_Hf_over_Hi")
                state = "%s at t = %.3f s" % (summary["stopped_by"], summary.get("t_stop_s", float("nan")))
            elif os.path.exists(os.path.join(run, "timeseries.csv")):
                row = last_row(os.path.join(run, "timeseries.csv"))
                if row:
                    origin, li, hi = resolved_lengths(run)
                    lf = (float(row["front_position_m"]) - origin) / li
                    hf = float(row["deposit_height_m"]) / hi
                    state = "unfinished, t = %.3f s" % float(row["time_s"])
            fmt = lambda v: "—" if v is None else "%.2f" % v  # noqa: E731
            line = "| %s %s | %s | %s | %s | %.2f | %s |" % (env, kind, fmt(lf), fmt(hf), state or "no run",
                                                           STUDY[(env, kind)], RONDON[(env, kind)])
            if a.early_pressure:
                if env == "wet":
                    p, complete = early_base_pressure(run, summary)
                    line += " %s |" % ("—" if p is None else "%+.1f%s" % (p, "" if complete else " (window not complete)"))
                else:
                    line += " — |"
            if a.lubrication:
                lub = (summary or {}).get("lubrication") if env == "wet" else None
                line += " %s |" % ("%+.2f / %+.2f" % (lub["max_log10_X"], lub["p95_log10_X"]) if lub else "—")
            print(line)

    if a.probe_windows:
        for kind in ("dense", "loose"):
            run = os.path.join(a.results, "%swet_%s" % (a.prefix, kind))
            probe_windows(run)
            if a.far_field and os.path.exists(os.path.join(run, "probes.csv")):
                probe_windows(run, reference=far_field(run))
    if a.liquefaction:
        for kind in ("dense", "loose"):
            liquefaction(os.path.join(a.results, "%swet_%s" % (a.prefix, kind)))


def liquefaction(run):
    """Share of grain-filled RVEs with p_excess / sigma'_n >= 1 per coarse-grained frame."""
    import glob

    import h5py
    import numpy as np

    paths = sorted(glob.glob(os.path.join(run, "cg_*.h5"))) or sorted(glob.glob(os.path.join(run, "analysis", "cg_*.h5")))
    if not paths:
        return
    t_gate = gate_time(run)
    cells = []
    for path in paths:
        with h5py.File(path, "r") as h:
            t = float(h.attrs["time"])
            phi = np.asarray(h["packing_fraction"])
            excess = np.asarray(h["excess_pore_pressure"])
            sigma = np.asarray(h["effective_normal_stress"])
        # (not normalised_pore_pressure: it is left undefined where sigma'_n = 0, the most
        # liquefied RVEs)
        filled = (phi > 0.3) & np.isfinite(excess) & np.isfinite(sigma)
        if filled.any():
            cells.append((t - t_gate, 100.0 * np.mean(excess[filled] >= sigma[filled])))
    print("\n%s: share of the RVEs with p_excess >= sigma'_n [%%], by time after the gate [s]:" % run)
    print("| " + " | ".join("%+.2f" % t for t, _ in cells) + " |")
    print("|" + "---|" * len(cells))
    print("| " + " | ".join("%.0f" % v for _, v in cells) + " |")


def far_field(run):
    """(t, probes.csv row) -> excess pressure at the top of the far end of the box: the scene's
    probe `far` where it has one, else from the field frames (see the module's doc)."""
    import glob

    import h5py
    import numpy as np

    path = os.path.join(run, "probes.csv")
    if os.path.exists(path):
        with open(path) as f:
            if "far_excess_pressure_Pa" in f.readline().split(","):
                def probe(t, row):
                    return float(row["far_excess_pressure_Pa"])

                probe.label = "minus the probe `far`"
                return probe
    frames = []
    for path in sorted(glob.glob(os.path.join(run, "fields_*.h5"))):
        with h5py.File(path, "r") as h:
            names = []
            h.visititems(lambda n, o: names.append(n) if n.endswith("pressure_excess") else None)
            p = np.asarray(h[names[0]])  # (z, y, x) cells
            frames.append((float(h.attrs["time"]), float(p[:, -1, -3:].mean())))
    frames.sort()
    t_gate = gate_time(run)
    ts = [t for t, _ in frames]
    vs = [v for _, v in frames]
    after = [k for k, t in enumerate(ts) if t > t_gate]

    def ref(t, row=None):
        if not frames:
            return 0.0
        if t < t_gate:  # the frames before the gate only
            before = [k for k, tk in enumerate(ts) if tk <= t_gate] or [0]
            return float(np.interp(t, [ts[k] for k in before], [vs[k] for k in before]))
        if after and t <= ts[after[0]]:
            return vs[after[0]]
        return float(np.interp(t, ts, vs))

    ref.label = "minus the far-field top pressure (%d frames)" % len(frames)
    return ref


def probe_windows(run, width=0.1, reference=None):
    """Excess pressure at each probe of RUN/probes.csv in windows of `width` s from 0.05 s on
    (minus reference(t) when given)."""
    path = os.path.join(run, "probes.csv")
    if not os.path.exists(path):
        return
    with open(path) as f:
        rows = list(csv.DictReader(f))
    probes = [c[:-len("_excess_pressure_Pa")] for c in rows[0] if c.endswith("_excess_pressure_Pa")]
    t_last = float(rows[-1]["time_s"])
    starts = [0.05] + [0.1 + width * k for k in range(int((t_last - 0.1) / width) + 1)]
    print("\n%s (to t = %.3f s), excess pressure%s [Pa], mean [min, max]:" % (
        run, t_last, " " + reference.label if reference else ""))
    print("| probe | " + " | ".join("%.2f-%.2f s" % (t0, t0 + (0.05 if t0 < 0.1 else width)) for t0 in starts) + " |")
    print("|" + "---|" * (len(starts) + 1))
    for name in probes:
        if reference and name == "far" and reference.label.endswith("`far`"):
            continue
        cells = []
        for t0 in starts:
            t1 = t0 + (0.05 if t0 < 0.1 else width)
            v = [float(r[name + "_excess_pressure_Pa"]) - (reference(float(r["time_s"]), r) if reference else 0.0)
                 for r in rows if t0 <= float(r["time_s"]) < t1]
            cells.append("%+.1f [%+.1f, %+.1f]" % (sum(v) / len(v), min(v), max(v)) if v else "—")
        print("| %s | %s |" % (name, " | ".join(cells)))


if __name__ == "__main__":
    main()
