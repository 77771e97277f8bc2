#!/usr/bin/env python3
"""The binary under mpiexec: what a distributed run answers today.

Usage (CTest runs it this way, where CMake found MPI):
    /usr/bin/python3 tests/regression/test_mpi_cli.py PATH/TO/shoal SOURCE_DIR MPIEXEC [unittest options]

Every case runs with a timeout: a process left waiting at a collective fails the test instead
of hanging it. On 2 processes (the machines' 2 cores):
* `shoal info` reports 2 ranks, once; `shoal check` the process grid, once;
* a [parallel] layout whose product is not the process count, and one whose boxes are thinner
  than a ghost layer (a pair cutoff and a skin), exit 2 on every process with the key named;
* the settling demo on 2 processes: the same grains, and its log rows those of one process to
  round-off (the sums over contacts run in another order), one set of output files;
* a checkpoint written on 2 processes restarts on 1 and on 3;
* the tiny dry dense column (python/shoal_post/tiny_columns.py) collapses on 3 processes, and
  on 2 restarted on 3 halfway, to the runout and final height of one process within the
  scatter of a chaotic collapse (the cut planes follow the grains: rebalanced);
* a process killed mid-run takes the run down with a message, no hang;
* CFD-DEM (every process holds the whole fluid grid): the settling grain released on a cut
  between 2 processes falls as on one; the tiny wet dense column on 2 processes restarted on
  3 gives one process's pore pressures, front and height;
* fluid-only scenes (the cavity, the Taylor-Green vortex) with the hypre pressure solve on 2 and 4
  processes give one process's fields and pressure iterations;
* scenes with what does not run over several processes yet (a shear cell) exit 2 naming it;
* the same scene on one process (mpiexec -n 1) runs as without mpiexec.
"""

import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import unittest

SHOAL = MPIEXEC = SOURCE = None
TIMEOUT = 120
# The tiny column's bands against one process (see test_tiny_column_collapses_as_on_one_process).
ONE_THREAD = dict(os.environ, OMP_NUM_THREADS="1")
LF_BAND = 0.2
H_BAND = 0.04


def mpirun(n, *args):
    # Oversubscribed processes yield while they wait (OpenMPI polls otherwise), one thread each
    # (processes x threads beyond the cores slow a run tenfold).
    cmd = [MPIEXEC, "--oversubscribe", "--mca", "mpi_yield_when_idle", "1", "-n", str(n), SHOAL] + list(args)
    return subprocess.run(cmd, capture_output=True, text=True, timeout=TIMEOUT, env=ONE_THREAD)


def children(pid):
    """The process ids whose parent is pid (from /proc)."""
    kids = []
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            with open("/proc/%s/stat" % entry) as f:
                fields = f.read().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid:
            kids.append(int(entry))
    return kids


