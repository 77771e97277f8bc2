#!/usr/bin/env python3
"""Poromechanics scenes end to end.

    /usr/bin/python3 tests/regression/test_poromechanics.py PATH/TO/shoal SOURCE_DIR

* Permeability of a fixed bed through the [permeability] path: a uniform simple-cubic bed
  (12 layers, periodic sides, no wall layer) held fixed: Darcy's k between the probes equals
  Ergun's law (Gidaspow's dense branch) re-derived here from the lattice's porosity 1 - pi/6,
  d, mu_f and rho_f, and so Kozeny-Carman's k times 180/150; k does not depend on U in the
  Darcy regime (Re_p 0.01 vs 0.1, within 2%); the probes' local k (probes.csv, from the Darcy
  flux and from the drag law) agree with each other (1%) and with the bed's (10%).
  (cases/poromechanics/permeability_{dense,loose}.toml measure the column packings.)
* Triaxial (cases/poromechanics/triaxial_unloading.toml, shortened): the servo holds every
  isotropic stage within 2% of its target, the specimen swells when the mean stress is taken
  off (E > 0), and the drained shear reports beta.
* Triaxial specimen from a gas (cases/poromechanics/triaxial_specimen_dense.toml, tiny and
  soft): the servo walls compact a lattice gas to the first stage; with preparation aids
  (friction 2, rolling resistance 1) the specimen holds a looser packing than without, and
  compacts when the aids come off (the loose columns' behaviour).
"""
import atexit
import math
import os
import shutil
import sys
import tempfile
import tomllib

from checks import Checks

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "python"))
from shoal_post.results import Results, read_summary  # noqa: E402

SHOAL, SOURCE = os.path.abspath(sys.argv[1]), os.path.abspath(sys.argv[2])
checks = Checks(SHOAL)
check, run = checks.check, checks.run

tmp = tempfile.mkdtemp(prefix="shoal_poro_")
if os.environ.get("SHOAL_KEEP"):
    print("test_poromechanics: keeping %s" % tmp)
else:
    atexit.register(shutil.rmtree, tmp, ignore_errors=True)
