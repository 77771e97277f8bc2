#!/usr/bin/env python3
"""How a collapse's runout depends on the front rule: L_f/L_i at several thresholds, raw and
median-filtered, and the volume quantiles of the grains, from each run's last particle frame.

usage: /usr/bin/python3 tools/front_thresholds.py RUN [RUN ...]

Each RUN is a results folder of a scene with [runout] (summary.json, scene.resolved.toml,
particles_*.h5). The walk is shoal's own (tools/plot_stiffness_sweep.py front_from_frame, the
port of DemSystem::deposit_profile); thresholds in mean grain diameters of the frame.
"""
import glob
import json
import os
import sys
import tomllib

import h5py
import numpy as np

from plot_stiffness_sweep import front_from_frame  # tools/ is on sys.path
from plot_timeseries import domain_box

THRESHOLDS_D = (0.25, 0.5, 1.0, 2.0)


def main():
    if len(sys.argv) < 2:
        sys.stderr.write(__doc__)
        return 2
    for run in sys.argv[1:]:
        with open(os.path.join(run, "summary.json")) as f:
            ro = json.load(f)["runout"]
        with open(os.path.join(run, "scene.resolved.toml"), "rb") as f:
            lo, hi = domain_box(tomllib.load(f))
        frame = sorted(glob.glob(os.path.join(run, "particles_*.h5")))[-1]
        with h5py.File(frame, "r") as h:
            x, r, t = h["position"][:], h["radius"][:], float(h.attrs["time"])
        d = 2 * r.mean()
        cells = []
        for bins in (1, ro.get("median_bins", 1)):
            filt = dict(ro, median_bins=bins)
            cells.append("median %d: " % bins + " / ".join(
                "%.2f" % front_from_frame(frame, filt, lo, hi, k * d) for k in THRESHOLDS_D))
        vol = 4.0 / 3.0 * np.pi * r ** 3
        order = np.argsort(x[:, 0])
        cum = np.cumsum(vol[order]) / vol.sum()
        q = [(x[order][np.searchsorted(cum, p), 0] - ro["origin_m"]) / ro["column_length_m"] for p in (0.95, 0.99, 0.999)]
        print("%s (t = %.3f s): L_f/L_i at %s d: %s; x95 / x99 / x99.9 of the grain volume %.2f / %.2f / %.2f L_i"
              % (run, t, " / ".join("%g" % k for k in THRESHOLDS_D), "; ".join(cells), *q))
    return 0


if __name__ == "__main__":
    sys.exit(main())
