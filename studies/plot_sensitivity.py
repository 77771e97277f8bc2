#!/usr/bin/env python3
"""Chart a numerical-sensitivity table (the CSV of studies/sensitivity.py): for each variant the
runout L_f/L_i, the early mean excess pressure at the `base` probe, and the cost (DEM and fluid
steps per simulated second relative to the baseline: unlike wall times they do not depend on
what else ran, and the runs stop at different times), with
the baseline's value as a line and an optional noise band around it.

Command (docs/figures/sensitivity_quick_wet_loose.png, and _dense.png from its CSV;
docs/validation.md, "Numerical sensitivity"):

    /usr/bin/python3 studies/plot_sensitivity.py docs/data/sensitivity_quick_wet_loose.csv \
        docs/figures/sensitivity_quick_wet_loose.png [--band-runout 2.35 2.60] [--title TEXT]

--band-runout LO HI: a band of L_f/L_i drawn behind the bars (e.g. the baseline on 1 and on 2
threads: the spread that the summation order alone gives, docs/validation.md).
"""
import argparse
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "python"))
from shoal_post.plots import plt  # noqa: E402
from shoal_post.results import read_table  # noqa: E402

ap = argparse.ArgumentParser()
ap.add_argument("csv")
ap.add_argument("png")
ap.add_argument("--band-runout", type=float, nargs=2, default=None)
ap.add_argument("--title", default=None)
a = ap.parse_args()

rows = [r for r in read_table(a.csv).rows() if r["status"] == "ok"]
if not rows:
    raise SystemExit("%s: no finished variant" % a.csv)
names = [r["variant"] for r in rows]
lf = [float(r["Lf_over_Li"]) for r in rows]
pb = [float(r["base_early_mean_Pa"]) for r in rows]
# Cost per simulated second (the runs stop at different times, when their deposits come to rest).
t_end = [float(r["t_stop_s"]) for r in rows]
fsteps = [float(r["fluid_steps"]) / t for r, t in zip(rows, t_end)]
steps = [float(r["dem_steps"]) / t for r, t in zip(rows, t_end)]
base = next((i for i, n in enumerate(names) if n == "baseline"), 0)

fig, ax = plt.subplots(1, 3, figsize=(13, 0.45 * len(rows) + 2.2), sharey=True)
y = list(range(len(rows)))[::-1]
for k, (vals, label) in enumerate([(lf, "runout $L_f/L_i$"), (pb, "base excess pressure, first 0.1 s [Pa]")]):
    ax[k].barh(y, vals, color=["0.55" if i == base else "tab:blue" for i in range(len(rows))])
    ax[k].axvline(vals[base], color="k", lw=0.8)
    if k == 0 and a.band_runout:
        ax[k].axvspan(a.band_runout[0], a.band_runout[1], color="0.85", zorder=0, label="baseline, 1 vs 2 threads")
        ax[k].legend(loc="lower right", fontsize=8)
    ax[k].set_xlabel(label)
    lo = min(0.0, min(vals))
    ax[k].set_xlim(lo * 1.15 if lo < 0 else 0, max(vals) * 1.15)
ax[2].barh(y, [s / steps[base] for s in steps], color="tab:orange", label="DEM steps")
ax[2].plot([s / fsteps[base] for s in fsteps], y, "kx", label="fluid steps")
ax[2].axvline(1.0, color="k", lw=0.8)
ax[2].set_xlabel("steps per simulated second / baseline's")
ax[2].legend(loc="lower right", fontsize=8)
ax[0].set_yticks(y)
ax[0].set_yticklabels(names)
fig.suptitle(a.title or a.csv)
fig.tight_layout()
fig.savefig(a.png, dpi=110)
print("wrote", a.png)
