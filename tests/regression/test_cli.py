#!/usr/bin/env python3
"""CLI and results-contract regression tests, run through the real shoal binary.

Usage (CTest runs it this way):
    /usr/bin/python3 tests/regression/test_cli.py PATH/TO/shoal SOURCE_DIR [unittest options]

Needs Python >= 3.11 (tomllib) with numpy and h5py (Debian's /usr/bin/python3 has them).
Every scene and every output lives in a temporary directory; the scenes are tiny
(20 grains, a few ms simulated) so the whole file runs in a few seconds on 2 cores.
Extra arguments go to unittest, e.g. `-k malformed` or `-v`.
"""

import csv
import glob
import json
import math
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import tomllib
import unittest
import xml.etree.ElementTree as ET

try:
    import h5py
    import numpy as np
except ImportError as error:  # a pyenv python without the Debian packages
    sys.stderr.write("test_cli.py: needs numpy and h5py (%s); run it with /usr/bin/python3\n" % error)
    sys.exit(2)

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "python"))
from shoal_post.results import Results, read_summary  # noqa: E402

SHOAL = None  # absolute path of the binary, from argv[1]
SOURCE_DIR = None  # repository root, from argv[2]
TIMEOUT_S = 180  # per invocation; a hang is a failure, not a stuck CTest (a 2-thread run
                 # beside other jobs on a 2-core machine can take minutes: 60 s timed out once)

# ----------------------------------------------------------------------------- scenes

# A valid scene: 20 grains of 1 mm settle for 4 ms in a 6 x 12 x 6 mm box
# (E = 10 MPa, so dt ~ 2.4 us and ~1700 steps). Every test derives its scene
# from this text, and computes expected line numbers from the text it writes.
BASE_SCENE = """\
# shoal CLI regression scene
[scene]
name = "cli_tiny"
reference_diameter = 1e-3

[domain]
lo = [0.0, 0.0, 0.0]
hi = ["6 d", "12 d", "6 d"]
gravity = [0.0, -9.81, 0.0]

[particles]
count = 20
diameter = "1 d"
spacing_factor = 1.2
velocity_noise = 0.05
seed = 3

[particles.material]
density = 2500.0
youngs_modulus = 1.0e7

[contact]
model = "hertz_mindlin"
restitution = 0.3
friction = 0.4

[time]
t_end = 0.004
impact_velocity = 0.5

[output]
interval = 0.001
"""

BOX_LO = np.array([0.0, 0.0, 0.0])
BOX_HI = np.array([6e-3, 12e-3, 6e-3])
N_GRAINS = 20
T_END = 0.004

# Every key the resolved scene must hold for BASE_SCENE (defaults filled in).
RESOLVED_KEYS = {
    "scene": ["name", "description", "reference_diameter"],
    "domain": ["lo", "hi", "periodic", "gravity", "walls"],
    "particles": ["generator", "velocity", "velocity_noise", "seed", "diameter", "diameter_std",
                  "diameter_truncation", "region_lo", "region_hi", "spacing_factor", "jitter",
                  "count", "material"],
    "particles.material": ["density", "youngs_modulus", "poisson_ratio"],
    "contact": ["model", "damping", "restitution", "friction", "rolling_friction"],
    "walls": ["youngs_modulus", "poisson_ratio", "restitution", "friction"],
    "time": ["t_end", "dt", "dt_factor", "impact_velocity", "force_dt", "integrator",
             "stop_kinetic_energy", "stop_check_after"],
    "neighbors": ["skin", "sort_interval", "force_list"],
    "output": ["interval", "log_interval", "particles", "progress"],
}

SUMMARY_KEYS = ["shoal_version", "git_commit", "backend", "threads", "n_particles", "steps",
                "simulated_time_s", "wall_time_s", "particle_steps_per_second",
                "bytes_per_particle"]

# timeseries.csv: every column carries a unit suffix, or is one of these dimensionless counts.
UNIT_SUFFIXES = ("_s", "_J", "_N", "_m_per_s")
DIMENSIONLESS_COLUMNS = {"step", "coordination", "contacts", "max_overlap_ratio",
                         "neighbor_rebuilds"}
REQUIRED_COLUMNS = ["time_s", "step", "kinetic_translational_J", "kinetic_rotational_J",
                    "total_energy_J"]


def _lines(text):
    return text.splitlines()


def line_of(text, prefix):
    """1-based number of the single line of `text` that starts with `prefix` (after indentation)."""
    hits = [i + 1 for i, line in enumerate(_lines(text)) if line.strip().startswith(prefix)]
    if len(hits) != 1:
        raise AssertionError("scene text has %d lines starting with %r" % (len(hits), prefix))
    return hits[0]


def replace_line(text, prefix, new_line):
    n = line_of(text, prefix)
    lines = _lines(text)
    lines[n - 1] = new_line
    return "\n".join(lines) + "\n"


def delete_line(text, prefix):
    n = line_of(text, prefix)
    lines = _lines(text)
    del lines[n - 1]
    return "\n".join(lines) + "\n"


def insert_after(text, prefix, new_lines):
    n = line_of(text, prefix)
    lines = _lines(text)
    lines[n:n] = new_lines if isinstance(new_lines, list) else [new_lines]
    return "\n".join(lines) + "\n"


def append(text, block):
    return text.rstrip("\n") + "\n\n" + block.strip("\n") + "\n"


# ----------------------------------------------------------------------------- helpers

def shoal(*args, cwd=None, timeout=TIMEOUT_S):
    """Runs the binary; returns the CompletedProcess (text mode)."""
    env = dict(os.environ)
    env.setdefault("OMP_PROC_BIND", "spread")
    env.setdefault("OMP_PLACES", "threads")
    return subprocess.run([SHOAL] + [str(a) for a in args], cwd=cwd, env=env, capture_output=True,
                          text=True, timeout=timeout)


def describe(proc):
    return "exit %s\n--- stdout ---\n%s\n--- stderr ---\n%s" % (
        proc.returncode, proc.stdout[-3000:], proc.stderr[-3000:])


def split_check_output(stdout):
    """`shoal check` prints the resolved TOML, '# Derived values', a JSON object, '# scene OK: ...'."""
    marker = "\n# Derived values\n"
    if marker not in stdout:
        raise AssertionError("no '# Derived values' section in shoal check output:\n" + stdout)
    toml_text, rest = stdout.split(marker, 1)
    json_lines = [line for line in rest.splitlines() if not line.startswith("# scene OK")]
    return tomllib.loads(toml_text), json.loads("\n".join(json_lines)), rest


def temporary_files(folder):
    """Leftovers of atomic writes (.NAME.tmp.PID) anywhere below folder."""
    found = []
    for root, dirs, files in os.walk(folder):
        for name in dirs + files:
            if name.startswith(".") and ".tmp." in name:
                found.append(os.path.join(root, name))
    return found


