#!/usr/bin/env python3
"""A tiny dense and a tiny loose column collapsing in air and in a viscous pore fluid,
through the real shoal binary: the sign of the early excess pore pressure.

Usage:
    /usr/bin/python3 tests/regression/test_wet_collapse.py PATH/TO/shoal SOURCE_DIR [unittest options]

The columns are those of test_collapse.py (shoal_post/tiny_columns.py: L_i = 10 d, H_i = 8 d, W = 6 d, aspect 0.8,
E = 1 MPa), with the dense one poured frictionless (mu = 0 while it is prepared, the
usual way to a dense random packing: phi = 0.59-0.60 here) and the loose one with the
preparation aids (phi = 0.37-0.40); every collapse runs with mu = 0.5 once the gate is open.
Wet: the domain is filled with a fluid of density 1000 and viscosity 15.6 mPa s (2 d cells,
Syamlal-O'Brien drag), the gate opens after 0.2 s at rest in the fluid (the loose column
keeps its aids until then: see PROTOCOLS), probes `base` (2 d up, 0.25 L_i behind the gate)
and `mid` (5 d up). A second wet pair runs at the study's own pore-pressure ratio (2.5 mPa s)
under an open top.

The viscosities: the excess pressure a dilating or compacting layer of height H builds
against its effective stress, p/sigma' ~ mu_f psi H^{1/2} / (2 k (rho_s - rho_f) phi g^{1/2})
(docs/validation.md, "Numerical sensitivity"), grows as mu_f H^{1/2} / k, and k ~ d^2 is the
same here as in the study. A column of 8 d in water keeps (8/50)^{1/2} = 1/2.5 of the ratio of
the study's 50 d column: a fluid 2.5 times as viscous (2.5 mPa s) restores it, the viscosity
scaling of centrifuge modelling, here at 1 g. At that ratio the signs are the study's but
small (dense base -2.0 to -3.2 Pa, loose +3.0 to +6.9 Pa over seeds 5-7, closed or open top)
and the loose column runs out no further than the dense one (x95 within 0.1 L_i). The main
pair therefore runs at 15.6 mPa s, 6.25 times the study's ratio (the value of an earlier,
wrong H^{3/2} scaling, kept because the test's bands were calibrated on it): an amplified
coupling under which the mechanism -- suction, overpressure, the runout contrast -- stands
well clear of the noise.

Checks: the mean excess pore pressure at `base` over
the first 0.1 s after the gate opens is negative for the dense column (dilation: suction)
and positive for the loose one (compaction), and at `mid` negative for the dense one; wet runout < dry runout for each packing (as
the distance holding 95% of the grain volume: see test_wet_runs_out_less_than_dry); no
grain lost (count, and every grain inside the domain); a wet run restarted from its
checkpoint reproduces the uninterrupted run bit for bit.
Needs Python >= 3.11 with numpy and h5py: Debian's /usr/bin/python3.
Set SHOAL_KEEP=1 to keep the temporary folder (its path is printed).
"""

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
    sys.stderr.write("test_wet_collapse.py: needs numpy and h5py (%s); run it with /usr/bin/python3\n" % error)
    sys.exit(2)

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "python"))
import shoal_post.tiny_columns as tc  # noqa: E402  (the tiny columns' scene templates and pore fluid)
from shoal_post.deposit import Rule, volume_quantile  # noqa: E402
from shoal_post.results import Results, read_particles, read_summary  # noqa: E402
from test_collapse import grains_outside_domain  # noqa: E402

SHOAL = None
SOURCE_DIR = None
TIMEOUT_S = 600  # per shoal invocation
T_END = 3.0
GATE_OPENS = 0.2  # s at rest in the fluid before the gate opens
VISCOSITY = 1.56e-2  # Pa s: 6.25 x the study's pore-pressure ratio (see the docstring)
STUDY_VISCOSITY = 2.5e-3  # Pa s: water (1e-3) scaled by (H_study / H_i)^{1/2} = (50 d / 8 d)^{1/2}

