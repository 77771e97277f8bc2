#!/usr/bin/env python3
"""Column preparation + dry collapse, end to end, through the real shoal binary.

Usage:
    /usr/bin/python3 tests/regression/test_collapse.py PATH/TO/shoal SOURCE_DIR [unittest options]

Prepares a tiny dense and a tiny loose column (aspect ratio 0.8, as in the study:
L_i = 10 d, H_i = 8 d, W = 6 d, a few hundred grains, E = 1 MPa: stiffness-scaled so
that both preparations and both collapses run in about a minute), removes the gate,
lets both collapse in air and checks: no grain lost, the runout inside the band of its
measured seed and thread scatter (within the published range for aspect ratio 0.8), the
loose-dense gap the tracked one, the run stops on its own before t_end with the deposit at
rest (its kinetic energy a small fraction of m g d per grain), and the packing file round-trips.
Needs Python >= 3.11 (tomllib) with numpy and h5py: Debian's /usr/bin/python3.
Set SHOAL_KEEP=1 to keep the temporary folder (its path is printed).
"""

import json
import math
import os
import shutil
import subprocess
import sys
import tempfile
import time
import unittest

try:
    import h5py
    import numpy as np
except ImportError as error:
    sys.stderr.write("test_collapse.py: needs numpy and h5py (%s); run it with /usr/bin/python3\n" % error)
    sys.exit(2)

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "python"))
from shoal_post import strain, tiny_columns  # noqa: E402
from shoal_post.checkpoint import springs_from_checkpoint  # noqa: E402
from shoal_post.deposit import Rule  # noqa: E402
from shoal_post.results import Results, read_summary  # noqa: E402

SHOAL = None
SOURCE_DIR = None
TIMEOUT_S = 300  # per shoal invocation
T_END = tiny_columns.T_END

# The tiny columns' scenes (shared with test_wet_collapse.py and the studies on them): the
# protocols of cases/column_collapse/quick_prepare_small.toml (dense) and quick_prepare_loose.toml
# (loose, with the preparation aids the collapse removes), in shoal_post/tiny_columns.py.
PREPARE, COLLAPSE, PROTOCOLS = tiny_columns.PREPARE, tiny_columns.COLLAPSE, tiny_columns.PROTOCOLS

# L_f/L_i band for aspect ratio a = H_i/L_i = 0.8, from the published dry collapses:
#  * Lube et al. (2005), a < 1.8: (L_f - L_i)/L_i = 1.6 a -> L_f/L_i = 2.28;
#  * Bougouin & Lacaze (2018), inertial regime: (2.7 +- 0.3) a -> L_f/L_i = 2.9-3.4;
#  * Balmforth & Kerswell (2005): narrow channels run out less (exponent 0.65 instead
#    of 0.9 and a material-dependent prefactor), and this column is only 6 d wide
#    between frictional side walls;
#  * the study itself (MFiX, 25 d wide): 3.69 dense, 4.01 loose.
# So the deposit must lie well beyond the column (a column that did not collapse, or a
# gate that stayed shut, gives 1.0) and not beyond the largest published value (grains blown
# out by bad contact forces, or a front that follows lone rolling grains, give > 5).
# Inside that range the band is the measured scatter of these tiny columns (seeds 5-8, the
# test's own sizes): dense 2.1, 2.5, 2.7, 2.6 (2026-12-15); 2.5, 2.7, 2.5, 2.3 at 1 thread and
# 2.5, 2.5, 2.2, 2.7 at 2 threads (2026-12-21, build of 69990f1, `OMP_NUM_THREADS=N SHOAL_KEEP=1
# /usr/bin/python3 tests/regression/test_collapse.py build/shoal .`, N = 1, 2); loose 2.2, 2.0,
# 2.3, 2.2; 2.2, 2.4, 2.2, 2.5; 2.2, 2.1, 2.3, 2.5. Over the 12 runs: dense mean 2.49, sd 0.19;
# loose 2.26, sd 0.15 (one thread against two moves a run by up to 0.4, rms 0.23 for the
# difference: the same scatter as a seed's). The build of ac9e5f3, 1 thread: dense 2.3, 2.7, 2.5,
# 2.3, loose 2.4, 2.4, 2.2, 2.3 (its rounding differs: seed 5 moved by 0.2 both ways). One run
# must lie within 4 sd of its kind's mean, the mean of the four seeds within 3 standard errors
# (3 sd / 2).
LF_MEAN_SD = {"dense": (2.49, 0.19), "loose": (2.26, 0.15)}
# The height: a < 1.15 keeps an undisturbed top (Lube: H_f/L_i ~ a, i.e. H_f/H_i ~ 1);
# it must not grow (the column cannot rise) and must not drop below half.
# Further preparation seeds, collapsed only for the loose-vs-dense comparison (seed 5, in
# PROTOCOLS, carries every other check).
EXTRA_SEEDS = (6, 7, 8)
HF_BAND = (0.5, 1.1)