LATTICE_BED = """\
[scene]
name = "lattice_permeability"
reference_diameter = 1e-3
[domain]
lo = [0.0, 0.0, 0.0]
hi = ["12 d", "30 d", "12 d"]
periodic = [true, false, true]
gravity = [0.0, -9.81, 0.0]
[particles]
count = 1728
diameter = "1 d"
diameter_std = 0.0
region_lo = [0.0, "3 d", 0.0]
region_hi = ["12 d", "15 d", "12 d"]
spacing_factor = 1.0
jitter = 0.0
fixed = true
[particles.material]
density = 2500.0
youngs_modulus = 1.0e7
[time]
t_end = 0.1
dt = 1e-3
force_dt = true
[output]
interval = 0.1
log_interval = 0.01
progress = "never"
[fluid]
cells = [2, 15, 2]
[fluid.boundary.y_lo]
kind = "inflow"
velocity = [0.0, VELOCITY, 0.0]
[fluid.boundary.y_hi]
kind = "outlet"
[coupling]
drag_law = "gidaspow"
fluid_dt = 0.002
[permeability]
lower = "lower"
upper = "upper"
[[probe]]
name = "lower"
position = ["6 d", "6 d", "6 d"]
[[probe]]
name = "upper"
position = ["6 d", "12 d", "6 d"]
"""
ks = {}
for U in (1e-5, 1e-4):
    path = os.path.join(tmp, "bed_%g.toml" % U)
    open(path, "w").write(LATTICE_BED.replace("VELOCITY", "%g" % U))
    out = os.path.join(tmp, "bed_%g" % U)
    p = run("run", path, "-o", out, "-q")
    check(p.returncode == 0, "lattice permeability run U = %g (exit %d) %s" % (U, p.returncode, p.stderr[-300:]))
    s = read_summary(out)
    k = s["permeability"]
    ks[U] = k["permeability_m2"]
    # The reference, from the scene's inputs only: the simple-cubic lattice of pitch d has
    # porosity n = 1 - pi/6; Gidaspow's law below eps = 0.8 is Ergun's (Gidaspow 1994,
    # "Multiphase flow and fluidization", eq. 5.62): beta = 150 phi^2 mu / (n d^2) + 1.75 phi
    # rho |v| / d per bed volume, v = U / n the interstitial slip; in steady seepage the fluid's
    # momentum balance n dp/dy = beta v gives Darcy's k = mu U / (dp/dy) = mu n^2 / beta.
    # Kozeny-Carman (Carman 1937), k = d^2 n^3 / (180 phi^2), is the same law with 180 for 150.
    with open(os.path.join(out, "scene.resolved.toml"), "rb") as f:
        resolved = tomllib.load(f)
    mu_f, rho_f = resolved["fluid"]["viscosity"], resolved["fluid"]["density"]
    d = 1e-3
    n = 1 - math.pi / 6
    phi = 1 - n
    beta = 150 * phi * phi * mu_f / (n * d * d) + 1.75 * phi * rho_f * (U / n) / d
    k_ergun = mu_f * n * n / beta
    k_kc = d * d * n ** 3 / (180 * phi * phi)
    print("[measured] lattice bed U = %g: k = %.4e m2; Ergun (here) %.4e, Kozeny-Carman (here) %.4e; the binary's "
          "drag-law k %.4e, porosity %.4f" % (U, k["permeability_m2"], k_ergun, k_kc, k["permeability_drag_law_m2"],
                                              k["porosity"]))
    # The bed's fluid fraction on the 6 d x 2 d x 6 d cells is the lattice's exactly away from its
    # ends (measured 0.4764 against 0.4764); 0.2% leaves room for the deposition's round-off.
    check(abs(k["porosity"] / n - 1) < 2e-3, "porosity of the simple-cubic bed (1 - pi/6 = 0.4764)")
    # The binary's own drag-law k is that law (to the rounding of the printed porosity) ...
    check(abs(k["permeability_drag_law_m2"] / k_ergun - 1) < 1e-3, "the binary's drag-law k is Ergun's (1e-3)")
    # ... and the k of the coupled solve lies 2.6% above it at both U (measured +2.65%, +2.65%;
    # an offset with no identified cause: the bed is uniform and periodic, the probes inside it).
    # The band stays the 5% the test held against the binary's own prediction.
    check(abs(k["permeability_m2"] / k_ergun - 1) < 0.05, "Darcy k equals Ergun's k (re-derived here) within 5%")
    check(abs(k["permeability_m2"] / k_kc / (180 / 150) - 1) < 0.05,
          "Darcy k equals Kozeny-Carman's times 180/150 within 5% (Re_p << 1)")
    check(s["permeability_m2"] == k["permeability_m2"] and "porosity" in s, "summary.json has permeability_m2, porosity")
check(abs(ks[1e-5] / ks[1e-4] - 1) < 0.02, "k independent of U in the Darcy regime")
# The probes' local permeability (probes.csv): from the Darcy flux eps (u_f - u_s) against the
# local grad p', and the drag law's mu eps^2 / beta, at the last row. In steady seepage the two
# are one balance (within 1%); against the bed's two-probe k they differ by the interpolation of
# the local gradient and beta on this 2 d grid (measured +5.6%; bound 10%).
bed = Results(os.path.join(tmp, "bed_1e-05"))
last = bed.probes.last()
k_bed = bed.require_summary()["permeability"]
for name in ("lower", "upper"):
    kd, kl = float(last[name + "_permeability_darcy_m2"]), float(last[name + "_permeability_drag_m2"])
    print("[measured] probe %s: k from the Darcy flux %.4e m2, from the drag law %.4e m2 (bed %.4e)" % (
        name, kd, kl, k_bed["permeability_m2"]))
    check(abs(kd / kl - 1) < 0.01, "probe %s: local Darcy k and drag-law k within 1%%" % name)
    check(abs(kd / k_bed["permeability_m2"] - 1) < 0.10, "probe %s: local Darcy k within 10%% of the bed's" % name)

