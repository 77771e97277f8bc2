#!/usr/bin/env python3
"""Dry collapses over aspect ratios a = H_i / L_i on quasi-two-dimensional columns, against the
published runout and height laws (Lube et al. 2005; Balmforth & Kerswell 2005:
../shared/reference/FORMULAS.md, "Granular column collapse").

    /usr/bin/python3 studies/aspect_ratio.py PATH/TO/shoal OUT_DIR [--aspects 0.5 1 2 4 6] [--jobs 2]
        [--csv docs/data/aspect_ratio.csv] [--plot docs/figures/aspect_ratio.png]

Columns: L_i = 10 d, H_i = a L_i, 6 d across with the z axis periodic (no side walls: the
quasi-2D geometry of the experiments' wide channels), polydisperse grains (d +- 10%), E = 1 MPa
(stiffness-scaled as the tiny columns of shoal_post/tiny_columns.py), mu = mu_w = 0.5, no rolling
resistance. Each column is poured as the tiny dense one (the lattice rains in at 0.5 m/s, mu =
0.5), trimmed at H_i, and collapsed with the gate removed at t = 0 until the deposit is at rest
(the front rule of docs/validation.md, "Dry column collapse"). Prints and writes one row per a:
grains, phi, L_f/L_i (front rule), x95 and x99 / L_i, the furthest grain, the domain's length and
the share of grains against its end wall, H_f/H_i and Lube's value; fits Delta L / L_i = c a^alpha
over a >= 1.
"""
import argparse
import concurrent.futures
import csv
import math
import os
import subprocess
import sys

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "python"))
from shoal_post.deposit import volume_quantile  # noqa: E402
from shoal_post.results import Results, read_particles, read_summary  # noqa: E402

D = 1e-3
L_I = 10  # in d
W = 6  # in d, periodic
PITCH = 1.05 * 1.2  # the pour lattice's pitch: 1.05 x the largest diameter (d + 2 x 10%)
PER_LAYER = math.floor(L_I / PITCH) * math.floor(W / PITCH)  # grains per lattice layer

PREPARE = """\
[scene]
name = "aspect_prepare_a{a}"
reference_diameter = 1e-3

[domain]
lo = [0.0, 0.0, 0.0]
hi = ["{L} d", "{Hdom} d", "{W} d"]
periodic = [false, false, true]

[particles]
count = {count}
diameter = "1 d"
diameter_std = 0.1
diameter_truncation = 2.0
region_lo = [0.0, "0.5 d", 0.0]
spacing_factor = 1.05
jitter = 0.5
velocity = [0.0, -0.5, 0.0]
velocity_noise = 0.05
seed = 5

[particles.material]
density = 2500.0
youngs_modulus = 1.0e6
poisson_ratio = 0.23

[contact]
restitution = 0.2
friction = 0.5

[time]
t_end = 3.0
impact_velocity = 1.0

[preparation]
trim_height = "{H} d"
rest_kinetic_energy = {rest}
rest_check_after = 0.1
packing_region_lo = [0.0, 0.0, 0.0]
packing_region_hi = ["{L} d", "{H} d", "{W} d"]
bulk_margin = "2 d"

[output]
interval = 0
log_interval = 0.01
"""

COLLAPSE = """\
[scene]
name = "aspect_collapse_a{a}"
reference_diameter = 1e-3

[domain]
lo = [0.0, 0.0, 0.0]
hi = ["{Ldom} d", "{Hdom} d", "{W} d"]
periodic = [false, false, true]

[particles]
generator = "file"
from = "{packing}"

[particles.material]
density = 2500.0
youngs_modulus = 1.0e6
poisson_ratio = 0.23

[contact]
restitution = 0.2
friction = 0.5

[neighbors]
skin = "0.12 d"

[[wall]]
name = "gate"
kind = "plate"
axis = "x"
position = "{L} d"
open_time = 0.0

[time]
t_end = 4.0
impact_velocity = 1.0

[runout]
flow_axis = "x"
up_axis = "y"
column_length = "{L} d"
column_height = "{H} d"
bin = "1 d"
threshold = "0.5 d"
stop_when_still = 0.1
still_after = 0.3

[output]
interval = 0
log_interval = 0.01
"""


def lube(a):
    """(L_f - L_i)/L_i of Lube et al. (2005): 1.6 a below 1.8, 2.2 a^(2/3) above 2.8 (None between)."""
    if a < 1.8:
        return 1.6 * a
    if a > 2.8:
        return 2.2 * a ** (2.0 / 3.0)
    return None