def last_frame(folder):
    """The last particles_*.h5 frame a run wrote into folder."""
    return Results(folder).last_frame()


def grains_outside_domain(x, r):
    """How many grains (centres x, radii r) stick out of the collapse domain by more than 0.1 r."""
    lo, hi = np.zeros(3), np.array(tiny_columns.DOMAIN_HI)
    inside = np.all((x - r[:, None] >= lo - 0.1 * r[:, None]) & (x + r[:, None] <= hi + 0.1 * r[:, None]), axis=1)
    return int((~inside).sum())


def run(args, cwd):
    return subprocess.run([SHOAL] + [str(a) for a in args], cwd=cwd, capture_output=True, text=True,
                          timeout=TIMEOUT_S)


class ColumnCollapse(unittest.TestCase):
    tmp = None
    prep = {}
    coll = {}
    packing = {}
    start = {}

    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.mkdtemp(prefix="shoal_collapse_")
        if os.environ.get("SHOAL_KEEP"):
            print("test_collapse: keeping %s" % cls.tmp, file=sys.stderr)
        cls.seed_runouts = {kind: [] for kind in PROTOCOLS}
        cls.seed_dirs = {kind: [] for kind in PROTOCOLS}
        for seed in EXTRA_SEEDS:  # loose vs dense is compared over several seeds (see the test)
            for kind, proto in PROTOCOLS.items():
                tag = "%s_seed%d" % (kind, seed)
                scene = os.path.join(cls.tmp, "prepare_%s.toml" % tag)
                with open(scene, "w") as f:
                    f.write(PREPARE.format(kind=kind, **dict(proto, seed=seed)))
                out = os.path.join(cls.tmp, "prepare_%s" % tag)
                p = run(["run", scene, "--out", out, "-q"], cls.tmp)
                if p.returncode != 0:
                    raise AssertionError("preparation %s failed (%d):\n%s%s" % (tag, p.returncode, p.stdout, p.stderr))
                scene = os.path.join(cls.tmp, "collapse_%s.toml" % tag)
                with open(scene, "w") as f:
                    f.write(COLLAPSE.format(kind=kind, packing=os.path.join(out, "packing.h5"), t_end=T_END))
                out = os.path.join(cls.tmp, "collapse_%s" % tag)
                p = run(["run", scene, "--out", out, "-q"], cls.tmp)
                if p.returncode != 0:
                    raise AssertionError("collapse %s failed (%d):\n%s%s" % (tag, p.returncode, p.stdout, p.stderr))
                cls.seed_runouts[kind].append(read_summary(out)["runout_Lf_over_Li"])
                cls.seed_dirs[kind].append(out)
        for kind, proto in PROTOCOLS.items():
            scene = os.path.join(cls.tmp, "prepare_%s.toml" % kind)
            with open(scene, "w") as f:
                f.write(PREPARE.format(kind=kind, **proto))
            out = os.path.join(cls.tmp, "prepare_%s" % kind)
            t0 = time.time()
            p = run(["run", scene, "--out", out, "-q"], cls.tmp)
            if p.returncode != 0:
                raise AssertionError("preparation %s failed (%d):\n%s%s" % (kind, p.returncode, p.stdout, p.stderr))
            cls.prep[kind] = read_summary(out)
            cls.packing[kind] = os.path.join(out, "packing.h5")
            with h5py.File(cls.packing[kind], "r") as h:
                cls.start[kind] = (h["position"][:], h["radius"][:], h["id"][:])
            scene = os.path.join(cls.tmp, "collapse_%s.toml" % kind)
            with open(scene, "w") as f:
                f.write(COLLAPSE.format(kind=kind, packing=cls.packing[kind], t_end=T_END))
            out = os.path.join(cls.tmp, "collapse_%s" % kind)
            p = run(["run", scene, "--out", out, "-q"], cls.tmp)
            if p.returncode != 0:
                raise AssertionError("collapse %s failed (%d):\n%s%s" % (kind, p.returncode, p.stdout, p.stderr))
            cls.coll[kind] = read_summary(out)
            cls.coll[kind]["_dir"] = out
            c, pr = cls.coll[kind], cls.prep[kind]["preparation"]
            print("test_collapse: %s: phi = %.3f (bulk %.3f), %d grains, L_f/L_i = %.3f, H_f/H_i = %.3f, "
                  "t_stop = %.3f s, %.1f s wall" % (kind, pr["packing_fraction"], pr["packing_fraction_bulk"],
                                                    pr["n_particles"], c["runout_Lf_over_Li"],
                                                    c["height_Hf_over_Hi"], c["t_stop_s"], time.time() - t0),
                  file=sys.stderr)
            cls.seed_runouts[kind].append(c["runout_Lf_over_Li"])
            cls.seed_dirs[kind].append(out)
        print("test_collapse: L_f/L_i over seeds %s and %d: dense %s, loose %s" % (
            EXTRA_SEEDS, PROTOCOLS["dense"]["seed"], cls.seed_runouts["dense"], cls.seed_runouts["loose"]),
              file=sys.stderr)

    @classmethod
    def tearDownClass(cls):
        if cls.tmp and not os.environ.get("SHOAL_KEEP"):
            shutil.rmtree(cls.tmp, ignore_errors=True)

    def test_preparation_completes_and_is_a_column(self):
        for kind in PROTOCOLS:
            pr = self.prep[kind]["preparation"]
            self.assertTrue(pr["completed"], kind)
            self.assertEqual(self.prep[kind]["stopped_by"], "prepared", kind)
            self.assertGreater(pr["trimmed_grains"], 0, kind)  # the pour overfilled the column, then was cut
            # a random packing, not a crystal and not a half-empty box: below random close
            # packing (0.64); above 0.33 nominal and in the bulk (measured: dense 0.532-0.537,
            # loose with aids 0.38-0.40 nominal in so narrow a column; a lattice that landed
            # in stacked columns once gave 0.36 nominal with a 0.20 bulk)
            self.assertGreater(pr["packing_fraction"], 0.33, kind)
            self.assertGreater(pr["packing_fraction_bulk"], 0.33, kind)
            self.assertLess(pr["packing_fraction"], 0.64, kind)
            self.assertLessEqual(self.start[kind][0][:, 1].max(), 8e-3 + 1e-12, kind)  # trimmed at H_i

    def test_dense_is_denser_than_loose(self):
        # nominal (the study's definition): the bulk region of so small a column is only
        # 6 d x 4 d x 2 d and too noisy; both columns have the same walls
        self.assertGreater(self.prep["dense"]["preparation"]["packing_fraction"],
                           self.prep["loose"]["preparation"]["packing_fraction"] + 0.05)

    def test_packing_file_round_trips(self):
        # the collapse starts from exactly the packing the preparation wrote: its first
        # frame holds the same grains (ids, radii, positions) as packing.h5
        for kind in PROTOCOLS:
            x0, r0, id0 = self.start[kind]
            self.assertEqual(len(r0), self.prep[kind]["preparation"]["n_particles"])
            first = os.path.join(self.coll[kind]["_dir"], "particles_000000.h5")
            with h5py.File(first, "r") as h:
                self.assertEqual(float(h.attrs["time"]), 0.0)
                x, r, ids = h["position"][:], h["radius"][:], h["id"][:]
            o0, o = np.argsort(id0), np.argsort(ids)
            np.testing.assert_array_equal(id0[o0], ids[o])
            np.testing.assert_array_equal(r0[o0], r[o])
            np.testing.assert_array_equal(x0[o0], x[o])

    def test_stored_packing_keeps_the_grains(self):
        # `shoal-post store-packing` (the compact copy committed for the study-size columns) keeps
        # every grain's id, radius and position bit for bit, refuses an unfinished
        # preparation, and the stored file is a packing a collapse scene accepts
        tool = [sys.executable, os.path.join(SOURCE_DIR, "python", "shoal-post"), "store-packing"]
        kind = "dense"
        stored = os.path.join(self.tmp, "stored_%s.h5" % kind)
        p = subprocess.run(tool + [os.path.dirname(self.packing[kind]), stored],
                           capture_output=True, text=True, timeout=TIMEOUT_S)
        self.assertEqual(p.returncode, 0, p.stderr)
        x0, r0, id0 = self.start[kind]
        with h5py.File(stored, "r") as h:
            np.testing.assert_array_equal(h["id"][:], id0)
            np.testing.assert_array_equal(h["radius"][:], r0)
            np.testing.assert_array_equal(h["position"][:], x0)
            pr = json.loads(h.attrs["preparation_summary"])
            stored_pairs, stored_springs = h["contacts/ids"][:], h["contacts/spring"][:]
        self.assertEqual(pr["packing_fraction"], self.prep[kind]["preparation"]["packing_fraction"])
        # the springs: the preparation's packing.h5 holds them, the stored file keeps them, and
        # the fallback for older packing files (the run's checkpoint, shoal_post.checkpoint)
        # finds the same ones
        with h5py.File(self.packing[kind], "r") as h:
            pairs, springs = h["contacts/ids"][:], h["contacts/spring"][:]
        self.assertEqual(len(pairs), self.prep[kind]["preparation"]["contact_springs"])
        self.assertGreater(len(pairs), len(r0))  # a settled packing: more contacts than grains
        self.assertGreater(np.abs(springs).max(), 0.0)
        np.testing.assert_array_equal(stored_pairs, pairs)
        np.testing.assert_array_equal(stored_springs, springs)
        ck_pairs, ck_springs = springs_from_checkpoint(os.path.join(os.path.dirname(self.packing[kind]), "checkpoint.bin"))
        np.testing.assert_array_equal(ck_pairs, pairs)
        np.testing.assert_array_equal(ck_springs, springs)
        # the collapse loaded every one of them
        self.assertEqual(self.coll[kind]["packing_contact_springs_loaded"], len(pairs))
        unfinished = os.path.join(self.tmp, "unfinished")
        os.makedirs(unfinished, exist_ok=True)
        shutil.copy(self.packing[kind], unfinished)
        with open(os.path.join(unfinished, "summary.json"), "w") as f:
            json.dump({"stopped_by": "interrupted", "preparation": {"completed": False}}, f)
        p = subprocess.run(tool + [unfinished, os.path.join(self.tmp, "no.h5")],
                           capture_output=True, text=True, timeout=TIMEOUT_S)
        self.assertNotEqual(p.returncode, 0)
        self.assertFalse(os.path.exists(os.path.join(self.tmp, "no.h5")))
        scene = os.path.join(self.tmp, "collapse_%s.toml" % kind)
        p = run(["check", scene, "--set", 'particles.from="%s"' % stored], self.tmp)
        self.assertEqual(p.returncode, 0, p.stdout + p.stderr)

    def test_no_grain_lost(self):
        for kind in PROTOCOLS:
            n0 = self.prep[kind]["preparation"]["n_particles"]
            self.assertEqual(self.coll[kind]["n_particles"], n0, kind)
            with h5py.File(last_frame(self.coll[kind]["_dir"]), "r") as h:
                x, r = h["position"][:], h["radius"][:]
            self.assertEqual(len(r), n0, kind)
            outside = grains_outside_domain(x, r)
            self.assertEqual(outside, 0, "%s: %d grains outside the domain" % (kind, outside))

    def test_stops_before_t_end(self):
        # The rule stops a run when the deposit's front and height have been still for 0.1 s. At
        # rest means: the grains behind the front (the deposit) hold a kinetic energy below 1% of
        # m g d per grain (what they would gain falling one diameter), and none of them moves at
        # sqrt(g d) (the speed of a grain that has fallen d/2). Measured at the stop, seeds 5-8 at
        # 1 and 2 threads (2026-12-21, the runs of LF_MEAN_SD): deposit kinetic energy 2.4e-7 to
        # 4.1e-3 m g d per grain, its fastest grain 0.01-0.70 sqrt(g d). The grains beyond the front
        # (7-15% of them) roll on the floor towards the end wall at up to 1.6 sqrt(g d): without
        # rolling resistance nothing stops a sphere rolling on a flat floor, and they are no part
        # of the deposit (the old bound, every grain below 0.5 m/s = 5 sqrt(g d), let anything
        # short of a blow-up pass).
        g, scale = 9.81, math.sqrt(9.81 * 1e-3)
        for kind in PROTOCOLS:
            c = self.coll[kind]
            self.assertEqual(c["stopped_by"], "deposit_at_rest", kind)
            self.assertLess(c["t_stop_s"], T_END, kind)
            for folder in self.seed_dirs[kind]:
                s = read_summary(folder)
                self.assertEqual(s["stopped_by"], "deposit_at_rest", folder)
                with h5py.File(last_frame(folder), "r") as h:
                    x, v, r = h["position"][:], h["velocity"][:], h["radius"][:]
                    self.assertAlmostEqual(float(h.attrs["time"]), s["t_stop_s"], places=9)
                deposit = x[:, 0] <= s["front_position_final_m"]
                # the deposit holds most grains (measured 82-94%), so its energy speaks for the run
                self.assertGreater(int(deposit.sum()), 0.7 * len(r), folder)
                speed = np.linalg.norm(v[deposit], axis=1)
                m = 2500.0 * 4.0 / 3.0 * math.pi * r[deposit] ** 3
                kinetic = 0.5 * float((m * speed ** 2).sum()) / float((m * g * 2 * r[deposit]).sum())
                print("test_collapse: %s at rest: deposit kinetic energy %.1e m g d per grain, fastest %.2f sqrt(g d)"
                      % (os.path.basename(folder), kinetic, speed.max() / scale), file=sys.stderr)
                self.assertLess(kinetic, 0.01, folder)
                self.assertLess(speed.max(), scale, folder)

    def test_runout_in_band(self):
        for kind in PROTOCOLS:
            c = self.coll[kind]
            mean, sd = LF_MEAN_SD[kind]
            for runout in self.seed_runouts[kind]:
                self.assertLess(abs(runout - mean), 4 * sd, "%s: one run %.2f" % (kind, runout))
            seeds_mean = sum(self.seed_runouts[kind]) / len(self.seed_runouts[kind])
            self.assertLess(abs(seeds_mean - mean), 3 * sd / 2, "%s: mean of four seeds %.3f" % (kind, seeds_mean))
            self.assertGreaterEqual(c["height_Hf_over_Hi"], HF_BAND[0], kind)
            self.assertLessEqual(c["height_Hf_over_Hi"], HF_BAND[1], kind)

    def test_front_rule_port(self):
        # shoal_post.deposit (the deposit rule the plots and studies recompute fronts with) gives
        # the front shoal reported, from the run's last frame
        for kind in PROTOCOLS:
            c = self.coll[kind]
            self.assertAlmostEqual(Rule(c["_dir"]).frame_runout(), c["runout_Lf_over_Li"], places=9, msg=kind)

    def test_post_processing_commands(self):
        # the user-facing collapse plots of python/shoal-post on both collapses
        post = [sys.executable, os.path.join(SOURCE_DIR, "python", "shoal-post")]
        dirs = [self.coll[kind]["_dir"] for kind in PROTOCOLS]
        fronts = os.path.join(self.tmp, "fronts.png")
        for args, pngs in ((["plot-collapse", dirs[0], "--times", "0.1"],
                            [os.path.join(dirs[0], n) for n in ("front.png", "deposit.png", "snapshot_0_100.png")]),
                           (["plot-fronts"] + dirs + ["--out", fronts], [fronts]),
                           (["plot-timeseries", dirs[1]], [os.path.join(dirs[1], "energy.png")])):
            p = subprocess.run(post + args, capture_output=True, text=True, timeout=TIMEOUT_S)
            self.assertEqual(p.returncode, 0, args[0] + ": " + p.stderr)
            for png in pngs:
                self.assertIn(png, p.stdout.splitlines(), args[0])
                with open(png, "rb") as f:
                    self.assertEqual(f.read(8), b"\x89PNG\r\n\x1a\n", png)
        p = subprocess.run(post + ["show", dirs[0], "--get", "stopped_by"], capture_output=True, text=True,
                           timeout=TIMEOUT_S)
        self.assertEqual(p.stdout, "deposit_at_rest\n", p.stderr)
        p = subprocess.run(post + ["plot-collapse", self.tmp], capture_output=True, text=True, timeout=TIMEOUT_S)
        self.assertEqual(p.returncode, 1, "not a results folder: " + p.stdout + p.stderr)

    def test_strain_tool(self):
        # shoal_post.strain (`shoal-post plot-strain`, the shear and volume maps of
        # docs/validation.md): exact on affine maps, then on the two collapses.
        rng = np.random.default_rng(1)
        X = rng.uniform(0.0, 1.0, (400, 2))
        patch = (X[:, 0] > 0.5).astype(int)
        x = X.copy()
        g = 0.3
        x[patch == 0, 0] += g * X[patch == 0, 1]  # simple shear
        x[patch == 1] *= 1.1  # isotropic stretch
        gamma, vol = strain.patch_strain(X, x + 0.7, patch, 2)
        self.assertAlmostEqual(gamma[0], g * math.sqrt(1 + g * g / 4), places=10)  # sqrt(2 E_dev:E_dev)
        self.assertAlmostEqual(vol[0], 0.0, places=10)
        self.assertAlmostEqual(gamma[1], 0.0, places=10)
        self.assertAlmostEqual(vol[1], 1.1 ** 2 - 1, places=10)
        few = strain.patch_strain(X[:3], x[:3], np.zeros(3, dtype=int), 1)
        self.assertTrue(np.isnan(few[0][0]))  # too few grains for a fit: no value
        stats = {}
        for kind in PROTOCOLS:
            res = strain.analyse(self.coll[kind]["_dir"], [0.3], "2 d")
            fr = res["frames"][0]
            pg, pv = fr["patch_gamma"], fr["patch_vol"]
            ok = np.isfinite(pg)
            stats[kind] = (np.mean(pg[ok] < 0.1), np.max(pg[ok]), np.median(pv[ok & (pg <= 1.0)]))
            print("test_collapse: strain 0.3 s after the gate, %s: patches with gamma < 0.1 %.2f, max gamma %.2f, "
                  "median det F - 1 (gamma <= 1) %+.3f" % ((kind,) + stats[kind]), file=sys.stderr)
            self.assertGreater(stats[kind][1], 1.0, kind)  # the column failed: its face sheared apart
        # The loose column compacts on release far more than the dense one (their packing
        # fractions 0.38-0.40 and 0.53 before the gate). The frame nearest 0.3 s after the gate is
        # the run's last (at rest after 0.34 / 0.40 s for seed 5). Median det F - 1 of the coherent
        # patches (2-6 of them), measured 2026-12-21 with the runs of LF_MEAN_SD: loose -0.324 (seed
        # 5, 1 and 2 threads), -0.222, -0.407, -0.460 (seeds 6-8, 1 thread), -0.238, -0.460 (seeds
        # 7, 8, 2 threads); dense -0.001 (seed 5), -0.003 to -0.056 (seeds 6-8); the build of
        # ac9e5f3, seed 5: loose -0.320, dense -0.055; 2026-12-16: loose -0.12, dense -0.055.
        # Loose: mean -0.35, sd 0.09 over seeds and threads; band below -0.10.
        self.assertLess(stats["loose"][2], -0.10)
        self.assertLess(stats["loose"][2], stats["dense"][2])

    # Known discrepancy with the study, tracked rather than hidden: the study's dry result (4.01
    # loose vs 3.69 dense) is loose >= dense; shoal's loose column compacts when the preparation
    # aids are removed and runs out LESS (also on the 20 d column: 2.15 vs 2.60, and at the
    # study's size: 2.61 vs 2.88, docs/validation.md). With a rolling spring (mu_r 0.1 or 0.3)
    # in both collapses the loose column keeps more of its height but still runs out less (seeds
    # 5-8, means 1.68 vs 1.83 and 1.50 vs 1.55, 2026-12-16).
    def test_loose_vs_dense_gap_is_the_tracked_one(self):
        # Compared as the mean over seeds 5-8: one seed is a coin toss -- the runout of one tiny
        # column moves by +-0.2 L_i with its seed or with round-off (a change in the
        # integrator's rounding alone turned seed 5 from dense 2.30 / loose 1.90 into 2.10 /
        # 2.20). Measured gaps mean(loose) - mean(dense): -0.30 (2026-12-12), -0.30 (2026-12-15,
        # dense 2.1, 2.5, 2.7, 2.6; loose 2.2, 2.0, 2.3, 2.2), -0.22 (2026-12-16, the 5-bin median
        # front). Band: the per-seed scatter (+-0.2 L_i) gives the difference of two 4-seed means a
        # standard error of 0.2 * sqrt(2/4) = 0.14, so the gap lies within 3 standard errors of
        # -0.26 while nothing has changed: -0.70 < gap < 0. A gap >= 0 means the study's ordering is
        # reproduced: then this test fails on purpose, and becomes loose >= dense.
        dense, loose = self.seed_runouts["dense"], self.seed_runouts["loose"]
        self.assertEqual(len(dense), len(EXTRA_SEEDS) + 1)
        self.assertEqual(len(loose), len(EXTRA_SEEDS) + 1)
        gap = sum(loose) / len(loose) - sum(dense) / len(dense)
        print("test_collapse: mean L_f/L_i loose - dense = %+.3f (dense %s, loose %s)" % (gap, dense, loose),
              file=sys.stderr)
        self.assertLess(gap, 0.0, "loose >= dense reproduced (gap %+.3f): replace this test by loose >= dense" % gap)
        self.assertGreater(gap, -0.70, "the loose-dense gap %+.3f is wider than the tracked one" % gap)


def main():
    global SHOAL, SOURCE_DIR
    if len(sys.argv) < 3:
        sys.stderr.write(__doc__)
        return 2
    SHOAL = os.path.abspath(sys.argv[1])
    SOURCE_DIR = os.path.abspath(sys.argv[2])
    prog = unittest.main(argv=[sys.argv[0]] + sys.argv[3:], exit=False)
    return 0 if prog.result.wasSuccessful() else 1


if __name__ == "__main__":
    sys.exit(main())
