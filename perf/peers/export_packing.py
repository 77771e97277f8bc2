#!/usr/bin/env python3
"""A shoal packing (HDF5: /position, /radius, /id) as a LAMMPS / LIGGGHTS data file.

    /usr/bin/python3 perf/peers/export_packing.py PACKING.h5 OUT.data --box LX LY LZ [--tile TX TY TZ]
        [--period PX PY PZ] [--density RHO] [--style liggghts|lammps]

--tile copies the packing as shoal's [particles] tile does (copy (i, j, k) shifted by
(i PX, j PY, k PZ)); ids follow shoal's (copy c of grain g: g + c * n). The box is [0, L] on
every axis. LIGGGHTS's atom_style granular and LAMMPS's atom_style sphere read the same
columns: id type diameter density x y z.
"""

import argparse
import sys

import h5py
import numpy as np


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("packing")
    ap.add_argument("out")
    ap.add_argument("--box", type=float, nargs=3, required=True)
    ap.add_argument("--tile", type=int, nargs=3, default=(1, 1, 1))
    ap.add_argument("--period", type=float, nargs=3, default=(0.0, 0.0, 0.0))
    ap.add_argument("--density", type=float, default=2500.0)
    args = ap.parse_args()
    with h5py.File(args.packing, "r") as f:
        x = f["position"][:]
        r = f["radius"][:]
    n = len(r)
    xs, rs = [], []
    for k in range(args.tile[2]):
        for j in range(args.tile[1]):
            for i in range(args.tile[0]):
                xs.append(x + np.array([i * args.period[0], j * args.period[1], k * args.period[2]]))
                rs.append(r)
    x, r = np.concatenate(xs), np.concatenate(rs)
    with open(args.out, "w") as f:
        f.write("shoal packing %s x %s\n\n%d atoms\n1 atom types\n\n" % (args.packing, list(args.tile), len(r)))
        for a, name in enumerate("xyz"):
            f.write("0.0 %.10g %slo %shi\n" % (args.box[a], name, name))
        f.write("\nAtoms # id type diameter density x y z\n\n")
        for k in range(len(r)):
            f.write("%d 1 %.10g %.10g %.12g %.12g %.12g\n" % (k + 1, 2 * r[k], args.density, x[k, 0], x[k, 1], x[k, 2]))
    print("export_packing: %d grains (%d x %s) -> %s" % (len(r), n, list(args.tile), args.out), file=sys.stderr)


if __name__ == "__main__":
    main()
