#!/usr/bin/env python3
"""A loose column must stand under the contact law that collapses it.

Usage:
    /usr/bin/python3 tests/regression/test_loose_stands.py PATH/TO/shoal SOURCE_DIR [unittest options]

Two tiny loose columns (shoal_post/tiny_columns.py: L_i = 10 d, H_i = 8 d, W = 6 d, E = 1 MPa)
are poured gently (inlet 0, 0.05 m/s of velocity noise): the "unaided" one with the collapse's own
law (mu = 0.5, no rolling resistance: the loosest packing mu = 0.5 spheres keep), the "aided" one
with the preparation aids of the shipped loose columns (mu = 2 and rolling resistance 1.0). Each
is then loaded behind its closed gate with mu = 0.5 and no rolling resistance, the law of every
collapse, and held 0.2 s. The unaided column stands: its grains stay put, its contact network
and coordination unchanged. The aided one does not: its network, built with mu = 2, fails at
once and the column compacts under its own weight -- the failure this test exists to catch
(docs/validation.md, "Column preparation"). Contacts and rattlers: shoal_post.packing.contact_stats.
Needs Python >= 3.11 with numpy, h5py and scipy: Debian's /usr/bin/python3.
Set SHOAL_KEEP=1 to keep the temporary folder (its path is printed).
"""

import os
import shutil
import subprocess
import sys
import tempfile
import unittest

try:
    import h5py
    import numpy as np
except ImportError as error:
    sys.stderr.write("test_loose_stands.py: needs numpy and h5py (%s); run it with /usr/bin/python3\n" % error)
    sys.exit(2)

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "python"))
import shoal_post.tiny_columns as tc  # noqa: E402
from shoal_post.packing import contact_stats  # noqa: E402
from shoal_post.results import Results, read_summary  # noqa: E402

SHOAL = None
TIMEOUT_S = 300
D = 1e-3
HOLD_S = 0.2
WALLS = [(0, 0.0), (0, 10 * D), (1, 0.0), (2, 0.0), (2, 6 * D)]  # back wall, gate, floor, sides
PROTOCOLS = {
    "unaided": dict(tc.PROTOCOLS["loose"], friction=0.5, rolling=0.0),
    "aided": dict(tc.PROTOCOLS["loose"]),
}


def hold_scene(kind, packing):
    scene = tc.COLLAPSE.format(kind=kind, packing=packing, t_end=HOLD_S)
    for old, new in (("open_time = 0.0", "open_time = 100.0"), ("interval = 0\n", "interval = %g\n" % HOLD_S)):
        assert old in scene
        scene = scene.replace(old, new, 1)
    return scene


def run(args, cwd):
    return subprocess.run([SHOAL] + [str(a) for a in args], cwd=cwd, capture_output=True, text=True,
                          timeout=TIMEOUT_S)


def frame(path):
    with h5py.File(path, "r") as h:
        order = np.argsort(h["id"][:])
        return h["position"][:][order], h["radius"][:][order], float(h.attrs["time"])


