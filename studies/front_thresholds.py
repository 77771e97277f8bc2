#!/usr/bin/env python3
"""How a collapse's runout depends on the front rule: L_f/L_i at several thresholds, raw and
median-filtered, and the volume quantiles of the grains, from each run's last particle frame.

Command (the front-rule table of docs/validation.md, "Full geometry"; no figure):
    /usr/bin/python3 studies/front_thresholds.py results/dry_dense results/dry_loose

usage: /usr/bin/python3 studies/front_thresholds.py RUN [RUN ...]

Each RUN is a results folder of a scene with [runout] (summary.json, scene.resolved.toml,
particles_*.h5). The walk is shoal's own (shoal_post.deposit, the port of
DemSystem::deposit_profile); thresholds in mean grain diameters of the frame.
"""
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "python"))
from shoal_post.deposit import Rule, volume_quantile  # noqa: E402
from shoal_post.results import read_particles  # noqa: E402

THRESHOLDS_D = (0.25, 0.5, 1.0, 2.0)


def main():
    if len(sys.argv) < 2:
        sys.stderr.write(__doc__)
        return 2
    for run in sys.argv[1:]:
        rule = Rule(run)
        g, t = read_particles(rule.results.last_frame(), "position", "radius")
        x, r = g["position"], g["radius"]
        d = 2 * r.mean()
        cells = []
        for bins in (1, rule.median_bins):
            cells.append("median %d: " % bins + " / ".join(
                "%.2f" % rule.runout(rule.front(x, r, k * d, bins)) for k in THRESHOLDS_D))
        q = [rule.runout(volume_quantile(x, r, p, rule.flow)) for p in (0.95, 0.99, 0.999)]
        print("%s (t = %.3f s): L_f/L_i at %s d: %s; x95 / x99 / x99.9 of the grain volume %.2f / %.2f / %.2f L_i"
              % (run, t, " / ".join("%g" % k for k in THRESHOLDS_D), "; ".join(cells), *q))
    return 0


if __name__ == "__main__":
    sys.exit(main())