# Dense: poured frictionless. Loose: test_collapse's loose column, poured with the aids
# mu = 2 and rolling resistance 1. With mu = 0.5 alone it cannot stand and compacts as soon as
# it is loaded: in the fluid that consolidation raised the base to +22 Pa before the gate
# opened. So the wet loose run keeps the aids on until the gate opens (contact.aids_until),
# and the column stands drained (+0.3 Pa) when it is released, as in the study ("the grains
# settle to rest, then the supporting wall is removed"); dry, the gate opens at t = 0 and the
# aids come off with it. (Without the aids, once drained -- gate at 0.2 or 0.3 s -- its early
# mean after the gate was +0.09 and -0.81 Pa.)
# Measurement knobs (the test's assertions are calibrated on the defaults): SHOAL_WET_SEED, the
# preparation seed; SHOAL_WET_VISCOSITY [Pa s]; SHOAL_WET_TOP = "closed" | "open" (tc.OPEN_TOP).
SEED = int(os.environ.get("SHOAL_WET_SEED", tc.PROTOCOLS["dense"]["seed"]))
VISCOSITY = float(os.environ.get("SHOAL_WET_VISCOSITY", VISCOSITY))
OPEN = os.environ.get("SHOAL_WET_TOP", "closed") == "open"
PROTOCOLS = {"dense": dict(tc.PROTOCOLS["dense"], friction=0.0, seed=SEED),
             "loose": dict(tc.PROTOCOLS["loose"], seed=SEED)}
AIDS = {"dense": None, "loose": (tc.PROTOCOLS["loose"]["friction"], tc.PROTOCOLS["loose"]["rolling"])}

def collapse_scene(kind, packing, wet, t_end=T_END, viscosity=None, open_top=None):
    scene = tc.COLLAPSE.format(kind=kind, packing=packing, t_end=t_end)
    if wet:
        scene = scene.replace("open_time = 0.0", "open_time = %g" % GATE_OPENS) + tc.WET.format(
            viscosity=VISCOSITY if viscosity is None else viscosity)
        if OPEN if open_top is None else open_top:
            scene += tc.OPEN_TOP
        if AIDS[kind]:
            contact = "[contact]\nrestitution = 0.2\nfriction = 0.5\n"
            assert contact in scene
            scene = scene.replace(contact, contact + "aids_until = %g\naid_friction = %g\naid_rolling_friction = %g\n"
                                  % ((GATE_OPENS,) + AIDS[kind]))
        # A dense column held by suction fails slowly (its front creeps ~1 bin per 0.05 s until
        # ~0.5 s): test_collapse's "still for 0.1 s after 0.2 s" stopped it while it crept.
        scene = scene.replace("still_after = 0.2", "still_after = %g" % (GATE_OPENS + 0.45))
        assert "open_time = %g" % GATE_OPENS in scene and "still_after = %g" % (GATE_OPENS + 0.45) in scene
    return scene


def volume_percentile_x(frame, q):
    """The x below which the fraction q of the grains' volume lies (last frame)."""
    g, _ = read_particles(frame, "position", "radius")
    return volume_quantile(g["position"], g["radius"], q)


def run(args, cwd):
    return subprocess.run([SHOAL] + [str(a) for a in args], cwd=cwd, capture_output=True, text=True,
                          timeout=TIMEOUT_S)


def last_frame(folder):
    return Results(folder).last_frame()