def frame_files(folder):
    return sorted(glob.glob(os.path.join(folder, "particles_*.h5")))


def xmf_referenced_files(xmf_path):
    """Names of the HDF5 files the XDMF file references, in order of appearance."""
    names = []
    for item in ET.parse(xmf_path).getroot().iter("DataItem"):
        if item.attrib.get("Format", "").upper() == "HDF":
            name = item.text.strip().split(":", 1)[0]
            if name not in names:
                names.append(name)
    return names


def backends_of(info):
    b = info["backends"]
    return [s.strip() for s in b.split(",")] if isinstance(b, str) else list(b)


class TempDirTest(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.mkdtemp(prefix="shoal_cli_")
        self.addCleanup(shutil.rmtree, self.tmp, ignore_errors=True)

    def write_scene(self, text, name="scene.toml"):
        path = os.path.join(self.tmp, name)
        with open(path, "w", encoding="utf-8") as f:
            f.write(text)
        return path

    def assertNoCrash(self, proc, allowed=(0, 2)):
        self.assertIn(proc.returncode, allowed,
                      "expected exit status in %s (negative = killed by a signal)\n%s"
                      % (allowed, describe(proc)))
        for sign in ("terminate called", "Segmentation fault", "Aborted", "core dumped"):
            self.assertNotIn(sign, proc.stderr, describe(proc))


# ----------------------------------------------------------------------------- help / info

class HelpAndInfoTest(TempDirTest):
    def test_top_level_help(self):
        p = shoal("--help")
        self.assertEqual(p.returncode, 0, describe(p))
        for word in ("run", "check", "info", "--help", "--version"):
            self.assertIn(word, p.stdout, describe(p))

    def test_run_help(self):
        p = shoal("run", "--help")
        self.assertEqual(p.returncode, 0, describe(p))
        for word in ("scene", "--out", "--set", "--threads", "--quiet"):
            self.assertIn(word, p.stdout, describe(p))

    def test_check_help(self):
        p = shoal("check", "--help")
        self.assertEqual(p.returncode, 0, describe(p))
        for word in ("scene", "--set"):
            self.assertIn(word, p.stdout, describe(p))

    def test_info_help(self):
        p = shoal("info", "--help")
        self.assertEqual(p.returncode, 0, describe(p))
        self.assertIn("--threads", p.stdout, describe(p))

    def test_version(self):
        p = shoal("--version")
        self.assertEqual(p.returncode, 0, describe(p))
        info = json.loads(shoal("info").stdout)
        self.assertIn(info["shoal_version"], p.stdout)

    def test_usage_errors_exit_2(self):
        for args in ([], ["frobnicate"], ["run"], ["check"],
                     ["check", os.path.join(self.tmp, "no_such_scene.toml")],
                     ["run", os.path.join(self.tmp, "no_such_scene.toml")],
                     ["check", self.tmp], ["info", "--threads", "two"]):
            with self.subTest(args=args):
                p = shoal(*args)
                self.assertEqual(p.returncode, 2, describe(p))

    def test_info_json(self):
        p = shoal("info")
        self.assertEqual(p.returncode, 0, describe(p))
        info = json.loads(p.stdout)
        for key in ("shoal_version", "git_commit", "kokkos_version", "backends", "default_backend",
                    "threads", "device"):
            self.assertIn(key, info)
        self.assertEqual(info["default_backend"], "OpenMP")
        backends = backends_of(info)
        self.assertIn("OpenMP", backends)
        self.assertIn("Serial", backends)
        self.assertGreaterEqual(info["threads"], 1)

    def test_info_threads(self):
        for n in (1, 2):
            with self.subTest(threads=n):
                p = shoal("info", "--threads", n)
                self.assertEqual(p.returncode, 0, describe(p))
                self.assertEqual(json.loads(p.stdout)["threads"], n)


# ----------------------------------------------------------------------------- malformed scenes

def _dt_scene():
    text = replace_line(BASE_SCENE, "youngs_modulus", "youngs_modulus = 7.0e10")
    return insert_after(text, "t_end", "dt = 1e-3")


def _metres_scene_without_reference():
    text = delete_line(BASE_SCENE, "reference_diameter")
    return replace_line(text, "hi =", "hi = [0.006, 0.012, 0.006]")


# (name, scene text, key path or None for a syntax error, prefix of the offending line,
#  substrings the message must also hold)
def _malformed_cases():
    b = BASE_SCENE
    cases = [
        ("unknown_key", insert_after(b, "t_end", "t_ned = 1"), "time.t_ned", "t_ned", ["unknown key"]),
        ("unknown_section", append(b, "[fluids]\nviscosity = 1e-3"), "fluids", "[fluids]", ["unknown"]),
        ("unknown_subsection", append(b, "[particles.colour]\nred = 1"), "particles.colour",
         "[particles.colour]", ["unknown"]),
        ("wrong_type_string_for_number", replace_line(b, "friction", 'friction = "high"'),
         "contact.friction", "friction", ["number", "high"]),
        ("wrong_type_float_for_integer", replace_line(b, "count", "count = 20.5"),
         "particles.count", "count", ["integer"]),
        ("wrong_type_number_for_string", replace_line(b, "model", "model = 3"), "contact.model",
         "model", ["string"]),
        ("missing_youngs_modulus", delete_line(b, "youngs_modulus"),
         "particles.material.youngs_modulus", "[particles.material]", ["missing"]),
        ("missing_t_end", delete_line(b, "t_end"), "time.t_end", "[time]", ["missing"]),
        ("negative_diameter", replace_line(b, "diameter", "diameter = -0.001"),
         "particles.diameter", "diameter", ["-0.001"]),
        ("negative_diameter_in_d", replace_line(b, "diameter", 'diameter = "-1 d"'),
         "particles.diameter", "diameter", []),
        ("restitution_zero", replace_line(b, "restitution", "restitution = 0"),
         "contact.restitution", "restitution", ["(0, 1]"]),
        ("restitution_above_one", replace_line(b, "restitution", "restitution = 1.5"),
         "contact.restitution", "restitution", ["1.5"]),
        ("negative_friction", replace_line(b, "friction", "friction = -0.1"), "contact.friction",
         "friction", [">= 0"]),
        ("aid_friction_without_aids_until", insert_after(b, "friction", "aid_friction = 2.0"),
         "contact.aid_friction", "aid_friction", ["aids_until"]),
        ("negative_aids_until", insert_after(b, "friction", "aids_until = -0.1"),
         "contact.aids_until", "aids_until", [">= 0"]),
        ("box_without_volume", replace_line(b, "hi =", 'hi = ["6 d", "12 d", 0.0]'), "domain.hi",
         "hi =", ["volume"]),
        ("dt_above_stability_limit", _dt_scene(), "time.dt", "dt =", ["stability", "force_dt"]),
        ("length_in_d_without_reference_diameter",
         replace_line(_metres_scene_without_reference(), "diameter", 'diameter = "5 d"'),
         "particles.diameter", "diameter", ["reference_diameter"]),
        ("vector_length_in_d_without_reference_diameter",
         replace_line(delete_line(b, "reference_diameter"), "hi =", 'hi = ["5 d", 0.012, 0.006]'),
         "domain.hi", "hi =", ["reference_diameter"]),
        ("bad_length_unit", replace_line(b, "diameter", 'diameter = "1 mm"'), "particles.diameter",
         "diameter", ["d"]),
        ("invalid_enum", replace_line(b, "model", 'model = "foo"'), "contact.model", "model",
         ["foo", "hertz_mindlin"]),
        ("count_too_large_for_region", replace_line(b, "count", "count = 100000"),
         "particles.count", "count", ["100000"]),
        ("region_outside_domain",
         insert_after(b, "spacing_factor", 'region_hi = ["6 d", "12 d", "7 d"]'),
         "particles.region_hi", "region_hi", ["inside"]),
        ("wall_without_name", append(b, "[[wall]]\naxis = \"y\"\nposition = 0.005"), "wall[0].name",
         "[[wall]]", ["missing"]),
        ("duplicate_wall_name",
         append(b, '[[wall]]\nname = "y_lo"\naxis = "y"\nposition = 0.005'), "wall[0].name",
         'name = "y_lo"', ["already exists"]),
        ("typo_replacing_required_key", replace_line(b, "t_end", "t_ned = 0.004"), "time.t_ned",
         "t_ned", []),
        ("bad_rolling_model", insert_after(b, "friction = 0.4", 'rolling_model = "viscous"'),
         "contact.rolling_model", "rolling_model", ["viscous", "spring"]),
        ("spin_limit_with_rolling_spring",
         insert_after(b, "friction = 0.4", 'rolling_model = "spring"\nrolling_spin_limit = 0.25'),
         "contact.rolling_spin_limit", "rolling_spin_limit", ["constant"]),
        ("even_median_bins",
         append(b, '[runout]\nflow_axis = "x"\nup_axis = "y"\ncolumn_length = "3 d"\ncolumn_height = "3 d"\n'
                   'median_bins = 4'),
         "runout.median_bins", "median_bins", ["odd"]),
        # TOML syntax errors: the message names the line, there is no key.
        ("toml_syntax_error", replace_line(b, "count", "count = = 20"), None, "count", ["TOML"]),
        ("toml_unterminated_string", replace_line(b, "name", 'name = "cli_tiny'), None, "name",
         ["TOML"]),
    ]
    return cases


class MalformedSceneTest(TempDirTest):
    """Every malformed scene: exit 2, 'FILE:LINE: key 'a.b'' on stderr, for check and for run."""

    def expect_rejected(self, text, key, line_prefix, extra):
        path = self.write_scene(text)
        line = line_of(text, line_prefix)
        where = "%s:%d: key '%s'" % (path, line, key) if key else "%s:%d: " % (path, line)
        out = os.path.join(self.tmp, "out")
        for args in (["check", path], ["run", path, "--out", out, "--threads", "1", "-q"]):
            with self.subTest(command=args[0]):
                p = shoal(*args)
                self.assertNoCrash(p)
                self.assertEqual(p.returncode, 2, "%s: expected exit 2\n%s" % (args[0], describe(p)))
                self.assertIn(where, p.stderr, "%s: message must name %r\n%s" % (args[0], where, describe(p)))
                self.assertTrue(p.stderr.startswith("shoal::scene: "), describe(p))
                for word in extra:
                    self.assertIn(word, p.stderr, describe(p))
                self.assertFalse(os.path.exists(os.path.join(out, "summary.json")),
                                 "a rejected scene must not produce results")

    def test_force_dt_accepts_large_dt(self):
        text = insert_after(_dt_scene(), "dt =", "force_dt = true")
        p = shoal("check", self.write_scene(text))
        self.assertEqual(p.returncode, 0, describe(p))
        resolved, derived, _ = split_check_output(p.stdout)
        self.assertEqual(resolved["time"]["dt"], 1e-3)
        self.assertTrue(resolved["time"]["force_dt"])
        self.assertEqual(derived["dt_s"], 1e-3)
        self.assertGreater(derived["dt_s"], derived["stability_limit_dt_s"])

    def test_empty_and_binary_files(self):
        for name, data in (("empty.toml", b""), ("binary.toml", bytes(range(256)) * 3),
                           ("not_toml.toml", b"<xml>this is not toml</xml>\n")):
            with self.subTest(file=name):
                path = os.path.join(self.tmp, name)
                with open(path, "wb") as f:
                    f.write(data)
                p = shoal("check", path)
                self.assertNoCrash(p)
                self.assertEqual(p.returncode, 2, describe(p))
                self.assertIn(path, p.stderr, describe(p))


def _add_malformed_tests():
    for name, text, key, line_prefix, extra in _malformed_cases():
        def test(self, text=text, key=key, line_prefix=line_prefix, extra=extra):
            self.expect_rejected(text, key, line_prefix, extra)
        test.__name__ = "test_" + name
        test.__doc__ = None
        setattr(MalformedSceneTest, test.__name__, test)


_add_malformed_tests()


# ----------------------------------------------------------------------------- --set overrides

class OverrideTest(TempDirTest):
    def test_invalid_override_names_the_set(self):
        path = self.write_scene(BASE_SCENE)
        out = os.path.join(self.tmp, "out")
        for args in (["check", path], ["run", path, "--out", out, "--threads", "1", "-q"]):
            p = shoal(*(args + ["--set", "contact.friction=-1"]))
            self.assertNoCrash(p)
            self.assertEqual(p.returncode, 2, describe(p))
            self.assertIn("%s (--set contact.friction): key 'contact.friction'" % path, p.stderr,
                          describe(p))
        self.assertFalse(os.path.exists(os.path.join(out, "summary.json")))

    def test_override_changes_resolved_scene(self):
        path = self.write_scene(BASE_SCENE)
        p = shoal("check", path, "--set", "time.t_end=0.002", "--set", "contact.damping=tsuji")
        self.assertEqual(p.returncode, 0, describe(p))
        resolved, derived, _ = split_check_output(p.stdout)
        self.assertEqual(resolved["time"]["t_end"], 0.002)
        self.assertEqual(resolved["contact"]["damping"], "tsuji")
        self.assertEqual(derived["steps_estimate"], math.ceil(0.002 / derived["dt_s"]))

    def test_physics_lists_preparation_aids(self):
        # Rolling resistance that only the preparation aids use is reported as such, not as off.
        path = self.write_scene(BASE_SCENE)
        aids = ("--set", "contact.aids_until=0.001", "--set", "contact.aid_friction=1.0")
        for rolling, expected in (("0", False), ("0.5", "constant (preparation aids only)")):
            with self.subTest(aid_rolling_friction=rolling):
                p = shoal("check", path, *aids, "--set", "contact.aid_rolling_friction=" + rolling)
                self.assertEqual(p.returncode, 0, describe(p))
                physics = split_check_output(p.stdout)[1]["physics"]
                self.assertEqual(physics["rolling_resistance"], expected)
                self.assertEqual(physics["preparation_aids"]["until_s"], 0.001)

    def test_override_in_run_without_out(self):
        # Without --out the results go to results/<scene name> below the working directory.
        path = self.write_scene(BASE_SCENE)
        p = shoal("run", path, "--set", "time.t_end=0.002", "--set", "output.particles=false",
                  "--threads", "1", "-q", cwd=self.tmp)
        self.assertEqual(p.returncode, 0, describe(p))
        out = os.path.join(self.tmp, "results", "cli_tiny")
        with open(os.path.join(out, "scene.resolved.toml"), "rb") as f:
            self.assertEqual(tomllib.load(f)["time"]["t_end"], 0.002)
        summary = read_summary(out)
        self.assertGreaterEqual(summary["simulated_time_s"], 0.002 * (1 - 1e-9))
        self.assertLess(summary["simulated_time_s"], 0.002 + summary["dt_s"] * 1.001)
        self.assertEqual(frame_files(out), [])  # output.particles = false

    def test_malformed_overrides_exit_2(self):
        path = self.write_scene(BASE_SCENE)
        for assignment in ("contact.friction", "=1", "time.=1", "time[x].dt=1",
                           "wall[99999999999999999999999].name=a", "particles.material=3",
                           "domain.hi=[1, 2]", "particles.count=1e9"):
            with self.subTest(set=assignment):
                p = shoal("check", path, "--set", assignment)
                self.assertNoCrash(p)
                self.assertEqual(p.returncode, 2, describe(p))
                self.assertTrue(p.stderr.startswith("shoal::scene: "), describe(p))

    def test_unknown_key_from_override_names_the_set(self):
        path = self.write_scene(BASE_SCENE)
        for assignment, key in (("time.t_ned=1", "time.t_ned"), ("nosuch.key=1", "nosuch.key")):
            with self.subTest(set=assignment):
                p = shoal("check", path, "--set", assignment)
                self.assertNoCrash(p)
                self.assertEqual(p.returncode, 2, describe(p))
                self.assertIn("%s (--set %s)" % (path, key), p.stderr, describe(p))
                self.assertIn("unknown key", p.stderr, describe(p))


# ----------------------------------------------------------------------------- shoal check

class CheckTest(TempDirTest):
    def test_check_valid_scene(self):
        path = self.write_scene(BASE_SCENE)
        before = sorted(os.listdir(self.tmp))
        p = shoal("check", path, cwd=self.tmp)
        self.assertEqual(p.returncode, 0, describe(p))
        self.assertEqual(sorted(os.listdir(self.tmp)), before, "shoal check must write no files")
        self.assertIn("# scene OK: " + path, p.stdout)
        resolved, derived, _ = split_check_output(p.stdout)
        # Defaults filled in although the file does not hold them.
        self.assertNotIn("damping", BASE_SCENE)
        self.assertEqual(resolved["contact"]["damping"], "exact")
        self.assertEqual(resolved["contact"]["rolling_friction"], 0.0)
        self.assertEqual(resolved["time"]["integrator"], "velocity_verlet")
        self.assertEqual(resolved["particles"]["material"]["poisson_ratio"], 0.23)
        self.assertEqual(resolved["walls"]["friction"], 0.4)  # wall default = grain friction
        for section, keys in RESOLVED_KEYS.items():
            table = resolved
            for part in section.split("."):
                table = table[part]
            for key in keys:
                self.assertIn(key, table, "resolved scene lacks %s.%s" % (section, key))
        # Derived values.
        for key in ("dt_s", "contact_time_s", "n_particles", "memory_estimate_bytes",
                    "stability_limit_dt_s", "steps_estimate"):
            self.assertIn(key, derived)
        self.assertEqual(derived["n_particles"], N_GRAINS)
        self.assertGreater(derived["contact_time_s"], 0)
        self.assertGreater(derived["dt_s"], 0)
        self.assertLessEqual(derived["dt_s"], derived["stability_limit_dt_s"])
        self.assertAlmostEqual(derived["dt_s"], derived["contact_time_s"] / 50, delta=1e-12)
        self.assertEqual(resolved["time"]["dt"], derived["dt_s"])
        self.assertGreater(derived["memory_estimate_bytes"], 0)

    def test_check_demo_scene(self):
        demo = os.path.join(SOURCE_DIR, "cases", "demo", "settling_box.toml")
        p = shoal("check", demo)
        self.assertEqual(p.returncode, 0, describe(p))
        _, derived, _ = split_check_output(p.stdout)
        self.assertEqual(derived["n_particles"], 2000)


# ----------------------------------------------------------------------------- shoal run

class RunTest(unittest.TestCase):
    """One tiny run shared by the tests of the results contract."""

    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.mkdtemp(prefix="shoal_cli_run_")
        cls.scene = os.path.join(cls.tmp, "tiny.toml")
        with open(cls.scene, "w") as f:
            f.write(BASE_SCENE)
        cls.out = os.path.join(cls.tmp, "results", "tiny")  # nested and not yet there
        cls.proc = shoal("run", cls.scene, "--out", cls.out, "--threads", 2, "-q")
        cls.summary = None
        if cls.proc.returncode == 0:
            cls.summary = Results(cls.out).summary

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.tmp, ignore_errors=True)

    def setUp(self):
        self.assertEqual(self.proc.returncode, 0, describe(self.proc))
        self.assertIsNotNone(self.summary, "no summary.json in " + self.out)

    def test_stdout_reports_results(self):
        self.assertIn("%d grains" % N_GRAINS, self.proc.stdout)
        self.assertIn(self.out, self.proc.stdout)

    def test_resolved_scene(self):
        with open(os.path.join(self.out, "scene.resolved.toml"), "rb") as f:
            resolved = tomllib.load(f)
        for section, keys in RESOLVED_KEYS.items():
            table = resolved
            for part in section.split("."):
                table = table[part]
            for key in keys:
                self.assertIn(key, table, "scene.resolved.toml lacks %s.%s" % (section, key))
        self.assertEqual(resolved["contact"]["damping"], "exact")
        self.assertEqual(resolved["time"]["dt"], self.summary["dt_s"])
        self.assertEqual(resolved["particles"]["count"], N_GRAINS)

    def test_resolved_scene_round_trip(self):
        resolved_path = os.path.join(self.out, "scene.resolved.toml")
        p = shoal("check", resolved_path)
        self.assertEqual(p.returncode, 0, describe(p))
        again, derived, _ = split_check_output(p.stdout)
        with open(resolved_path, "rb") as f:
            self.assertEqual(again, tomllib.load(f), "resolving the resolved scene changed it")
        self.assertEqual(derived["dt_s"], self.summary["dt_s"])
        self.assertEqual(derived["n_particles"], self.summary["n_particles"])

    def test_summary(self):
        s = self.summary
        for key in SUMMARY_KEYS:
            self.assertIn(key, s)
        self.assertIsInstance(s["shoal_version"], str)
        self.assertTrue(s["shoal_version"])
        self.assertIsInstance(s["git_commit"], str)
        self.assertTrue(s["git_commit"])
        self.assertEqual(s["backend"], "OpenMP")
        self.assertEqual(s["threads"], 2)
        self.assertEqual(s["n_particles"], N_GRAINS)
        self.assertEqual(s["steps"], math.ceil(T_END / s["dt_s"] - 1e-9))
        self.assertGreaterEqual(s["simulated_time_s"], T_END * (1 - 1e-9))
        self.assertLess(s["simulated_time_s"], T_END + 1.001 * s["dt_s"])
        self.assertAlmostEqual(s["simulated_time_s"], s["steps"] * s["dt_s"],
                               delta=1e-9 * s["simulated_time_s"])
        for key in ("wall_time_s", "particle_steps_per_second", "bytes_per_particle"):
            self.assertTrue(math.isfinite(s[key]) and s[key] > 0, "%s = %r" % (key, s[key]))
        self.assertEqual(s.get("stopped_by"), "t_end")

    def test_timeseries(self):
        with open(os.path.join(self.out, "timeseries.csv"), newline="") as f:
            rows = list(csv.reader(f))
        header, data = rows[0], rows[1:]
        self.assertEqual(len(set(header)), len(header), "duplicate column names")
        for column in REQUIRED_COLUMNS:
            self.assertIn(column, header)
        for column in header:
            self.assertTrue(re.fullmatch(r"[a-z][A-Za-z0-9_]*", column), "column %r" % column)
            self.assertTrue(column.endswith(UNIT_SUFFIXES) or column in DIMENSIONLESS_COLUMNS,
                            "column %r has no unit suffix %s" % (column, UNIT_SUFFIXES))
        walls = sorted(self.summary["final"]["wall_force_N"])
        self.assertEqual(len(walls), 6)  # the closed domain box
        for w in walls:
            for c in "xyz":
                self.assertIn("wall_%s_f%s_N" % (w, c), header)
        self.assertGreaterEqual(len(data), 2)
        values = np.array([[float(x) for x in row] for row in data])
        self.assertEqual(values.shape[1], len(header), "rows and header differ in length")
        self.assertTrue(np.all(np.isfinite(values)))
        t = values[:, header.index("time_s")]
        step = values[:, header.index("step")]
        self.assertEqual(t[0], 0.0)
        self.assertTrue(np.all(np.diff(t) > 0), "time_s must increase")
        self.assertEqual(int(step[-1]), self.summary["steps"])
        self.assertAlmostEqual(t[-1], self.summary["simulated_time_s"],
                               delta=1e-8 * self.summary["simulated_time_s"])
        for column in ("kinetic_translational_J", "kinetic_rotational_J"):
            self.assertTrue(np.all(values[:, header.index(column)] >= 0), column)
        # Dissipative contacts: the total energy must not grow.
        e = values[:, header.index("total_energy_J")]
        self.assertLessEqual(e.max(), e[0] * (1 + 1e-3) + 1e-15)

    def test_frames_and_xdmf(self):
        frames = frame_files(self.out)
        names = [os.path.basename(f) for f in frames]
        self.assertGreaterEqual(len(frames), 2)
        self.assertEqual(names, ["particles_%06d.h5" % i for i in range(len(frames))])
        self.assertEqual(self.summary.get("frames"), len(frames))
        xmf = os.path.join(self.out, "particles.xmf")
        self.assertTrue(os.path.isfile(xmf))
        self.assertEqual(xmf_referenced_files(xmf), names)
        p = subprocess.run([sys.executable, os.path.join(SOURCE_DIR, "python", "shoal-post"), "check-xdmf", xmf],
                           capture_output=True, text=True, timeout=TIMEOUT_S)
        self.assertEqual(p.returncode, 0, describe(p))
        times = []
        for f in frames:
            with h5py.File(f, "r") as h:
                times.append(float(h.attrs["time"]))
        self.assertEqual(times[0], 0.0)
        self.assertTrue(all(b > a for a, b in zip(times, times[1:])), times)

    def test_last_frame(self):
        frames = frame_files(self.out)
        with h5py.File(frames[0], "r") as h:
            first_id = h["id"][()]
            first_radius = h["radius"][()]
        with h5py.File(frames[-1], "r") as h:
            self.assertAlmostEqual(float(h.attrs["time"]), self.summary["simulated_time_s"],
                                   delta=1e-12)
            self.assertEqual(int(h.attrs["step"]), self.summary["steps"])
            pos = h["position"][()]
            vel = h["velocity"][()]
            ids = h["id"][()]
            radius = h["radius"][()]
            speed = h["speed"][()]
            n = self.summary["n_particles"]
            self.assertEqual(pos.shape, (n, 3))
            self.assertEqual(vel.shape, (n, 3))
            self.assertEqual(h["angular_velocity"].shape, (n, 3))
            self.assertEqual(radius.shape, (n,))
            self.assertEqual(ids.shape, (n,))
        self.assertEqual(n, N_GRAINS)  # mass conserved: no grain lost or created
        self.assertEqual(len(np.unique(ids)), n, "ids must be unique")
        self.assertEqual(sorted(ids.tolist()), sorted(first_id.tolist()))
        # The same grain keeps its radius (ids may be reordered by the cell sort).
        r0 = dict(zip(first_id.tolist(), first_radius.tolist()))
        for i, r in zip(ids.tolist(), radius.tolist()):
            self.assertEqual(r, r0[i])
        self.assertTrue(np.all(np.isfinite(pos)))
        inside = np.all((pos >= BOX_LO) & (pos <= BOX_HI), axis=1)
        self.assertTrue(inside.all(), "grains outside the domain box: %s" % pos[~inside])
        # Walls keep the grains in: no centre closer to a wall than half a radius.
        gap = np.minimum(pos - BOX_LO, BOX_HI - pos).min(axis=1)
        self.assertTrue(np.all(gap > 0.5 * radius), gap / radius)
        np.testing.assert_allclose(speed, np.linalg.norm(vel, axis=1), rtol=1e-12, atol=1e-300)

    def test_no_temporary_files(self):
        self.assertEqual(temporary_files(self.out), [])

    def test_plot_timeseries_tool(self):
        copy = os.path.join(self.tmp, "plotted")
        shutil.copytree(self.out, copy)
        p = subprocess.run([sys.executable, os.path.join(SOURCE_DIR, "python", "shoal-post"), "plot-timeseries", copy],
                           capture_output=True, text=True, timeout=TIMEOUT_S)
        self.assertEqual(p.returncode, 0, describe(p))
        for name in ("energy.png", "walls.png", "snapshot.png"):
            path = os.path.join(copy, name)
            self.assertIn(path, p.stdout.splitlines())
            with open(path, "rb") as f:
                self.assertEqual(f.read(8), b"\x89PNG\r\n\x1a\n", name)

    def test_only_expected_files(self):
        expected = {"scene.resolved.toml", "summary.json", "timeseries.csv", "particles.xmf", "checkpoint.bin"}
        for name in os.listdir(self.out):
            self.assertTrue(name in expected or re.fullmatch(r"particles_\d{6}\.h5", name),
                            "unexpected file %s in the output folder" % name)