class LooseColumnStands(unittest.TestCase):
    tmp = None
    prep, held = {}, {}

    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.mkdtemp(prefix="shoal_loose_stands_")
        if os.environ.get("SHOAL_KEEP"):
            print("test_loose_stands: keeping %s" % cls.tmp, file=sys.stderr)
        for kind, proto in PROTOCOLS.items():
            scene = os.path.join(cls.tmp, "prepare_%s.toml" % kind)
            with open(scene, "w") as f:
                f.write(tc.PREPARE.format(kind=kind, **proto))
            out = os.path.join(cls.tmp, "prepare_%s" % kind)
            p = run(["run", scene, "--out", out, "-q"], cls.tmp)
            if p.returncode != 0:
                raise AssertionError("preparation %s failed (%d):\n%s%s" % (kind, p.returncode, p.stdout, p.stderr))
            cls.prep[kind] = read_summary(out)["preparation"]
            scene = os.path.join(cls.tmp, "hold_%s.toml" % kind)
            with open(scene, "w") as f:
                f.write(hold_scene(kind, os.path.join(out, "packing.h5")))
            out = os.path.join(cls.tmp, "hold_%s" % kind)
            p = run(["run", scene, "--out", out, "-q"], cls.tmp)
            if p.returncode != 0:
                raise AssertionError("hold %s failed (%d):\n%s%s" % (kind, p.returncode, p.stdout, p.stderr))
            frames = Results(out).frames()
            (t0, first), (t1, last) = frames[0], frames[-1]
            x0, r, _ = frame(first)
            x1, _, _ = frame(last)
            s0, s1 = contact_stats(x0, r, WALLS), contact_stats(x1, r, WALLS)
            disp = np.linalg.norm(x1 - x0, axis=1) / D
            top0, top1 = np.percentile(x0[:, 1], 99), np.percentile(x1[:, 1], 99)
            cls.held[kind] = dict(t=(t0, t1), start=s0, end=s1, median_disp_d=np.median(disp),
                                  moved_fraction=float((disp > 0.1).mean()),
                                  settlement_d=(top0 - top1) / D)
            print("test_loose_stands: %s: phi %.3f, z %.3f -> %.3f (z* %.3f -> %.3f, rattlers %.3f -> %.3f), "
                  "grain displacement median %.2e d, max %.2e d, %.4f of the grains moved > 0.1 d, "
                  "top settles %.3f d over %.3f s"
                  % (kind, cls.prep[kind]["packing_fraction"], s0["coordination"], s1["coordination"],
                     s0["mechanical_coordination"], s1["mechanical_coordination"], s0["rattler_fraction"],
                     s1["rattler_fraction"], np.median(disp), disp.max(), cls.held[kind]["moved_fraction"], cls.held[kind]["settlement_d"], t1 - t0),
                  file=sys.stderr)

    @classmethod
    def tearDownClass(cls):
        if cls.tmp and not os.environ.get("SHOAL_KEEP"):
            shutil.rmtree(cls.tmp, ignore_errors=True)

    def test_held_for_the_whole_time(self):
        for kind, h in self.held.items():
            self.assertAlmostEqual(h["t"][1] - h["t"][0], HOLD_S, delta=1e-5, msg=kind)  # to a DEM step

    def test_packings_are_loose(self):
        # the unaided pour is random loose packing (0.52-0.54 on this wall-dominated column at
        # mu = 0.5, docs/validation.md "Small and tiny columns"), the aided one far looser
        self.assertLess(self.prep["unaided"]["packing_fraction"], 0.56)
        self.assertLess(self.prep["aided"]["packing_fraction"], self.prep["unaided"]["packing_fraction"] - 0.08)

    def test_unaided_column_stands_under_its_own_law(self):
        # Measured (seed 5, 1 thread): z 4.063 -> 4.072, median displacement 2e-4 d, 3 of 474
        # grains moved more than 0.1 d (floor rattlers rolling, at most 0.32 d), the top 0.000 d.
        # Bands: coordination within 5%, median under 0.01 d, under 2% of the grains beyond 0.1 d,
        # the top within 0.02 d (a hundredth of the aided column's settlement below).
        h = self.held["unaided"]
        z0, z1 = h["start"]["coordination"], h["end"]["coordination"]
        self.assertLess(abs(z1 - z0), 0.05 * z0, "coordination %.3f -> %.3f" % (z0, z1))
        self.assertLess(h["median_disp_d"], 0.01)
        self.assertLess(h["moved_fraction"], 0.02)
        self.assertLess(abs(h["settlement_d"]), 0.02)

    def test_aided_column_fails_when_its_aids_go(self):
        # The contrast: the same measures on the aided packing must fail the bands above, or the
        # test could not tell a standing column from a collapsing one. Measured: z 2.674 -> 3.818
        # (+43%), median displacement 0.90 d, the top settles 1.73 d in 0.2 s.
        h = self.held["aided"]
        z0, z1 = h["start"]["coordination"], h["end"]["coordination"]
        self.assertGreater(z1 - z0, 0.2 * z0, "coordination %.3f -> %.3f" % (z0, z1))
        self.assertGreater(h["median_disp_d"], 0.2)
        self.assertGreater(h["moved_fraction"], 0.5)
        self.assertGreater(h["settlement_d"], 0.5)


def main():
    global SHOAL
    if len(sys.argv) < 3:
        sys.stderr.write(__doc__)
        return 2
    SHOAL = os.path.abspath(sys.argv[1])
    prog = unittest.main(argv=[sys.argv[0]] + sys.argv[3:], exit=False)
    return 0 if prog.result.wasSuccessful() else 1


if __name__ == "__main__":
    sys.exit(main())
