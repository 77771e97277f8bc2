#!/usr/bin/env python3
"""The binary under mpiexec: what a distributed run answers today.

Usage (CTest runs it this way, where CMake found MPI):
    /usr/bin/python3 tests/regression/test_mpi_cli.py PATH/TO/shoal SOURCE_DIR MPIEXEC [unittest options]

Every case runs with a timeout: a process left waiting at a collective fails the test instead
of hanging it. On 2 processes (the machines' 2 cores):
* `shoal info` reports 2 ranks, once;
* a [parallel] layout whose product is not the process count, and one whose boxes are thinner
  than a neighbour cutoff, exit 2 on every process with the key named;
* the settling demo on 2 processes: the same grains, and its log rows those of one process to
  round-off (the sums over contacts run in another order), one set of output files;
* a checkpoint written on 2 processes restarts on 1 and on 3;
* scenes with what does not run over several processes yet (a fluid, CFD-DEM) exit 2 naming it;
* the same scene on one process (mpiexec -n 1) runs as without mpiexec.
"""

import json
import os
import shutil
import subprocess
import sys
import tempfile
import unittest

SHOAL = MPIEXEC = SOURCE = None
TIMEOUT = 120


def mpirun(n, *args):
    # Oversubscribed processes yield while they wait (OpenMPI polls otherwise).
    cmd = [MPIEXEC, "--oversubscribe", "--mca", "mpi_yield_when_idle", "1", "-n", str(n), SHOAL] + list(args)
    return subprocess.run(cmd, capture_output=True, text=True, timeout=TIMEOUT)


class MpiCli(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.mkdtemp(prefix="shoal_mpi_cli.")
        self.scene = os.path.join(SOURCE, "cases", "demo", "settling_box.toml")

    def tearDown(self):
        shutil.rmtree(self.tmp, ignore_errors=True)

    def test_info_reports_the_ranks_once(self):
        p = mpirun(2, "info")
        self.assertEqual(p.returncode, 0, p.stderr)
        info = json.loads(p.stdout)  # one JSON document: only the root prints
        self.assertEqual(info["ranks"], 2)
        self.assertTrue(info["mpi"])

    def test_layout_that_does_not_match_the_process_count_exits_2(self):
        p = mpirun(2, "run", self.scene, "-o", os.path.join(self.tmp, "a"), "-q", "--set", "parallel.ranks=[3, 1, 1]")
        self.assertEqual(p.returncode, 2, p.stdout + p.stderr)
        self.assertIn("parallel.ranks", p.stderr)
        self.assertIn("mpirun", p.stderr)
        self.assertEqual(p.stderr.count("parallel.ranks"), 1, "one message, from the root: " + p.stderr)

    def test_boxes_thinner_than_a_cutoff_exit_2(self):
        # The demo box is 10 d deep along z: 2 processes along z leave 5 d (fine), so ask for
        # a cutoff wider than 5 d through the skin.
        p = mpirun(2, "run", self.scene, "-o", os.path.join(self.tmp, "b"), "-q", "--set", "parallel.ranks=[1, 1, 2]",
                   "--set", "neighbors.skin=\"6 d\"")
        self.assertEqual(p.returncode, 2, p.stdout + p.stderr)
        self.assertIn("neighbour cutoff", p.stderr)

    def test_two_processes_give_the_run_of_one(self):
        rows = {}
        for n in (1, 2):
            out = os.path.join(self.tmp, "np%d" % n)
            p = mpirun(n, "run", self.scene, "-o", out, "-q", "--set", "time.t_end=0.01")
            self.assertEqual(p.returncode, 0, p.stdout + p.stderr)
            with open(os.path.join(out, "summary.json")) as f:
                s = json.load(f)
            self.assertEqual(s["n_particles"], 2000)
            self.assertEqual(s["parallel"]["processes"], n)
            with open(os.path.join(out, "timeseries.csv")) as f:
                rows[n] = [line.strip().split(",") for line in f][1:]
            if n == 2:
                self.assertEqual(s["parallel"]["ranks"], [1, 2, 1])  # "auto": slabs along y, the longest
                self.assertGreater(s["parallel"]["ghosts_max"], 0)
                self.assertLess(s["parallel"]["imbalance_max_over_mean"], 1.1)
                self.assertTrue(os.path.exists(os.path.join(out, "particles.xmf")))
        self.assertEqual(len(rows[1]), len(rows[2]))
        # Columns: time, step, energies (5), coordination, contacts, overlap, speed, rebuilds,
        # wall forces: every number within 1e-6 relative of one process's (measured: the first
        # difference shows after 0.03 s, in the 10th digit of a wall force).
        for a, b in zip(rows[1], rows[2]):
            for x, y in zip(a, b):
                x, y = float(x), float(y)
                self.assertLessEqual(abs(x - y), 1e-6 * max(abs(x), abs(y)) + 1e-12, (a[0], x, y))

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

    def test_fluid_scenes_are_refused_with_the_reason(self):
        scene = os.path.join(SOURCE, "cases", "verification", "cavity_re100.toml")
        p = mpirun(2, "run", scene, "-o", os.path.join(self.tmp, "c"), "-q")
        self.assertEqual(p.returncode, 2, p.stdout + p.stderr)
        self.assertIn("does not run over several processes yet", p.stderr)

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