class WetColumnCollapse(unittest.TestCase):
    tmp = None
    prep = {}
    coll = {}  # (kind, "dry" | "wet" | "study") -> summary.json (with "_dir")

    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.mkdtemp(prefix="shoal_wet_collapse_")
        if os.environ.get("SHOAL_KEEP"):
            print("test_wet_collapse: keeping %s" % cls.tmp, file=sys.stderr)
        for kind, proto in PROTOCOLS.items():
            t0 = time.time()
            scene = os.path.join(cls.tmp, "prepare_%s.toml" % kind)
            with open(scene, "w") as f:
                f.write(tc.PREPARE.format(kind=kind, **proto))
            out = os.path.join(cls.tmp, "prepare_%s" % kind)
            p = run(["run", scene, "--out", out, "-q"], cls.tmp)
            if p.returncode != 0:
                raise AssertionError("preparation %s failed (%d):\n%s%s" % (kind, p.returncode, p.stdout, p.stderr))
            cls.prep[kind] = read_summary(out)
            packing = os.path.join(out, "packing.h5")
            for medium in ("dry", "wet", "study"):
                scene = os.path.join(cls.tmp, "%s_%s.toml" % (medium, kind))
                with open(scene, "w") as f:
                    f.write(collapse_scene(kind, packing, medium != "dry", viscosity=STUDY_VISCOSITY
                                           if medium == "study" else None, open_top=True if medium == "study" else None))
                out = os.path.join(cls.tmp, "%s_%s" % (medium, kind))
                p = run(["run", scene, "--out", out, "-q"], cls.tmp)
                if p.returncode != 0:
                    raise AssertionError("%s collapse %s failed (%d):\n%s%s" % (medium, kind, p.returncode, p.stdout,
                                                                               p.stderr))
                cls.coll[kind, medium] = read_summary(out)
                cls.coll[kind, medium]["_dir"] = out
            dry, wet = cls.coll[kind, "dry"], cls.coll[kind, "wet"]
            base = wet["probes"]["base"]
            print("test_wet_collapse: %s: phi = %.3f, L_f/L_i dry %.2f wet %.2f, H_f/H_i dry %.2f wet %.2f, "
                  "at rest dry %.3f s wet %.3f s, base early mean %+.2f Pa (%+.1f, %+.1f), mid %+.2f Pa, %.0f s wall"
                  % (kind, cls.prep[kind]["preparation"]["packing_fraction"], dry["runout_Lf_over_Li"],
                     wet["runout_Lf_over_Li"], dry["height_Hf_over_Hi"], wet["height_Hf_over_Hi"], dry["t_stop_s"],
                     wet["t_stop_s"], base["excess_pressure_early_mean_Pa"], base["excess_pressure_min_Pa"],
                     base["excess_pressure_max_Pa"], wet["probes"]["mid"]["excess_pressure_early_mean_Pa"],
                     time.time() - t0), file=sys.stderr)
            study = cls.coll[kind, "study"]["probes"]
            print("test_wet_collapse: %s at the study's ratio (%g Pa s, open top): L_f/L_i %.2f, base early mean "
                  "%+.2f Pa, mid %+.2f Pa" % (kind, STUDY_VISCOSITY, cls.coll[kind, "study"]["runout_Lf_over_Li"],
                                              study["base"]["excess_pressure_early_mean_Pa"],
                                              study["mid"]["excess_pressure_early_mean_Pa"]), file=sys.stderr)

    @classmethod
    def tearDownClass(cls):
        if cls.tmp and not os.environ.get("SHOAL_KEEP"):
            shutil.rmtree(cls.tmp, ignore_errors=True)

    def test_packings_are_dense_and_loose(self):
        # the contrast the test is about: a dense packing (frictionless pour: 0.59-0.60 nominal
        # on this wall-dominated column, seeds 5-8) and a loose one (0.37-0.40)
        self.assertGreater(self.prep["dense"]["preparation"]["packing_fraction"], 0.57)
        self.assertLess(self.prep["loose"]["preparation"]["packing_fraction"], 0.42)

    def test_dense_column_sucks_and_loose_column_pressurises(self):
        # The study's mechanism: after the gate opens the dense column dilates as it shears
        # and draws fluid in (negative excess pressure at its base), the loose one compacts
        # and pressurises it. Measured with these scenes: dense -7.36 Pa (min -14.8), loose
        # +9.68 Pa (max +17.1); at 11 mPa s, seeds 5-7, dense -6.6, -7.0, -7.5 Pa (the loose
        # runs of that pass lost their aids on loading: docs/validation.md); in water (1 mPa s)
        # both sit at the probe's noise (dense -1.6, loose -0.3 Pa), see the docstring. Seeds 6, 7
        # (2026-12-21, build of 69990f1, `SEED=S` runs of this test, 1 thread): dense -8.57, -8.99
        # Pa, loose +10.39, +7.85 Pa. Band: beyond 3 Pa either way, twice the probe's noise in
        # water, so that a sign at the noise level fails.
        dense = self.coll["dense", "wet"]["probes"]["base"]
        loose = self.coll["loose", "wet"]["probes"]["base"]
        self.assertLess(dense["excess_pressure_early_mean_Pa"], -3.0)
        self.assertGreater(loose["excess_pressure_early_mean_Pa"], 3.0)
        # The dense column dilates through its height: the probe `mid` (5 d up) is in suction too
        # (the study's dense mid-height suction). Measured early means: -9.52 Pa (seed 5), -8.28 Pa
        # (seed 5, a build with another rounding of the kick), -10.91, -9.59 Pa (seeds 6, 7), -7.4
        # to -8.8 Pa (11 mPa s, seeds 5-7; docs/validation.md, "Viscosity-scaled tiny columns").
        # Band as the base's.
        self.assertLess(self.coll["dense", "wet"]["probes"]["mid"]["excess_pressure_early_mean_Pa"], -3.0)

    def test_signs_hold_at_the_studys_pore_pressure_ratio(self):
        # The same pair at 2.5 mPa s (the study's p/sigma' at H_i = 8 d) under an open top (p' = 0
        # on the lid: the excess pressure against the free water, not the closed box's domain
        # mean). Measured early means, seeds 5, 6, 7 (1 thread, 2026-12-25): dense base -2.32,
        # -1.96, -2.59 Pa (mid -2.73, -2.90, -2.36), loose base +5.76, +6.94, +5.74 Pa; closed
        # top: dense -2.99, -2.48, -3.21, loose +4.33, +4.02, +2.98. Bands: dense below -1.0 Pa,
        # loose above +3.0 Pa (half the smallest measured; the seed scatter of a mean is 0.3-0.6 Pa).
        dense = self.coll["dense", "study"]["probes"]
        loose = self.coll["loose", "study"]["probes"]
        self.assertLess(dense["base"]["excess_pressure_early_mean_Pa"], -1.0)
        self.assertLess(dense["mid"]["excess_pressure_early_mean_Pa"], -1.0)
        self.assertGreater(loose["base"]["excess_pressure_early_mean_Pa"], 3.0)

    def test_columns_stand_drained_until_the_gate_opens(self):
        # The aids hold the loose column (and the dense one needs none): before the gate opens
        # neither column compacts, so the base stays near hydrostatic (measured: the loose base
        # peaks at +2.1 Pa in the first 10 ms as the fluid starts, then stays below 0.8 Pa from
        # 0.05 s on, of a hydrostatic 98 Pa; seeds 6, 7: 0.71, 0.54 Pa; the dense base 0.00 Pa;
        # without the aids it rose to +22 Pa). Then the sign test below is about the collapse,
        # not a consolidation already under way when the gate opened. Band 1.5 Pa: under the 3 Pa
        # the collapse's signs must clear, twice the largest measured.
        # The open-top pair at the study's ratio too (measured: dense 0.00, loose 0.21 Pa; this pair's
        # own: dense 0.00, loose 0.46 Pa, on the build of 2026-12-25).
        for kind in PROTOCOLS:
            for medium in ("wet", "study"):
                probes = Results(self.coll[kind, medium]["_dir"]).probes
                t = probes["time_s"]
                self.assertGreater(int((t < GATE_OPENS).sum()), 10, (kind, medium))
                late = np.abs(probes["base_excess_pressure_Pa"][(t > 0.05) & (t < GATE_OPENS)])
                print("test_wet_collapse: %s %s: largest |base excess| before the gate, from 0.05 s: %.2f Pa"
                      % (kind, medium, late.max()), file=sys.stderr)
                self.assertLess(late.max(), 1.5, (kind, medium))

    def test_wet_runs_out_less_than_dry(self):
        # Runout as the distance within which 95% of the grains' volume lies. Not the deposit
        # front of summary.json (the far edge of the contiguous bins at least 0.5 d thick):
        # in air these tiny columns shed a sheet of rolling grains (no rolling resistance;
        # by 1.4-2.8 s 15-20% of them lie at the domain's end wall, 6 L_i), so the dry
        # deposit thins behind them and its front depends on when the run stops: dense 2.30,
        # loose 2.20 at rest after 0.79 / 0.37 s (as here), 2.40 / 1.80 when made to wait
        # 0.3 s instead of 0.1 s, against 1.90 / 2.10 in the fluid that stops the grains
        # together (docs/validation.md, "Viscosity-scaled tiny columns"). Measured x95/L_i:
        # dry 5.07 dense, 3.29 loose; wet 1.46, 1.94 (front rule: dry 2.60 / 2.20, wet 1.80 /
        # 2.10). Seeds 6, 7 (2026-12-21, as above): dry 3.47, 3.41 dense, 5.09, 3.40 loose; wet 1.49,
        # 1.47 dense, 2.01, 1.96 loose. Wet / dry 0.29-0.59 (the fluid shortens the runout by 1.7x or
        # more, docs/validation.md): band below 0.75. The wet runout must also clear the column
        # (1.0) by more than the grains' own spread at rest: measured 1.46-2.01, band above 1.3.
        L_i = 10e-3
        wet_x95 = {}
        for kind in PROTOCOLS:
            dry = volume_percentile_x(last_frame(self.coll[kind, "dry"]["_dir"]), 0.95) / L_i
            wet = volume_percentile_x(last_frame(self.coll[kind, "wet"]["_dir"]), 0.95) / L_i
            wet_x95[kind] = wet
            print("test_wet_collapse: %s: x95/L_i dry %.2f wet %.2f" % (kind, dry, wet), file=sys.stderr)
            self.assertLess(wet, 0.75 * dry, kind)
            self.assertGreater(wet, 1.3, kind)  # the wet column did collapse past the gate
        # The study's wet result and Rondon et al.'s (2011, Phys. Fluids 23, 073301): under the
        # fluid the loose column (compacting, pressurised base) runs out further than the dense
        # one (dilating, suction). Measured margin 0.48 L_i (1.94 against 1.46; seeds 6, 7: 0.52,
        # 0.49), above twice the seed scatter of one tiny column's runout (+-0.2 L_i,
        # test_collapse.py). Band: more than 0.3 L_i (the margin's own scatter over seeds is 0.02).
        self.assertGreater(wet_x95["loose"], wet_x95["dense"] + 0.3, "wet loose runs out further than wet dense")

    def test_every_run_stops_at_rest(self):
        for key, c in self.coll.items():
            self.assertEqual(c["stopped_by"], "deposit_at_rest", key)
            self.assertLess(c["t_stop_s"], T_END, key)

    def test_no_grain_lost(self):
        for (kind, medium), c in self.coll.items():
            n0 = self.prep[kind]["preparation"]["n_particles"]
            self.assertEqual(c["n_particles"], n0, (kind, medium))
            with h5py.File(last_frame(c["_dir"]), "r") as h:
                x, r = h["position"][:], h["radius"][:]
            self.assertEqual(len(r), n0, (kind, medium))
            outside = grains_outside_domain(x, r)
            self.assertEqual(outside, 0, "%s %s: %d grains outside the domain" % (medium, kind, outside))

    def test_front_rule_port(self):
        # shoal_post.deposit recomputes the front shoal reported from each run's last frame
        for key, c in self.coll.items():
            self.assertAlmostEqual(Rule(c["_dir"]).frame_runout(), c["runout_Lf_over_Li"], places=9, msg=key)

    def test_post_processing_commands(self):
        # the wet-run plots of python/shoal-post: probes and field maps, local permeability
        post = [sys.executable, os.path.join(SOURCE_DIR, "python", "shoal-post")]
        wet = self.coll["dense", "wet"]["_dir"]
        for args, names in ((["plot-pore-pressure", wet, "--times", "%g" % (GATE_OPENS + 0.1)],
                             ("pore_pressure.png", "fields_%s.png" % ("%.3f" % (GATE_OPENS + 0.1)).replace(".", "_"))),
                            (["plot-permeability", wet], ("permeability.png",))):
            p = subprocess.run(post + args, capture_output=True, text=True, timeout=TIMEOUT_S)
            self.assertEqual(p.returncode, 0, args[0] + ": " + p.stderr)
            for name in names:
                path = os.path.join(wet, name)
                self.assertIn(path, p.stdout.splitlines(), args[0])
                with open(path, "rb") as f:
                    self.assertEqual(f.read(8), b"\x89PNG\r\n\x1a\n", path)

    def test_restart_reproduces_the_uninterrupted_run(self):
        # The wet loose collapse to 0.02 s after the gate opens, straight and as two halves
        # (the second from the first's checkpoint, written after the aids came off): same
        # backend and threads, so the grains and the fluid agree bit for bit.
        packing = os.path.join(self.tmp, "prepare_loose", "packing.h5")
        t_end = GATE_OPENS + 0.02
        scene = os.path.join(self.tmp, "restart_loose.toml")
        with open(scene, "w") as f:
            f.write(collapse_scene("loose", packing, True, t_end=t_end))
        straight, part = os.path.join(self.tmp, "restart_straight"), os.path.join(self.tmp, "restart_part")
        p = run(["run", scene, "--out", straight, "-q"], self.tmp)
        self.assertEqual(p.returncode, 0, p.stderr)
        p = run(["run", scene, "--out", part, "-q", "--set", "time.t_end=%g" % (GATE_OPENS + 0.01)], self.tmp)
        self.assertEqual(p.returncode, 0, p.stderr)
        p = run(["run", scene, "--restart", os.path.join(part, "checkpoint.bin"), "-q"], self.tmp)
        self.assertEqual(p.returncode, 0, p.stderr)
        summaries = [read_summary(folder) for folder in (straight, part)]
        self.assertAlmostEqual(summaries[1]["simulated_time_s"], summaries[0]["simulated_time_s"], places=12)
        self.assertEqual(summaries[0]["steps"], summaries[1]["steps"])
        self.assertEqual(summaries[0]["fluid_steps"], summaries[1]["fluid_steps"])
        with h5py.File(last_frame(straight), "r") as a, h5py.File(last_frame(part), "r") as b:
            self.assertAlmostEqual(float(a.attrs["time"]), float(b.attrs["time"]), places=12)
            ia, ib = np.argsort(a["id"][:]), np.argsort(b["id"][:])
            dx = np.abs(a["position"][:][ia] - b["position"][:][ib]).max()
            dv = np.abs(a["velocity"][:][ia] - b["velocity"][:][ib]).max()
            vmax = np.abs(a["velocity"][:]).max()
        self.assertGreater(vmax, 1e-3)  # the column is moving: the comparison is not of a bed at rest
        # Bit for bit: the checkpoint keeps the rows, list, springs, build positions and slabs,
        # and a step rounds the same whether or not the velocities were observed before it.
        # (Before both were so, the halves drifted apart by 2.4e-9 m/s within 0.01 s: a dense
        # column in motion amplifies a last-bit difference e-fold every few contact times.)
        self.assertEqual(dx, 0.0, "positions differ")
        self.assertEqual(dv, 0.0, "velocities differ")
        for name in ("base", "mid"):  # the fluid too (measured: 0.0 Pa apart)
            self.assertEqual(summaries[0]["probes"][name]["excess_pressure_final_Pa"],
                             summaries[1]["probes"][name]["excess_pressure_final_Pa"], name)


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