def run_one(shoal, root, a):
    H = a * L_I
    # Enough lattice layers to settle 20% above the trim at phi ~ 0.55 (mean grain volume 0.54 d^3)
    layers = math.ceil(1.2 * H * 0.55 * L_I * W / (PER_LAYER * 0.54)) + 2
    count = PER_LAYER * layers
    hdom = math.ceil(layers * PITCH + 4)
    tag = ("%g" % a).replace(".", "p")
    env = dict(os.environ, OMP_NUM_THREADS=os.environ.get("OMP_NUM_THREADS", "1"))
    prep = os.path.join(root, "prepare_a" + tag)
    if not os.path.exists(os.path.join(prep, "packing.h5")):
        scene = os.path.join(root, "prepare_a%s.toml" % tag)
        with open(scene, "w") as f:
            f.write(PREPARE.format(a=tag, L=L_I, W=W, H=H, Hdom=hdom, count=count, rest="%g" % (2e-9 * count / 700)))
        subprocess.run([shoal, "run", scene, "--out", prep, "-q"], check=True, env=env, stdout=subprocess.DEVNULL)
    out = os.path.join(root, "collapse_a" + tag)
    if not os.path.exists(os.path.join(out, "summary.json")):
        scene = os.path.join(root, "collapse_a%s.toml" % tag)
        ldom = int(L_I * (6 + 4.0 * a))  # past Lube's L_f (1 + 2.2 a^(2/3)) by 2-3x: the rolling sheet's room
        with open(scene, "w") as f:
            f.write(COLLAPSE.format(a=tag, L=L_I, W=W, H=H, Hdom=int(H + 6), Ldom=ldom,
                                    packing=os.path.abspath(os.path.join(prep, "packing.h5"))))
        subprocess.run([shoal, "run", scene, "--out", out, "-q"], check=True, env=env, stdout=subprocess.DEVNULL)
    p = read_summary(prep)["preparation"]
    s = read_summary(out)
    g, _ = read_particles(Results(out).last_frame(), "position", "radius")
    x, r = g["position"], g["radius"]
    li = L_I * D
    end = Results(out).domain_box()[1][0]
    return dict(a=a, grains=p["n_particles"], phi=p["packing_fraction"], Lf_Li=s["runout_Lf_over_Li"],
                x95_Li=volume_quantile(x, r, 0.95) / li,
                x99_Li=volume_quantile(x, r, 0.99) / li, furthest_Li=float((x[:, 0] + r).max()) / li,
                domain_Li=end / li, at_end_wall=float((x[:, 0] + r > end - D).mean()),
                Hf_Hi=s["height_Hf_over_Hi"], t_stop_s=s["t_stop_s"], stopped_by=s["stopped_by"],
                lube_dL=lube(a))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("shoal")
    ap.add_argument("root")
    ap.add_argument("--aspects", type=float, nargs="+", default=[0.5, 1, 2, 4, 6])
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--csv")
    ap.add_argument("--plot")
    a = ap.parse_args()
    os.makedirs(a.root, exist_ok=True)
    shoal = os.path.abspath(a.shoal)
    with concurrent.futures.ThreadPoolExecutor(a.jobs) as pool:
        rows = list(pool.map(lambda asp: run_one(shoal, a.root, asp), sorted(a.aspects, reverse=True)))
    rows.sort(key=lambda r: r["a"])
    keys = ["a", "grains", "phi", "Lf_Li", "x95_Li", "x99_Li", "furthest_Li", "domain_Li", "at_end_wall", "Hf_Hi",
            "t_stop_s", "stopped_by", "lube_dL"]
    print(",".join(keys))
    for r in rows:
        print(",".join(("%.4g" % r[k]) if isinstance(r[k], float) else str(r[k]) for k in keys))
    big = [r for r in rows if r["a"] >= 1]
    if len(big) >= 2:
        for name in ("Lf_Li", "x95_Li"):
            la = np.log([r["a"] for r in big])
            ld = np.log([r[name] - 1.0 for r in big])
            alpha, logc = np.polyfit(la, ld, 1)
            print("fit (%s - 1) = %.3f a^%.3f over a >= 1" % (name, math.exp(logc), alpha))
    if a.csv:
        with open(a.csv, "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=keys)
            w.writeheader()
            w.writerows(rows)
    if a.plot:
        from shoal_post.plots import plt

        fig, ax = plt.subplots(figsize=(5.2, 3.6))
        aa = np.array([r["a"] for r in rows])
        ax.loglog(aa, [r["Lf_Li"] - 1 for r in rows], "o-", label="shoal, front rule (0.5 d)")
        ax.loglog(aa, [r["x95_Li"] - 1 for r in rows], "s--", label="shoal, x95 of the volume")
        grid = np.logspace(np.log10(0.4), np.log10(7), 50)
        ax.loglog(grid[grid < 1.8], 1.6 * grid[grid < 1.8], "k-", lw=1, label="Lube et al. 2005")
        ax.loglog(grid[grid > 2.8], 2.2 * grid[grid > 2.8] ** (2 / 3), "k-", lw=1)
        ax.set_xlabel("aspect ratio a = H_i / L_i")
        ax.set_ylabel("(L_f - L_i) / L_i")
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=8)
        fig.tight_layout()
        fig.savefig(a.plot, dpi=130)
    return 0


if __name__ == "__main__":
    sys.exit(main())