class MpiCli(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.mkdtemp(prefix="shoal_mpi_cli.")
        self.scene = os.path.join(SOURCE, "cases", "demo", "settling_box.toml")

    def tearDown(self):
        shutil.rmtree(self.tmp, ignore_errors=True)

    def prepare_dense(self, protocol, env=None):
        """A tiny dense packing (python/shoal_post/tiny_columns.py's PREPARE with `protocol`),
        prepared on one process; returns its packing.h5."""
        sys.path.insert(0, os.path.join(SOURCE, "python"))
        from shoal_post import tiny_columns as tc
        prep_scene = os.path.join(self.tmp, "prepare.toml")
        with open(prep_scene, "w") as f:
            f.write(tc.PREPARE.format(kind="dense", **protocol))
        prep = os.path.join(self.tmp, "prepare")
        p = subprocess.run([SHOAL, "run", prep_scene, "-o", prep, "-q"], capture_output=True, text=True, timeout=300,
                           env=env)
        self.assertEqual(p.returncode, 0, p.stdout + p.stderr)
        return os.path.join(prep, "packing.h5")

    def run_2_restarted_on_3(self, scene, out, split_at):
        """`scene` on 2 processes to t = split_at into `out`, then restarted there on 3 (3 slabs
        along x) to the scene's end."""
        p = mpirun(2, "run", scene, "-o", out, "-q", "--set", "time.t_end=%g" % split_at)
        self.assertEqual(p.returncode, 0, p.stdout + p.stderr)
        p = mpirun(3, "run", scene, "--restart", os.path.join(out, "checkpoint.bin"), "-q",
                   "--set", "parallel.ranks=[3, 1, 1]")
        self.assertEqual(p.returncode, 0, p.stdout + p.stderr)

    def test_info_reports_the_ranks_once(self):
        p = mpirun(2, "info")
        self.assertEqual(p.returncode, 0, p.stderr)
        info = json.loads(p.stdout)  # one JSON document: only the root prints
        self.assertEqual(info["ranks"], 2)
        self.assertTrue(info["mpi"])

    def test_check_reports_the_process_grid_once(self):
        p = mpirun(2, "check", self.scene)
        self.assertEqual(p.returncode, 0, p.stderr)
        self.assertEqual(p.stdout.count("# scene OK"), 1, p.stdout[-400:])
        derived = json.loads(p.stdout.split("# Derived values\n", 1)[1].rsplit("# scene OK", 1)[0])
        self.assertEqual(derived["parallel"], {"processes": 2, "ranks": [1, 2, 1]})  # "auto": the longest axis, y
        p = mpirun(2, "check", self.scene, "--set", "parallel.ranks=[3, 1, 1]")
        self.assertEqual(p.returncode, 2, p.stdout + p.stderr)
        self.assertIn("parallel.ranks", p.stderr)

    def test_layout_that_does_not_match_the_process_count_exits_2(self):
        p = mpirun(2, "run", self.scene, "-o", os.path.join(self.tmp, "a"), "-q", "--set", "parallel.ranks=[3, 1, 1]")
        self.assertEqual(p.returncode, 2, p.stdout + p.stderr)
        self.assertIn("parallel.ranks", p.stderr)
        self.assertIn("mpirun", p.stderr)
        self.assertEqual(p.stderr.count("parallel.ranks"), 1, "one message, from the root: " + p.stderr)

    def test_boxes_thinner_than_a_ghost_layer_exit_2(self):
        # The demo box is 10 d deep along z: 2 processes along z leave 5 d (fine), so ask for
        # a ghost layer wider than 5 d through the skin.
        p = mpirun(2, "run", self.scene, "-o", os.path.join(self.tmp, "b"), "-q", "--set", "parallel.ranks=[1, 1, 2]",
                   "--set", "neighbors.skin=\"6 d\"")
        self.assertEqual(p.returncode, 2, p.stdout + p.stderr)
        self.assertIn("ghost layer", p.stderr)

    def test_two_processes_give_the_run_of_one(self):
        # Two processes evaluating the pairs across their boundary on both sides ("both", the
        # default) and once with the reactions sent back ("once").
        rows = {}
        for n, pairs in ((1, "both"), (2, "both"), ("2once", "once")):
            out = os.path.join(self.tmp, "np%s" % n)
            p = mpirun(2 if n == "2once" else n, "run", self.scene, "-o", out, "-q", "--set", "time.t_end=0.01",
                       "--set", 'parallel.boundary_pairs="%s"' % pairs)
            self.assertEqual(p.returncode, 0, p.stdout + p.stderr)
            with open(os.path.join(out, "summary.json")) as f:
                s = json.load(f)
            self.assertEqual(s["n_particles"], 2000)
            self.assertEqual(s["parallel"]["processes"], 2 if n == "2once" else n)
            with open(os.path.join(out, "timeseries.csv")) as f:
                rows[n] = [line.strip().split(",") for line in f][1:]
            if n != 1:
                self.assertEqual(s["parallel"]["boundary_pairs"], pairs)
                self.assertEqual(s["parallel"]["ranks"], [1, 2, 1])  # "auto": slabs along y, the longest
                self.assertGreater(s["parallel"]["ghosts_max"], 0)
                self.assertLess(s["parallel"]["imbalance_max_over_mean"], 1.1)
                self.assertTrue(os.path.exists(os.path.join(out, "particles.xmf")))
        # Columns: time, step, energies (5), coordination, contacts, overlap, speed, rebuilds,
        # wall forces: every number within 1e-6 relative of one process's (measured: the first
        # difference shows after 0.03 s, in the 10th digit of a wall force).
        for two in (2, "2once"):
            self.assertEqual(len(rows[1]), len(rows[two]))
            for a, b in zip(rows[1], rows[two]):
                for x, y in zip(a, b):  # (the distributed runs' last column, the imbalance, is their own)
                    x, y = float(x), float(y)
                    self.assertLessEqual(abs(x - y), 1e-6 * max(abs(x), abs(y)) + 1e-12, (two, a[0], x, y))

    def test_checkpoint_restarts_on_another_process_count(self):
        # 2 processes to 0.01 s, then restarted on 1 and on 3 to 0.011 s (about 500 steps),
        # against one process straight to 0.011 s. A restart builds its list anew and re-evaluates the forces from
        # the saved springs (not bit for bit): measured, the restarts agree with each other
        # in every printed digit and with the straight run to 2e-5 (elastic energy) and 1.3e-5
        # (rotational kinetic energy) relative, 500 steps on.
        first = os.path.join(self.tmp, "first")
        p = mpirun(2, "run", self.scene, "-o", first, "-q", "--set", "time.t_end=0.01")
        self.assertEqual(p.returncode, 0, p.stdout + p.stderr)
        ends = {}
        for n in (1, 3):
            out = os.path.join(self.tmp, "restart%d" % n)
            shutil.copytree(first, out)
            p = mpirun(n, "run", self.scene, "--restart", os.path.join(out, "checkpoint.bin"), "-q",
                       "--set", "time.t_end=0.011")
            self.assertEqual(p.returncode, 0, p.stdout + p.stderr)
            with open(os.path.join(out, "timeseries.csv")) as f:
                ends[n] = [float(x) for x in f.read().strip().splitlines()[-1].split(",")[:12]]
        straight = os.path.join(self.tmp, "straight")
        p = mpirun(1, "run", self.scene, "-o", straight, "-q", "--set", "time.t_end=0.011")
        self.assertEqual(p.returncode, 0, p.stdout + p.stderr)
        with open(os.path.join(straight, "timeseries.csv")) as f:
            ref = [float(x) for x in f.read().strip().splitlines()[-1].split(",")[:12]]
        for a, b, c in zip(ends[1], ends[3], ref):
            self.assertLessEqual(abs(a - b), 1e-9 * max(abs(a), abs(b)) + 1e-15)
            self.assertLessEqual(abs(a - c), 1e-3 * max(abs(a), abs(c)) + 1e-15)

    def test_tiny_column_collapses_as_on_one_process(self):
        # The tiny dense column (474 grains after the trim, 60 d x 12 d x 6 d, gate at 10 d):
        # prepared on one process, collapsed on 1 and 3 processes (3 slabs along x: the column
        # fills the first sixth, so the cuts must move to it), and on 2 to t = 0.15 s restarted
        # on 3. The processes change the order of the sums over contacts, so the runs part at
        # round-off and the collapse amplifies it. Measured (OMP_NUM_THREADS=1, 3c2b765+): one
        # process L_f/L_i 2.5, H_f/H_i 0.847 (the same on 2 threads, and for any sort
        # interval); its round-off variants: the full force list 2.6 / 0.858, 2 processes
        # 2.6 / 0.833-0.848, 3 processes 2.6-2.7 / 0.841-0.859, 4 processes 2.6 / 0.877, 2
        # restarted on 3 2.6 / 0.833: the round-off scatter spans 2.5-2.7 (two 1 d bins of the
        # front) and 0.833-0.877. Preparation seeds 6 and 7 of the same protocol give
        # 2.5 / 0.801 and 2.2 / 0.877 (+-0.15 L_i, +-0.04 H_i). Bands against one process: the
        # round-off scatter, LF_BAND and H_BAND.
        sys.path.insert(0, os.path.join(SOURCE, "python"))
        from shoal_post import tiny_columns as tc
        packing = self.prepare_dense(tc.PROTOCOLS["dense"])
        scene = os.path.join(self.tmp, "collapse.toml")
        with open(scene, "w") as f:
            f.write(tc.COLLAPSE.format(kind="dense", packing=packing, t_end=tc.T_END))
        ends = {}
        for name, n in (("np1", 1), ("np3", 3)):
            out = os.path.join(self.tmp, name)
            p = mpirun(n, "run", scene, "-o", out, "-q", "--set", "parallel.ranks=[%d, 1, 1]" % n)
            self.assertEqual(p.returncode, 0, p.stdout + p.stderr)
            with open(os.path.join(out, "summary.json")) as f:
                ends[name] = json.load(f)
        first = os.path.join(self.tmp, "np2to3")
        self.run_2_restarted_on_3(scene, first, 0.15)
        with open(os.path.join(first, "summary.json")) as f:
            ends["np2to3"] = json.load(f)
        self.assertEqual(ends["np2to3"]["parallel"]["processes"], 3)
        self.assertGreater(ends["np3"]["parallel"]["rebalances"], 0)
        self.assertLess(ends["np3"]["parallel"]["imbalance_max_over_mean"], 1.5)
        one = ends["np1"]
        self.assertGreater(one["runout_Lf_over_Li"], 1.5)  # it collapsed
        for name in ("np3", "np2to3"):
            s = ends[name]
            self.assertEqual(s["n_particles"], one["n_particles"], name)
            self.assertLessEqual(abs(s["runout_Lf_over_Li"] - one["runout_Lf_over_Li"]), LF_BAND + 1e-9,
                                 (name, s["runout_Lf_over_Li"], one["runout_Lf_over_Li"]))
            self.assertLessEqual(abs(s["height_Hf_over_Hi"] - one["height_Hf_over_Hi"]), H_BAND,
                                 (name, s["height_Hf_over_Hi"], one["height_Hf_over_Hi"]))

    def test_a_killed_process_takes_the_run_down(self):
        # The settling demo runs for far longer than the test waits; one of its processes is
        # killed after the first seconds: mpiexec must end the others and say so.
        out = os.path.join(self.tmp, "killed")
        cmd = [MPIEXEC, "--oversubscribe", "--mca", "mpi_yield_when_idle", "1", "-n", "2", SHOAL, "run", self.scene,
               "-o", out, "-q", "--set", "time.t_end=100"]
        proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=ONE_THREAD)
        try:
            victim = None
            deadline = time.time() + 60
            while victim is None and time.time() < deadline:
                time.sleep(1.0)
                kids = children(proc.pid)
                if len(kids) >= 2 and os.path.exists(os.path.join(out, "timeseries.csv")):
                    victim = max(kids)
            self.assertIsNotNone(victim, "the run's processes did not start")
            os.kill(victim, signal.SIGKILL)
            _, err = proc.communicate(timeout=TIMEOUT)
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.communicate()
        self.assertNotEqual(proc.returncode, 0)
        self.assertIn("signal 9", err)

    def test_settling_grain_crosses_the_cut_as_on_one_process(self):
        # The verification case's grain (cases/verification/settling_grain.toml, two-way
        # coupled here) released on the cut between 2 processes (slabs along y, the longest:
        # the cut at 22.5 d): it falls through it to its terminal velocity, every log row that
        # of one process to 1e-9 relative (the fluid is summed from the same single grain, so
        # only the order of the cells' sums could differ).
        scene = os.path.join(SOURCE, "cases", "verification", "settling_grain.toml")
        rows = {}
        for n in (1, 2):
            out = os.path.join(self.tmp, "grain%d" % n)
            p = mpirun(n, "run", scene, "-o", out, "-q", "--set", "time.t_end=0.08", "--set", "coupling.two_way=true",
                       "--set", 'particles.region_lo=["5.5 d", "22.5 d", "5.5 d"]')
            self.assertEqual(p.returncode, 0, p.stdout + p.stderr)
            with open(os.path.join(out, "timeseries.csv")) as f:
                lines = [line.strip().split(",") for line in f]
            rows[n] = [dict(zip(lines[0], map(float, row))) for row in lines[1:]]
            with open(os.path.join(out, "summary.json")) as f:
                s = json.load(f)
            if n == 2:
                self.assertEqual(s["parallel"]["ranks"], [1, 2, 1])
        self.assertEqual(len(rows[1]), len(rows[2]))
        self.assertGreater(rows[1][-1]["max_speed_m_per_s"], 0.05)  # it fell (terminal velocity ~0.1 m/s)
        for a, b in zip(rows[1], rows[2]):
            for name, x in a.items():  # (the 2-process rows add the imbalance)
                y = b[name]
                self.assertLessEqual(abs(x - y), 1e-9 * max(abs(x), abs(y)) + 1e-15, (name, a["time_s"], x, y))

    def test_tiny_wet_column_collapses_as_on_one_process(self):
        # The wet regression test's dense column (tests/regression/test_wet_collapse.py: 530
        # grains, 15.6 mPa s, gate at 0.2 s, 30 x 6 x 3 fluid cells) on one process to 0.35 s,
        # and on 2 processes to 0.3 s restarted on 3 (oversubscribed) to 0.35 s. Measured to the
        # end of its collapse (0.75 s, 2026-12-22): one process and 3 processes gave the base
        # probe's early mean (the first 0.1 s after the gate) -7.4753 Pa both, the mid probe
        # -9.7471 / -9.7469 Pa, runout 1.8 / 1.8 L_i, height 1.0527 / 1.0530 H_i. Bands: the
        # early means within 0.05 Pa (a hundredth of the suction, a thousand times that
        # scatter), the front within LF_BAND, the height within H_BAND.
        sys.path.insert(0, os.path.join(SOURCE, "tests", "regression"))
        import test_wet_collapse as wc
        packing = self.prepare_dense(wc.PROTOCOLS["dense"], env=ONE_THREAD)
        scene = os.path.join(self.tmp, "collapse.toml")
        with open(scene, "w") as f:
            f.write(wc.collapse_scene("dense", packing, True, t_end=0.35))
        one = os.path.join(self.tmp, "wet1")
        p = mpirun(1, "run", scene, "-o", one, "-q")
        self.assertEqual(p.returncode, 0, p.stdout + p.stderr)
        many = os.path.join(self.tmp, "wet2to3")
        self.run_2_restarted_on_3(scene, many, 0.3)
        ends = {}
        for name, out in (("one", one), ("2to3", many)):
            with open(os.path.join(out, "summary.json")) as f:
                ends[name] = json.load(f)
        a, b = ends["one"], ends["2to3"]
        self.assertEqual(b["parallel"]["processes"], 3)
        self.assertEqual(b["n_particles"], a["n_particles"])
        self.assertAlmostEqual(b["simulated_time_s"], a["simulated_time_s"], delta=1e-9)
        print("\n[measured] wet column at %.2f s, 1 process / 2 restarted on 3: base early mean %.4f / %.4f Pa, "
              "mid %.4f / %.4f Pa, front %.2f / %.2f L_i, height %.4f / %.4f H_i" % (
                  a["simulated_time_s"], a["probes"]["base"]["excess_pressure_early_mean_Pa"],
                  b["probes"]["base"]["excess_pressure_early_mean_Pa"], a["probes"]["mid"]["excess_pressure_early_mean_Pa"],
                  b["probes"]["mid"]["excess_pressure_early_mean_Pa"], a["runout_Lf_over_Li"], b["runout_Lf_over_Li"],
                  a["height_Hf_over_Hi"], b["height_Hf_over_Hi"]), file=sys.stderr)
        for probe in ("base", "mid"):
            x, y = (e["probes"][probe]["excess_pressure_early_mean_Pa"] for e in (a, b))
            self.assertLess(x, -3.0, probe)  # the dense column sucks (test_wet_collapse's band)
            self.assertLessEqual(abs(x - y), 0.05, (probe, x, y))
        self.assertLessEqual(abs(b["runout_Lf_over_Li"] - a["runout_Lf_over_Li"]), LF_BAND + 1e-9)
        self.assertLessEqual(abs(b["height_Hf_over_Hi"] - a["height_Hf_over_Hi"]), H_BAND)

    def test_fluid_only_scenes_split_the_pressure_solve(self):
        # The verification suite's fluid cases with the hypre pressure solve (each process its
        # slab of x-layers): on 2 and 4 processes the same fields and the same pressure
        # iterations as on one, to round-off (measured on the cavity: 2e-16 in velocity, 1.4e-14
        # in pressure, 2026-12-25); the multigrid on 2 processes (the grid whole on each) bit for bit.
        import h5py
        import numpy as np

        def last_fields(out):
            frames = sorted(f for f in os.listdir(out) if f.startswith("fields_") and f.endswith(".h5"))
            with h5py.File(os.path.join(out, frames[-1]), "r") as h:
                return h["velocity"][:], h["pressure"][:]

        verification = os.path.join(SOURCE, "cases", "verification")
        for name, t_end in (("cavity_re100", 0.5), ("taylor_green", 0.5)):
            scene = os.path.join(verification, name + ".toml")
            runs = {}
            for solver, n in (("hypre_pfmg", 1), ("hypre_pfmg", 2), ("hypre_pfmg", 4), ("multigrid", 1),
                              ("multigrid", 2)):
                out = os.path.join(self.tmp, "%s_%s_%d" % (name, solver, n))
                args = ["run", scene, "-o", out, "-q", "--set", "time.t_end=%g" % t_end,
                        "--set", 'fluid.pressure_solver="%s"' % solver]
                if n == 1:
                    p = subprocess.run([SHOAL] + args, capture_output=True, text=True, timeout=TIMEOUT, env=ONE_THREAD)
                else:
                    p = mpirun(n, *args)
                if p.returncode == 2 and "this build has no hypre" in p.stderr:
                    self.skipTest("this build has no hypre")
                self.assertEqual(p.returncode, 0, p.stdout + p.stderr)
                with open(os.path.join(out, "summary.json")) as f:
                    summary = json.load(f)
                self.assertEqual(summary["pressure_solver"], solver)
                self.assertTrue(summary["pressure_converged_every_step"], (name, solver, n))
                runs[solver, n] = (summary,) + last_fields(out)
            one = runs["hypre_pfmg", 1]
            for n in (2, 4):
                other = runs["hypre_pfmg", n]
                self.assertEqual(other[0]["steps"], one[0]["steps"], (name, n))
                self.assertAlmostEqual(other[0]["pressure_iterations_per_step"], one[0]["pressure_iterations_per_step"],
                                       places=9, msg=(name, n))
                for a, b, what in ((one[1], other[1], "velocity"), (one[2], other[2], "pressure")):
                    scale = np.abs(a).max()
                    self.assertLess(np.abs(a - b).max(), 1e-11 * scale, (name, n, what))
            mg1, mg2 = runs["multigrid", 1], runs["multigrid", 2]
            self.assertEqual(np.abs(mg1[1] - mg2[1]).max(), 0.0, name)
            # hypre and the multigrid solve the same projection to the tolerance (1e-8)
            self.assertLess(np.abs(one[1] - mg1[1]).max(), 1e-6 * np.abs(mg1[1]).max(), name)

    def test_what_does_not_run_on_several_processes_is_refused_with_the_reason(self):
        scene = os.path.join(SOURCE, "cases", "rheology", "shear_cell_dry.toml")
        p = mpirun(2, "run", scene, "-o", os.path.join(self.tmp, "c"), "-q")
        self.assertEqual(p.returncode, 2, p.stdout + p.stderr)
        self.assertIn("[shear_cell] does not run over several processes yet", p.stderr)

    def test_one_process_runs_as_without_mpiexec(self):
        out = os.path.join(self.tmp, "d")
        p = mpirun(1, "run", self.scene, "-o", out, "-q", "--set", "time.t_end=0.002")
        self.assertEqual(p.returncode, 0, p.stdout + p.stderr)
        with open(os.path.join(out, "summary.json")) as f:
            s = json.load(f)
        self.assertGreater(s["n_particles"], 0)


if __name__ == "__main__":
    SHOAL, SOURCE, MPIEXEC = (os.path.abspath(sys.argv[1]), os.path.abspath(sys.argv[2]), sys.argv[3])
    unittest.main(argv=[sys.argv[0]] + sys.argv[4:])