RESTART_SCENE = """\
[scene]
name = "restart"
reference_diameter = 1e-3
[domain]
lo = [0.0, 0.0, 0.0]
hi = ["6.0000000006 d", "30 d", "6.0000000006 d"]
periodic = [true, false, true]
[particles]
count = 300
diameter = "1 d"
spacing_factor = 1.3
jitter = 0.0
[particles.material]
density = 2500
youngs_modulus = 1e7
[contact]
restitution = 0.2
friction = 0.5
[fluid]
cells = [2, 10, 2]
[coupling]
[[probe]]
name = "base"
position = ["3 d", "2 d", "3 d"]
[time]
t_end = 0.1
dt = 5e-6
[output]
interval = 0.02
log_interval = 0.01
progress = "never"
"""


class RunEdgeCasesTest(TempDirTest):
    def test_restart_continues_the_run_to_round_off(self):
        # 300 grains raining onto a floor through water (contacts, wall springs, fluid, a probe):
        # 0.1 s straight, against 0.04 s, then `--restart` from its checkpoint to 0.1 s. Same
        # backend and threads: the checkpoint keeps rows, lists and slabs, so the final states
        # agree bit for bit; frames, timeseries.csv and probes.csv continue where the first part
        # stopped.
        text = RESTART_SCENE
        path = self.write_scene(text)
        straight, part = os.path.join(self.tmp, "straight"), os.path.join(self.tmp, "part")
        p = shoal("run", path, "--out", straight, "-q", "--threads", "2")
        self.assertEqual(p.returncode, 0, describe(p))
        p = shoal("run", path, "--out", part, "-q", "--threads", "2", "--set", "time.t_end=0.04")
        self.assertEqual(p.returncode, 0, describe(p))
        self.assertTrue(os.path.exists(os.path.join(part, "checkpoint.bin")))
        with open(os.path.join(part, "timeseries.csv")) as f:
            rows_before = len(f.readlines())
        steps_before = read_summary(part)["steps"]
        # As if the first part had logged on past its checkpoint (a kill without the exit
        # checkpoint restarts from an older one): the restart must drop those rows, not repeat
        # that stretch of time.
        for table in ("timeseries.csv", "probes.csv"):
            with open(os.path.join(part, table)) as f:
                last = f.readlines()[-1]
            with open(os.path.join(part, table), "a") as f:
                f.write("0.07" + last[last.index(","):])
                f.write("0.08,1")  # a torn line
        p = shoal("run", path, "--restart", os.path.join(part, "checkpoint.bin"), "--threads", "2")
        self.assertEqual(p.returncode, 0, describe(p))
        summary = read_summary(part)
        self.assertEqual(summary["restarted_from"], os.path.join(part, "checkpoint.bin"))
        # The throughput counts only the steps this process made.
        self.assertEqual(summary["steps_this_run"], summary["steps"] - steps_before)
        self.assertAlmostEqual(summary["particle_steps_per_second"],
                               summary["n_particles"] * summary["steps_this_run"] / summary["stepping_time_s"],
                               delta=1e-9 * summary["particle_steps_per_second"])
        self.assertAlmostEqual(summary["simulated_time_s"], 0.1, places=9)
        with open(os.path.join(part, "timeseries.csv")) as f:
            self.assertGreater(len(f.readlines()), rows_before)
        for table in ("timeseries.csv", "probes.csv"):
            times = {}
            for run_dir in (straight, part):
                with open(os.path.join(run_dir, table)) as f:
                    times[run_dir] = [float(line.split(",")[0]) for line in f.readlines()[1:]]
            self.assertEqual(len(times[part]), len(times[straight]), table)
            self.assertEqual(times[part], times[straight], table)
            self.assertIn("rows of %s after t = " % table, p.stderr, describe(p))
        self.assertEqual([os.path.basename(f) for f in frame_files(part)],
                         [os.path.basename(f) for f in frame_files(straight)])
        self.assertEqual(xmf_referenced_files(os.path.join(part, "particles.xmf")),
                         xmf_referenced_files(os.path.join(straight, "particles.xmf")))
        with h5py.File(frame_files(straight)[-1], "r") as a, h5py.File(frame_files(part)[-1], "r") as b:
            ia, ib = np.argsort(a["id"][:]), np.argsort(b["id"][:])
            d = a["position"][:][ia] - b["position"][:][ib]
            period = 6.0000000006e-3
            for axis in (0, 2):  # a grain may sit on either side of a periodic face
                d[:, axis] -= period * np.round(d[:, axis] / period)
            dv = np.abs(a["velocity"][:][ia] - b["velocity"][:][ib]).max()
            exact_x = np.array_equal(a["position"][:][ia], b["position"][:][ib])
        self.assertEqual(np.abs(d).max(), 0.0, "positions differ")
        self.assertTrue(exact_x, "positions differ in a bit (or a grain crossed a periodic face differently)")
        self.assertEqual(dv, 0.0, "velocities differ")
        whole = read_summary(straight)
        self.assertEqual(whole["fluid_steps"], summary["fluid_steps"])
        self.assertGreater(whole["final"]["contacts"], 100)

    def test_blown_up_run_stops_with_the_step_and_quantity(self):
        # Explicit drag at 14 particle relaxation times diverges (docs/validation.md, stability
        # map): the run must stop at the first non-finite log row, name the quantity and the
        # step, exit 3, keep the last good frame and write summary.json.
        scene = os.path.join(SOURCE_DIR, "cases", "verification", "settling_grain.toml")
        out = os.path.join(self.tmp, "blown")
        p = shoal("run", scene, "--out", out, "-q", "--threads", "1",
                  "--set", "fluid.viscosity=0.2", "--set", "coupling.drag_update=\"explicit\"",
                  "--set", "coupling.max_subcycles=1", "--set", "time.dt=1e-2", "--set", "time.force_dt=true",
                  "--set", "time.t_end=20", "--set", "output.log_interval=0.01", "--set", "output.interval=0.5")
        self.assertEqual(p.returncode, 3, describe(p))
        self.assertIn("non-finite at step", p.stderr, describe(p))
        self.assertIn("last good frame", p.stderr, describe(p))
        summary = read_summary(out)
        self.assertEqual(summary["stopped_by"], "non_finite")
        self.assertIn("kinetic energy", summary["error"])
        self.assertLess(summary["simulated_time_s"], 20.0)
        last = os.path.join(out, summary["last_good_frame"])
        with h5py.File(last, "r") as h:
            self.assertTrue(np.all(np.isfinite(h["velocity"][:])), "the kept frame must be good")

    def test_interrupted_run_writes_consistent_results(self):
        # SIGINT ends the run early but the results contract must still hold.
        text = replace_line(BASE_SCENE, "t_end", "t_end = 20.0")
        text = replace_line(text, "interval", "interval = 0.002")
        path = self.write_scene(text)
        out = os.path.join(self.tmp, "out")
        proc = subprocess.Popen([SHOAL, "run", path, "--out", out, "--threads", "1", "-q"],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        try:
            csv_path = os.path.join(out, "timeseries.csv")
            deadline = time.monotonic() + 30
            while time.monotonic() < deadline and proc.poll() is None:
                if os.path.exists(csv_path) and len(frame_files(out)) >= 3:
                    break
                time.sleep(0.05)
            self.assertIsNone(proc.poll(), "the run ended before it could be interrupted")
            proc.send_signal(signal.SIGINT)
            stdout, stderr = proc.communicate(timeout=TIMEOUT_S)
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.communicate()
        done = subprocess.CompletedProcess(proc.args, proc.returncode, stdout, stderr)
        self.assertEqual(proc.returncode, 0, describe(done))
        summary = read_summary(out)
        self.assertEqual(summary["stopped_by"], "interrupted")
        self.assertLess(summary["simulated_time_s"], 20.0)
        self.assertEqual(temporary_files(out), [])
        xmf = os.path.join(out, "particles.xmf")
        p = subprocess.run([sys.executable, os.path.join(SOURCE_DIR, "python", "shoal-post"), "check-xdmf", xmf],
                           capture_output=True, text=True, timeout=TIMEOUT_S)
        self.assertEqual(p.returncode, 0, describe(p))
        with h5py.File(frame_files(out)[-1], "r") as h:
            self.assertAlmostEqual(float(h.attrs["time"]), summary["simulated_time_s"], delta=1e-12)

    def test_rerun_into_same_folder_leaves_no_stale_frames(self):
        # A second, shorter run into the same --out must not leave frames of the first run
        # behind: every particles_*.h5 in the folder belongs to the run described by summary.json.
        path = self.write_scene(BASE_SCENE)
        out = os.path.join(self.tmp, "out")
        p = shoal("run", path, "--out", out, "--threads", "1", "-q")
        self.assertEqual(p.returncode, 0, describe(p))
        p = shoal("run", path, "--out", out, "--threads", "1", "-q", "--set", "output.interval=0")
        self.assertEqual(p.returncode, 0, describe(p))
        summary = read_summary(out)
        referenced = set(xmf_referenced_files(os.path.join(out, "particles.xmf")))
        present = {os.path.basename(f) for f in frame_files(out)}
        self.assertEqual(present, referenced,
                         "frames not referenced by particles.xmf: %s" % sorted(present - referenced))
        self.assertEqual(len(present), summary["frames"])

    def test_zero_grains(self):
        path = self.write_scene(replace_line(BASE_SCENE, "count", "count = 0"))
        out = os.path.join(self.tmp, "out")
        # particles.count is documented as an integer >= 0 (user-guide.md): an empty scene (a
        # fluid-only one, or a box to fill later) is a valid run, so it must run to t_end, exit 0.
        p = shoal("run", path, "--out", out, "--threads", "1", "-q", "--set", "time.t_end=0.001")
        self.assertNoCrash(p, allowed=(0,))
        summary = read_summary(out)
        self.assertEqual(summary["n_particles"], 0)
        self.assertEqual(summary["stopped_by"], "t_end")
        self.assertAlmostEqual(summary["simulated_time_s"], 0.001, delta=summary["dt_s"])
        # Diagnostics of an empty system are zeros, not NaN (null in JSON) or -DBL_MAX.
        for key, value in summary["final"].items():
            if isinstance(value, (int, float)):
                self.assertTrue(math.isfinite(value), "final.%s = %r" % (key, value))
                if not key.startswith(("potential", "total", "max_overlap")):
                    self.assertGreaterEqual(value, 0, "final.%s" % key)
            elif key != "wall_force_N":
                self.fail("final.%s = %r (not a number)" % (key, value))
        with open(os.path.join(out, "timeseries.csv"), newline="") as f:
            rows = list(csv.reader(f))
        for row in rows[1:]:
            for column, text in zip(rows[0], row):
                self.assertTrue(math.isfinite(float(text)), "%s = %s" % (column, text))


# ----------------------------------------------------------------------------- main

PREPARATION_SCENE = """
[scene]
name = "tiny_prepare"
reference_diameter = 0.004

[domain]
lo = [0.0, 0.0, 0.0]
hi = ["6 d", "30 d", "4 d"]

[particles]
count = 240
diameter = "1 d"
diameter_std = 0.1
region_lo = [0.0, "0.5 d", 0.0]
velocity = [0.0, -0.3, 0.0]
seed = 3

[particles.material]
youngs_modulus = 1.0e6

[time]
t_end = 2.0
impact_velocity = 1.0

[preparation]
trim_height = "8 d"
rest_kinetic_energy = 1e-8
rest_check_after = 0.08
packing_region_lo = [0.0, 0.0, 0.0]
packing_region_hi = ["6 d", "8 d", "4 d"]
bulk_margin = "1 d"

[output]
interval = 0.0
log_interval = 0.005
"""


class PreparationTest(TempDirTest):
    """The column preparation protocol end to end: settle, trim, settle, stop."""

    def test_settle_trim_settle(self):
        scene = self.write_scene(PREPARATION_SCENE)
        out = os.path.join(self.tmp, "prep")
        p = shoal("run", scene, "--out", out, "--threads", "2", "-q", timeout=240)
        self.assertEqual(p.returncode, 0, describe(p))
        s = read_summary(out)
        self.assertEqual(s["stopped_by"], "prepared")
        prep = s["preparation"]
        self.assertTrue(prep["completed"])
        self.assertGreater(prep["trimmed_grains"], 0)
        self.assertEqual(prep["n_particles"] + prep["trimmed_grains"], 240)
        self.assertLess(s["simulated_time_s"], 2.0, "stopped at rest, before t_end")
        # Random packings of frictional spheres lie near 0.55-0.64; a column only
        # 4-6 grains wide loses a lot to its walls, and the top is rough.
        self.assertGreater(prep["packing_fraction"], 0.40)
        self.assertLess(prep["packing_fraction"], 0.66)
        self.assertGreater(prep["packing_fraction_bulk"], 0.0)
        import h5py
        with h5py.File(os.path.join(out, prep["packing_file"]), "r") as h:
            y = h["position"][:, 1]
            self.assertEqual(len(y), prep["n_particles"])
            self.assertLessEqual(float(y.max()), 8 * 0.004 + 1e-12, "no grain above the trim height")
        # The packing is a valid input of another scene.
        follow = PREPARATION_SCENE.replace('count = 240\n', 'generator = "file"\nfrom = "%s"\n' %
                                           os.path.join(out, prep["packing_file"]))
        follow = "\n".join(l for l in follow.splitlines()
                           if not l.startswith(("diameter", "region_lo", "seed", "velocity")))
        follow = follow[:follow.index("[preparation]")] + "[output]\nparticles = false\n"
        follow = follow.replace("t_end = 2.0", "t_end = 0.01")
        q = shoal("check", self.write_scene(follow, "follow.toml"))
        self.assertEqual(q.returncode, 0, describe(q))
        self.assertIn('"n_particles": %d' % prep["n_particles"], q.stdout)
        self.assertTrue(os.path.isfile(os.path.join(out, "packing.h5")))



FLUID_SCENE = """\
[scene]
name = "cli_fluid"

[domain]
lo = [0.0, 0.0, 0.0]
hi = [1.0, 1.0, 0.125]
periodic = [false, false, true]
gravity = [0.0, -9.81, 0.0]

[fluid]
cells = [16, 16, 1]
density = 1.0
viscosity = 0.01
field_interval = 0.25

[fluid.boundary.y_hi]
velocity = [1.0, 0.0, 0.0]

[time]
t_end = 1.0

[output]
log_interval = 0.1
"""


class FluidRunTest(unittest.TestCase):
    """A fluid-only scene ([fluid], no [particles]): a 16^2 lid-driven cavity for 1 s."""

    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.mkdtemp(prefix="shoal_cli_fluid_")
        cls.scene = os.path.join(cls.tmp, "cavity.toml")
        with open(cls.scene, "w") as f:
            f.write(FLUID_SCENE)
        cls.out = os.path.join(cls.tmp, "out")
        cls.proc = shoal("run", cls.scene, "--out", cls.out, "--quiet")

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.tmp, ignore_errors=True)

    def test_run_succeeds_and_reports_cells(self):
        self.assertEqual(self.proc.returncode, 0, describe(self.proc))
        self.assertIn("256 fluid cells", self.proc.stdout)

    def test_summary(self):
        s = read_summary(self.out)
        self.assertEqual(s["fluid_cells"], 256)
        self.assertAlmostEqual(s["simulated_time_s"], 1.0, places=9)
        self.assertTrue(s["pressure_converged_every_step"])
        self.assertLess(s["continuity_residual_max_per_s"], 1e-5)
        self.assertGreater(s["kinetic_energy_final_J"], 0.0)

    def test_fields_and_xdmf(self):
        fields = sorted(glob.glob(os.path.join(self.out, "fields_*.h5")))
        self.assertEqual(len(fields), 5)  # t = 0, 0.25, 0.5, 0.75 and the end
        xmf = os.path.join(self.out, "fields.xmf")
        self.assertEqual(xmf_referenced_files(xmf), [os.path.basename(f) for f in fields])
        with h5py.File(fields[-1], "r") as h:
            for name in ("velocity", "pressure", "pressure_excess", "volume_fraction", "vorticity_magnitude",
                         "viscous_dissipation"):
                self.assertIn(name, h)
            u = np.asarray(h["velocity"])
            self.assertEqual(u.shape, (1, 16, 16, 3))
            # The lid drags the top row to the right; the return flow below runs left.
            self.assertGreater(u[0, 15, 8, 0], 0.2)
            self.assertLess(u[0, 4, 8, 0], 0.0)
            p = np.asarray(h["pressure"]) - np.asarray(h["pressure_excess"])
            # total minus excess is hydrostatic: rho g (top - y), rho = 1
            y = (np.arange(16) + 0.5) / 16
            self.assertTrue(np.allclose(p[0, :, 3], 9.81 * (1.0 - y)))
        q = subprocess.run([sys.executable, os.path.join(SOURCE_DIR, "python", "shoal-post"), "check-xdmf", xmf],
                           capture_output=True, text=True, timeout=TIMEOUT_S)
        self.assertEqual(q.returncode, 0, q.stdout + q.stderr)

    def test_timeseries(self):
        ts = Results(self.out).timeseries
        self.assertGreaterEqual(len(ts), 10)
        self.assertAlmostEqual(ts["time"][-1], 1.0, places=9)
        self.assertTrue(np.all(ts["pressure_residual"] <= 1e-8))

    def test_coupling_without_fluid_is_a_clear_error(self):
        scene = os.path.join(self.tmp, "dry_coupling.toml")
        with open(os.path.join(SOURCE_DIR, "cases", "demo", "settling_box.toml")) as f:
            text = f.read()
        with open(scene, "w") as f:
            f.write(text + "\n[coupling]\ndrag_law = \"stokes\"\n")
        q = shoal("check", scene)
        self.assertEqual(q.returncode, 2, describe(q))
        self.assertIn("needs both [particles] and [fluid]", q.stderr)

    def test_odd_periodic_cell_count_is_rejected(self):
        scene = os.path.join(self.tmp, "odd.toml")
        with open(scene, "w") as f:
            f.write(FLUID_SCENE.replace("cells = [16, 16, 1]", "cells = [16, 16, 3]"))
        q = shoal("check", scene)
        self.assertEqual(q.returncode, 2, describe(q))
        self.assertIn("even cell count", q.stderr)



def main():
    global SHOAL, SOURCE_DIR
    if len(sys.argv) < 3:
        sys.stderr.write(__doc__)
        return 2
    SHOAL = os.path.abspath(sys.argv[1])
    SOURCE_DIR = os.path.abspath(sys.argv[2])
    if not os.access(SHOAL, os.X_OK):
        sys.stderr.write("test_cli.py: %s is not an executable\n" % SHOAL)
        return 2
    program = unittest.main(argv=[sys.argv[0]] + sys.argv[3:], exit=False, verbosity=2)
    result = program.result
    return 0 if result.wasSuccessful() and result.testsRun > 0 else 1


if __name__ == "__main__":
    sys.exit(main())