# Triaxial, shortened: 1 ms stages and 0.5% axial strain.
scene = os.path.join(SOURCE, "cases", "poromechanics", "triaxial_unloading.toml")
# The specimen: the small dense column's packing, prepared here by pouring (never read from a
# results/ folder, which may hold an older binary's packing).
prep = os.path.join(SOURCE, "cases", "column_collapse", "quick_prepare_small.toml")
p = run("run", prep, "-o", os.path.join(tmp, "prep"), "-q")
check(p.returncode == 0, "packing preparation runs")
packing = os.path.join(tmp, "prep", "packing.h5")
out = os.path.join(tmp, "triaxial")
p = run("run", scene, "-o", out, "-q", "--set", "particles.from=\"%s\"" % packing, "--set", "triaxial.stage_time=0.0015",
        "--set", "triaxial.shear_strain=0.004", "--set", "triaxial.stresses=[100e3, 60e3, 20e3]",
        "--set", "output.interval=0.01", "--set", "output.log_interval=0.00005")
check(p.returncode == 0, "triaxial runs (exit %d) %s" % (p.returncode, p.stderr[-300:]))
s = read_summary(out)
t = s.get("triaxial", {})
check(s.get("stopped_by") == "triaxial_done", "the run ends when the shear stage is done")
stages = t.get("isotropic_stages", [])
check(len(stages) == 3, "three isotropic stages")
for st, target in zip(stages, (100e3, 60e3, 20e3)):
    check(abs(st["mean_stress_Pa"] / target - 1) < 0.02, "stage at %g Pa held within 2%% (%.0f)" % (target, st["mean_stress_Pa"]))
ev = [st["eps_v"] for st in stages]
# Every unloaded state is swollen relative to the loaded one (eps_v < 0). Between the unloaded
# stages themselves short stages are not monotonic (creep at low stress competes; the full
# scene's 4 ms stages are).
check(len(ev) == 3 and ev[1] < 0 and ev[2] < 0, "the specimen swells when the stress is taken off (eps_v %s)" % ev)
print("[measured] triaxial (shortened): E = %.3e 1/Pa, beta = %.3f, d eps_v/d q = %.3e 1/Pa" % (
    s.get("compressibility_E_per_Pa", float("nan")), s.get("dilation_strength_beta", float("nan")),
    t.get("shear_dEps_v_dq_per_Pa", float("nan"))))
# E against the Hertz band of effective-medium theory (Walton 1987, J. Mech. Phys. Solids 35,
# 213; in the form of Makse et al. 1999, Phys. Rev. Lett. 83, 5070): a packing of Hertzian
# spheres at packing fraction phi and coordination Z has the bulk modulus
# K(p) = k_n / (12 pi) (phi Z)^(2/3) (6 pi p / k_n)^(1/3), k_n = 4 G_g / (1 - nu), so that
# eps_v(p) = int dp / K = 3 p / (2 K(p)). The band: Z from 4 (isostatic, frictional) to 6
# (isostatic, frictionless), phi the specimen's, the same least-squares slope over the three
# stage stresses as the binary's fit; the measured E may lie off it by twice its standard error
# (measured 2.01e-8 +- 0.34e-8 1/Pa against 2.18e-8 - 2.86e-8 at phi 0.567: 8% stiffer than Z = 6).
with open(os.path.join(out, "scene.resolved.toml"), "rb") as f:
    material = tomllib.load(f)["particles"]["material"]
g_grain = material["youngs_modulus"] / (2 * (1 + material["poisson_ratio"]))
k_n = 4 * g_grain / (1 - material["poisson_ratio"])
phi_spec = t.get("packing_fraction_loaded", float("nan"))
p_stage = [st["mean_stress_Pa"] for st in stages]


def emt_compressibility(z):
    def eps_v(p):
        return 1.5 * p / (k_n / (12 * math.pi) * (phi_spec * z) ** (2 / 3) * (6 * math.pi * p / k_n) ** (1 / 3))
    # slope of eps_v(p_loaded) - eps_v(p) (compression positive, as the binary's) against p
    pm = sum(p_stage) / len(p_stage)
    e = [eps_v(p) for p in p_stage]
    em = sum(e) / len(e)
    return sum((p - pm) * (x - em) for p, x in zip(p_stage, e)) / sum((p - pm) ** 2 for p in p_stage)


E_meas = s.get("compressibility_E_per_Pa", float("nan"))
E_err = t.get("compressibility_standard_error_per_Pa", float("nan"))
band = (emt_compressibility(6), emt_compressibility(4))
print("[measured] triaxial E = %.3e +- %.2e 1/Pa at phi %.3f; Hertz band (effective medium, Z 6 to 4) %.3e - %.3e 1/Pa" % (
    E_meas, E_err, phi_spec, band[0], band[1]))
