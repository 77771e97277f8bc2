#!/usr/bin/env python3
"""The study's four-case comparison: dry/wet x dense/loose, as a Markdown table.

Command (the tables of docs/validation.md, "Full geometry"; no figure):
    /usr/bin/python3 studies/four_cases.py [--results results] [--prefix ""] [--early-pressure] [--lubrication]
                                           [--probe-windows [--far-field]] [--liquefaction]

Reads RESULTS/<prefix>{dry,wet}_{dense,loose}/ (summary.json where the run has one, else the
last row of timeseries.csv, marked as unfinished) and prints L_f/L_i and H_f/H_i beside the
study's values and Rondon et al. (2011, Phys. Fluids 23, 073301). With --early-pressure the wet rows also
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
is a row of dashes. The front chart of the same runs: python/shoal-post plot-fronts.
"""
import argparse
import os
import sys

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "python"))
from shoal_post.results import TIMESERIES, Results, grid_names, read_grid  # noqa: E402

STUDY = {("dry", "dense"): 3.69, ("dry", "loose"): 4.01, ("wet", "dense"): 2.92, ("wet", "loose"): 3.21}
# Rondon, Pouliquen & Aussillous (2011), Phys. Fluids 23, 073301, as quoted by the study: immersed phi 0.60 -> 2.05,
# phi 0.55 -> 3.08, dry phi 0.60 -> 2.6.
RONDON = {("dry", "dense"): "2.6 (φ 0.60)", ("dry", "loose"): "—",
          ("wet", "dense"): "2.05 (φ 0.60)", ("wet", "loose"): "3.08 (φ 0.55)"}


def early_base_pressure(results):
    """(mean excess pressure at `base` over the 0.1 s after the gate, whether that window is complete)."""
    summary, t0 = results.summary, results.gate_time()
    if summary and "probes" in summary and "base" in summary["probes"]:
        complete = summary.get("t_stop_s", summary.get("simulated_time_s", 0.0)) >= t0 + 0.1
        return summary["probes"]["base"].get("excess_pressure_early_mean_Pa"), complete
    pr = results.probes
    if pr is None:
        return None, False
    t = pr["time_s"]
    window = (t >= t0) & (t <= t0 + 0.1)
    vals = pr["base_excess_pressure_Pa"][window]
    return (float(vals.mean()) if len(vals) else None), bool(np.any(t > t0 + 0.1))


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
            results = Results(os.path.join(a.results, "%s%s_%s" % (a.prefix, env, kind)))
            summary = results.summary
            lf = hf = state = None
            if results.finished:
                lf, hf = summary.get("runout_Lf_over_Li"), summary.get("height_Hf_over_Hi")
                state = "%s at t = %.3f s" % (summary["stopped_by"], summary.get("t_stop_s", float("nan")))
            elif results.has(TIMESERIES) and len(results.timeseries):
                row, ro = results.timeseries.last(), results.runout()
                lf = (row["front_position_m"] - ro["origin_m"]) / ro["column_length_m"]
                hf = row["deposit_height_m"] / ro["column_height_m"]
                state = "unfinished, t = %.3f s" % row["time_s"]
            fmt = lambda v: "—" if v is None else "%.2f" % v  # noqa: E731
            line = "| %s %s | %s | %s | %s | %.2f | %s |" % (env, kind, fmt(lf), fmt(hf), state or "no run",
                                                           STUDY[(env, kind)], RONDON[(env, kind)])
            if a.early_pressure:
                if env == "wet":
                    p, complete = early_base_pressure(results)
                    line += " %s |" % ("—" if p is None else "%+.1f%s" % (p, "" if complete else " (window not complete)"))
                else:
                    line += " — |"
            if a.lubrication:
                lub = (summary or {}).get("lubrication") if env == "wet" else None
                line += " %s |" % ("%+.2f / %+.2f" % (lub["max_log10_X"], lub["p95_log10_X"]) if lub else "—")
            print(line)

    if a.probe_windows:
        for kind in ("dense", "loose"):
            results = Results(os.path.join(a.results, "%swet_%s" % (a.prefix, kind)))
            probe_windows(results)
            if a.far_field and results.probes is not None:
                probe_windows(results, reference=far_field(results))
    if a.liquefaction:
        for kind in ("dense", "loose"):
            liquefaction(Results(os.path.join(a.results, "%swet_%s" % (a.prefix, kind))))


def liquefaction(results):
    """Share of grain-filled RVEs with p_excess / sigma'_n >= 1 per coarse-grained frame."""
    frames = results.frames("cg")  # the run's own, or `shoal analyze`'s
    if not frames:
        return
    t_gate = results.gate_time()
    cells = []
    for t, path in frames:
        phi = read_grid(path, "packing_fraction")[0]
        excess = read_grid(path, "excess_pore_pressure")[0]
        sigma = read_grid(path, "effective_normal_stress")[0]
        # (not normalised_pore_pressure: it is left undefined where sigma'_n = 0, the most
        # liquefied RVEs)
        filled = (phi > 0.3) & np.isfinite(excess) & np.isfinite(sigma)
        if filled.any():
            cells.append((t - t_gate, 100.0 * np.mean(excess[filled] >= sigma[filled])))
    print("\n%s: share of the RVEs with p_excess >= sigma'_n [%%], by time after the gate [s]:" % results.folder)
    print("| " + " | ".join("%+.2f" % t for t, _ in cells) + " |")
    print("|" + "---|" * len(cells))
    print("| " + " | ".join("%.0f" % v for _, v in cells) + " |")


def far_field(results):
    """(t, probes.csv row) -> excess pressure at the top of the far end of the box: the scene's
    probe `far` where it has one, else from the field frames (see the module's doc)."""
    if "far_excess_pressure_Pa" in results.probes:
        def probe(t, row):
            return float(row["far_excess_pressure_Pa"])

        probe.label = "minus the probe `far`"
        return probe
    frames = []
    for t, path in results.frames("fields"):
        name = next(n for n in grid_names(path) if n.endswith("pressure_excess"))
        p = read_grid(path, name)[0]  # (z, y, x) cells
        frames.append((t, float(p[:, -1, -3:].mean())))
    frames.sort()
    t_gate = results.gate_time()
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


def probe_windows(results, width=0.1, reference=None):
    """Excess pressure at each probe of probes.csv in windows of `width` s from 0.05 s on
    (minus reference(t) when given)."""
    pr = results.probes
    if pr is None:
        return
    rows = pr.rows()
    probes = [c[:-len("_excess_pressure_Pa")] for c in pr.header if c.endswith("_excess_pressure_Pa")]
    t_last = float(rows[-1]["time_s"])
    starts = [0.05] + [0.1 + width * k for k in range(int((t_last - 0.1) / width) + 1)]
    print("\n%s (to t = %.3f s), excess pressure%s [Pa], mean [min, max]:" % (
        results.folder, t_last, " " + reference.label if reference else ""))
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
