#!/usr/bin/env python3
"""Tiny dense and loose columns collapsing dry and under water: the sign of the early
excess pore pressure at the base (the check of tests/regression/test_wet_collapse.py).

    /usr/bin/python3 studies/tiny_wet_pair.py PATH/TO/shoal OUT_DIR [--viscosity PA_S] [--seeds 5 6 ...] [--no-dry]

Commands (the tables of docs/validation.md, "A denser dense packing" and "Viscosity-scaled tiny
columns"; no figure):
    /usr/bin/python3 studies/tiny_wet_pair.py build/shoal results/tiny_wet_pair
    /usr/bin/python3 studies/tiny_wet_pair.py build/shoal results/tiny_mu11 --viscosity 1.1e-2 --no-dry
    /usr/bin/python3 studies/tiny_wet_pair.py build/shoal results/tiny_mu11_seeds --viscosity 1.1e-2 --seeds 6 7 8

The columns and collapses are those of shoal_post.tiny_columns (the regression tests'; 10 d x 8 d x
6 d, aspect 0.8, E = 1 MPa, mu = 0.5 in the collapse), with two changes: the dense
column is poured frictionless (mu = 0 while it is prepared, the usual way to a dense
random packing; the regression test pours at mu = 0.5), and the wet collapses fill the
domain with water (2 d cells, Syamlal-O'Brien drag, the gate opened after 0.05 s at rest
in the water) with probes `base` (2 d up, 0.25 L_i behind the gate) and `mid` (5 d up).
Prints one row per run: packing fraction, L_f/L_i, H_f/H_i, time at rest, and the probes'
mean (min, max) excess pressure over the 0.1 s after the gate opens.

--viscosity scales the pore fluid (water: 1e-3 Pa s). The excess pressure a dilating or
compacting layer of height H builds against its effective stress, p/sigma', grows as
mu_f H^{1/2} / k (docs/validation.md, "Numerical sensitivity"), so this column (H_i = 8 d, the
same grains) meets the ratio of the study's 50 d column with a fluid (50/8)^{1/2} = 2.5 times
as viscous (2.5e-3 Pa s): the viscosity scaling of centrifuge modelling, at 1 g. (1.1e-2 and
1.56e-2 Pa s, the runs quoted in docs/validation.md, are 4.4 and 6.25 times the study's ratio.)
--seeds repeats the pair with other preparation seeds; --no-dry skips the dry collapses.
"""
import argparse
import os
import subprocess
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "python"))
import shoal_post.tiny_columns as tc  # noqa: E402  (the scene templates, the fluid and probes of the wet test)
from shoal_post.results import read_summary  # noqa: E402


def run(shoal, scene_text, path, out):
    with open(path, "w") as f:
        f.write(scene_text)
    env = dict(os.environ, OMP_NUM_THREADS=os.environ.get("OMP_NUM_THREADS", "1"))
    subprocess.run([shoal, "run", path, "--out", out, "-q"], check=True, env=env, stdout=subprocess.DEVNULL)
    return read_summary(out)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("shoal")
    ap.add_argument("root")
    ap.add_argument("--viscosity", type=float, default=1.0e-3)
    ap.add_argument("--seeds", type=int, nargs="+", default=[tc.PROTOCOLS["dense"]["seed"]])
    ap.add_argument("--no-dry", action="store_true")
    a = ap.parse_args()
    shoal, root = a.shoal, a.root
    os.makedirs(root, exist_ok=True)
    print(f"pore fluid viscosity {a.viscosity:g} Pa s")
    print("run, seed, phi, Lf/Li, Hf/Hi, at rest [s], base early mean (min, max) [Pa], mid early mean (min, max) [Pa]")
    for seed in a.seeds:
        protocols = {"dense": dict(tc.PROTOCOLS["dense"], friction=0.0, seed=seed),
                     "loose": dict(tc.PROTOCOLS["loose"], seed=seed)}
        for kind, protocol in protocols.items():
            tag = f"{kind}_s{seed}"
            prep = run(shoal, tc.PREPARE.format(kind=kind, **protocol), os.path.join(root, f"prepare_{tag}.toml"),
                       os.path.join(root, f"prepare_{tag}"))
            phi = prep["preparation"]["packing_fraction"] if "preparation" in prep else prep.get("packing_fraction")
            packing = os.path.abspath(os.path.join(root, f"prepare_{tag}", "packing.h5"))
            for wet in ((True,) if a.no_dry else (False, True)):
                scene = tc.COLLAPSE.format(kind=kind, packing=packing, t_end=3.0)
                if wet:
                    scene = scene.replace("open_time = 0.0", "open_time = 0.05") + tc.WET.format(viscosity=a.viscosity)
                name = f"{'wet' if wet else 'dry'}_{tag}"
                s = run(shoal, scene, os.path.join(root, f"{name}.toml"), os.path.join(root, name))
                probes = s.get("probes", {})

                def cell(p):
                    if p not in probes:
                        return "-"
                    q = probes[p]
                    return (f"{q['excess_pressure_early_mean_Pa']:+.2f} ({q['excess_pressure_min_Pa']:+.1f}, "
                            f"{q['excess_pressure_max_Pa']:+.1f})")

                print(f"{'wet' if wet else 'dry'}_{kind}, {seed}, {phi:.3f}, {s['runout_Lf_over_Li']:.2f}, "
                      f"{s['height_Hf_over_Hi']:.2f}, {s['simulated_time_s']:.3f}, {cell('base')}, {cell('mid')}")
                sys.stdout.flush()


if __name__ == "__main__":
    main()