check(len(p_stage) == 3 and E_meas + 2 * E_err >= band[0] and E_meas - 2 * E_err <= band[1],
      "E inside the Hertz band within twice its standard error")
check(E_err < 0.5 * E_meas, "E determined (standard error below half of it)")
# Drained shear with the lateral stress held: dp = dq / 3, so an elastic specimen alone gives
# d eps_v / dq = E / 3 and beta = 7/6; contraction by rearrangement raises it. beta > 1 is the
# study's (2.13) and the dense packing's sign.
check(s.get("dilation_strength_beta", 0) > 1, "beta > 1 (%.3f)" % s.get("dilation_strength_beta", float("nan")))  # measured 3.55
check(t.get("peak_q_Pa", 0) > 0, "q rises in the shear")
check(os.path.exists(os.path.join(out, "triaxial.csv")), "triaxial.csv written")

# Specimen compacted from a gas, tiny (~850 grains) and soft (E = 10 MPa at 2 kPa: p/E as the
# study's grains at 200 kPa), with and without preparation aids.
scene = os.path.join(SOURCE, "cases", "poromechanics", "triaxial_specimen_dense.toml")
tiny = ["--set", "particles.count=850", "--set", 'domain.hi=["14 d", "11 d", "14 d"]',
        "--set", "particles.material.youngs_modulus=1e7", "--set", "triaxial.stresses=[2e3]",
        "--set", "triaxial.shear_rate=0", "--set", "output.interval=0", "--set", "output.log_interval=0.001"]
phi = {}
aids = ["--set", "triaxial.preparation_friction=2.0", "--set", "triaxial.preparation_rolling_friction=1.0"]
for name, extra in (("plain", []), ("aided", aids),
                    # aids held to a tenth of the stage with rolling springs, then mu = 0.5 to 2 kPa
                    ("aided_low", aids + ["--set", 'contact.rolling_model="spring"',
                                          "--set", "triaxial.preparation_stress=200"])):
    out = os.path.join(tmp, "specimen_" + name)
    p = run("run", scene, "-o", out, "-q", *tiny, *extra)
    check(p.returncode == 0, "specimen (%s) compacts from a gas (exit %d) %s" % (name, p.returncode, p.stderr[-300:]))
    t = read_summary(out).get("triaxial", {})
    phi[name] = t
    check(abs(t["isotropic_stages"][0]["mean_stress_Pa"] / 2e3 - 1) < 0.02, "specimen (%s) holds 2 kPa" % name)
print("[measured] specimen from a gas: phi %.4f plain; %.4f with aids, %.4f after they come off" % (
    phi["plain"].get("packing_fraction_loaded", 0), phi["aided"].get("packing_fraction_with_aids", 0),
    phi["aided"].get("packing_fraction_loaded", 0)))
check(0.50 < phi["plain"].get("packing_fraction_loaded", 0) < 0.64, "a random packing (0.50 < phi < 0.64)")
check("packing_fraction_with_aids" not in phi["plain"], "no aids, no aided packing reported")
check(phi["aided"].get("packing_fraction_with_aids", 1) < phi["plain"]["packing_fraction_loaded"] - 0.01,
      "the aids hold a looser packing than mu = 0.5 alone")
check(phi["aided"]["packing_fraction_loaded"] > phi["aided"]["packing_fraction_with_aids"] + 0.005,
      "the specimen compacts when the aids come off")
low = phi["aided_low"]
print("[measured] aids held to 200 Pa (rolling springs): phi %.4f with aids, %.4f at 2 kPa" % (
    low.get("packing_fraction_with_aids", 0), low.get("packing_fraction_loaded", 0)))
check(low.get("preparation_stress_Pa") == 200, "the preparation stress is reported")
check(low.get("packing_fraction_with_aids", 1) < phi["plain"]["packing_fraction_loaded"] - 0.01,
      "aids to 200 Pa hold a looser packing than mu = 0.5 alone")
check(low["packing_fraction_loaded"] > low["packing_fraction_with_aids"] + 0.005,
      "compacted on to 2 kPa without the aids, the specimen densifies")

checks.finish("poromechanics")
