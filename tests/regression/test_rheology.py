#!/usr/bin/env python3
"""Coarse-graining and rheology end to end.

    /usr/bin/python3 tests/regression/test_rheology.py PATH/TO/shoal SOURCE_DIR

* A short dry shear cell (cases/rheology/shear_cell_dry.toml at I = 0.03): the steady
  shear-plane friction sigma_xy/sigma_yy of the coarse-grained core equals the top plate's
  F_x/F_y (momentum balance: the shear and normal stresses are uniform across the gap)
  within 10%; the core pressure is the imposed one within 15%; the measured inertial number is
  the core's own (its shear rate and pressure), the core's shear rate the plate's nominal one
  within the measured seed scatter; tau/P follows Jop et al.'s mu(I) at the measured I; phi of a
  sheared dense core. A second cell at I = 0.1: tau/P on Jop et al.'s mu(I) there too, its rise from
  I = 0.03 Jop's rise, and phi lower (dilatancy).
* `shoal analyze` on that folder recomputes the run's own cg_*.h5 fields from the saved
  particle frames (same bins) to round-off, and writes rheology_samples.csv and fits.
* `shoal fit` recovers mu(I) parameters from exact synthetic data.
* A short wet shear cell (cases/rheology/shear_cell_wet.toml: affine liquid, mu_f = 1 Pa s,
  I_v = 0.03): the core's viscous number is its own mu_f gamma_dot / P, its shear rate the
  nominal one within the seed scatter, and its pressure above the imposed one by the Stokes drag
  of the layer still dilating; the Stokes number I^2/I_v is below 0.2 (viscous regime), mu and phi
  in the range of the dry cell at the same I, and the liquid's drag takes part of the shear
  stress (plate friction below the core's).
* Scene errors: [coarse_grain] with both bins and bin; a shear cell without periodic axes; an
  affine liquid beside a [fluid]; a viscous number with neither.
"""
import atexit
import csv
import json
import math
import os
import shutil
import sys
import tempfile

from checks import Checks

import h5py
import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "python"))
from shoal_post.results import read_summary  # noqa: E402

SHOAL, SOURCE = sys.argv[1], sys.argv[2]
checks = Checks(SHOAL)
check, run = checks.check, checks.run

tmp = tempfile.mkdtemp(prefix="shoal_rheology_")
if os.environ.get("SHOAL_KEEP"):
    print("test_rheology: keeping %s" % tmp)
else:
    atexit.register(shutil.rmtree, tmp, ignore_errors=True)


def shear_run(scene, out, imposed, t_end, interval, log_interval, label, steady_strain=0.8):
    """A short shear cell at the imposed `shear_cell.<key>=<value>` (averages from steady_strain); its summary."""
    p = run("run", scene, "-o", out, "-q", "--set", "shear_cell.%s=%g" % imposed, "--set", "time.t_end=%g" % t_end,
            "--set", "shear_cell.steady_strain=%g" % steady_strain, "--set", "output.interval=%g" % interval,
            "--set", "coarse_grain.interval=%g" % interval, "--set", "output.log_interval=%g" % log_interval)
    check(p.returncode == 0, "%s runs (exit %d) %s" % (label, p.returncode, p.stderr[-400:]))
    return read_summary(out)


scene = os.path.join(SOURCE, "cases", "rheology", "shear_cell_dry.toml")
out = os.path.join(tmp, "shear")
# I = 0.03: gamma_dot = 19 1/s; compression 0.1 s, then a strain of about 1.7.
s = shear_run(scene, out, ("inertial_number", 0.03), 0.19, 0.045, 0.001, "shear cell")
sc = s.get("shear_cell", {})
for key in ("inertial_number", "friction_mu", "packing_fraction"):
    check(key in s, "summary.json has top-level %s" % key)
print("[measured] shear cell I = %.4f (imposed 0.03), mu = tau/P %.3f, sigma_xy/sigma_yy %.3f, plate %.3f, "
      "phi %.3f, core P %.0f Pa, strain %.2f, %d samples" % (
          sc.get("inertial_number", 0), sc.get("friction_mu", 0), sc.get("friction_shear_plane", 0),
          sc.get("friction_mu_wall", 0), sc.get("packing_fraction", 0), sc.get("core_pressure_Pa", 0),
          sc.get("shear_strain", 0), sc.get("steady_samples", 0)))
check(sc.get("steady_samples", 0) >= 20, "enough steady samples")
check(abs(sc.get("friction_shear_plane", 0) / max(sc.get("friction_mu_wall", 1e-9), 1e-9) - 1) < 0.10,
      "core sigma_xy/sigma_yy equals the plate's F_x/F_y within 10%")
check(abs(sc.get("core_pressure_Pa", 0) / 1000.0 - 1) < 0.15, "core pressure is the imposed 1 kPa within 15%")
# Where the measured I comes from. Measured with this test's settings (shear_run) and --set
# particles.seed=11..14, OMP_NUM_THREADS=1, seed 11 also at 2 threads (2026-12-21): I = 0.0357,
# 0.0290, 0.0382, 0.0357, 0.0384 against the imposed 0.03. Its parts:
#  * I is the mean over samples of gamma_dot d / sqrt(P / rho_s) in the core; at the core's mean
#    shear rate and pressure it is 1.010-1.085 times smaller (the fluctuating core pressure, P
#    0.6-1.2 kPa between frames, weighs in as P^-1/2: Jensen). Band 12%.
#  * the core shears at 0.93-1.19 times the nominal rate V_plate / gap (mean 1.10, sd 0.10): over
#    a strain of 1.7 the profile is not linear (it bends near the rough walls and the most sheared
#    band wanders). Band 0.75-1.45, the mean -3.5 / +3.5 sd.
#  * the core pressure is 0.92-0.96 of the imposed one (checked above within 15%).
rho_s = 2500.0
nominal_rate = sc.get("wall_speed_m_per_s", 0) / max(sc.get("gap_at_start_m", 1), 1e-12)
rate = sc.get("core_shear_rate_per_s", 0)
i_core = rate * sc.get("mean_diameter_m", 0) / math.sqrt(max(sc.get("core_pressure_Pa", 0), 1e-12) / rho_s)
print("[measured] core shear rate %.2f 1/s = %.3f x nominal %.2f; I at the core's means %.4f (I / that %.3f)" % (
    rate, rate / max(nominal_rate, 1e-12), nominal_rate, i_core, sc.get("inertial_number", 0) / max(i_core, 1e-12)))
check(abs(sc.get("inertial_number", 0) / max(i_core, 1e-12) - 1) < 0.12,
      "measured I is the core's gamma_dot d / sqrt(P / rho_s) within 12% (the mean of a ratio)")
check(0.75 < rate / max(nominal_rate, 1e-12) < 1.45, "core shear rate is the nominal V / gap within the seed scatter")
# mu(I) of Jop, Forterre & Pouliquen (2006, Nature 441, 727; glass beads): mu_s = 0.383, mu_2 = 0.643,
# I_0 = 0.279, at the measured I. Measured tau/P minus it: +0.014, -0.0005, +0.009, +0.019, -0.003
# (seeds 11-14, seed 11 at 2 threads; mean +0.008, sd 0.009). Band 0.04: 3 sd of the seed scatter
# plus 0.015 for the material (mu_p = 0.5 DEM spheres, not glass beads).
i_meas = sc.get("inertial_number", 0)
mu_jop = 0.383 + (0.643 - 0.383) / (1 + 0.279 / max(i_meas, 1e-12))
print("[measured] tau/P %.3f against Jop et al.'s mu(I = %.4f) = %.3f" % (sc.get("friction_mu", 0), i_meas, mu_jop))
check(abs(sc.get("friction_mu", 0) - mu_jop) < 0.04, "mu = tau/P follows Jop et al.'s mu(I) within 0.04")
check(0.54 < sc.get("packing_fraction", 0) < 0.63, "packing fraction of a sheared dense core")
cg_frames = sorted(f for f in os.listdir(out) if f.startswith("cg_") and f.endswith(".h5"))
check(len(cg_frames) >= 3 and os.path.exists(os.path.join(out, "cg.xmf")), "cg_*.h5 and cg.xmf written")
with h5py.File(os.path.join(out, cg_frames[-1])) as g:
    vx = np.array(g["velocity_x"]).ravel()
    check("friction" in g and "inertial_number" in g and "stress_xy" in g, "cg frame holds the rheology fields")
finite = vx[np.isfinite(vx)]
check(finite.size > 5 and finite[-1] > finite[0] + 0.05, "velocity rises from the fixed wall to the plate")

# A second point of mu(I): I = 0.1 (gamma_dot = 63 1/s, a strain of about 10, averages from strain 5:
# the layer takes up the plate's momentum over a strain of about phi I^2 (H/d)^2 / (2 mu) = 1.9,
# theory.md). Measured (seeds 11-13, 1 thread, 2026-12-21): I = 0.118-0.125, tau/P 0.471-0.484
# (Jop et al.'s mu(I) + 0.011 to + 0.021), phi 0.570-0.571 (at I = 0.03: 0.584-0.590). The rise of
# tau/P from the I = 0.03 run is Jop's rise between the two measured I + 0.002 to + 0.014 (seed by
# seed); band 0.03 (3 sd of the difference of two runs, sd 0.009 and 0.0065). phi falls with I
# (dilatancy) by 0.013-0.019: band more than 0.004 (the mean drop less 3 sd of the difference).
fast = shear_run(scene, os.path.join(tmp, "shear_fast"), ("inertial_number", 0.1), 0.26, 0.05, 0.0005,
                 "shear cell at I = 0.1", steady_strain=5).get("shear_cell", {})
i_fast = fast.get("inertial_number", 0)
mu_jop_fast = 0.383 + (0.643 - 0.383) / (1 + 0.279 / max(i_fast, 1e-12))
rise, jop_rise = fast.get("friction_mu", 0) - sc.get("friction_mu", 0), mu_jop_fast - mu_jop
print("[measured] shear cell at I = %.4f (imposed 0.1): tau/P %.3f (Jop %.3f), phi %.3f, core P %.0f Pa, %d samples; "
      "rise of tau/P from I = %.4f: %+.3f (Jop %+.3f), phi %+.4f" % (
          i_fast, fast.get("friction_mu", 0), mu_jop_fast, fast.get("packing_fraction", 0),
          fast.get("core_pressure_Pa", 0), fast.get("steady_samples", 0), i_meas, rise, jop_rise,
          fast.get("packing_fraction", 0) - sc.get("packing_fraction", 0)))
check(fast.get("steady_samples", 0) >= 20, "I = 0.1: enough steady samples")
fast_nominal = fast.get("wall_speed_m_per_s", 0) / max(fast.get("gap_at_start_m", 1), 1e-12)
check(0.75 < fast.get("core_shear_rate_per_s", 0) / max(fast_nominal, 1e-12) < 1.45,
      "I = 0.1: core shear rate is the nominal V / gap within the seed scatter")
check(abs(fast.get("friction_mu", 0) - mu_jop_fast) < 0.04, "I = 0.1: tau/P follows Jop et al.'s mu(I) within 0.04")
check(rise > 0 and abs(rise - jop_rise) < 0.03, "mu rises with I as Jop et al.'s mu(I) does, within 0.03")
check(fast.get("packing_fraction", 1) < sc.get("packing_fraction", 0) - 0.004, "phi falls with I (dilatancy)")

# shoal analyze: the same bins from the saved particle frames -> the run's own fields.
p = run("analyze", out)
check(p.returncode == 0, "shoal analyze succeeds (exit %d) %s" % (p.returncode, p.stderr[-300:]))
ana = os.path.join(out, "analysis")
ana_frames = sorted(f for f in os.listdir(ana) if f.startswith("cg_") and f.endswith(".h5"))
check(len(ana_frames) == len([f for f in os.listdir(out) if f.startswith("particles_")]),
      "one analysis frame per particle frame")
with h5py.File(os.path.join(out, cg_frames[-1])) as a, h5py.File(os.path.join(ana, ana_frames[-1])) as b:
    worst = 0.0
    for name in ("packing_fraction", "stress_yy", "stress_xy", "L_xy", "friction"):
        x, y = np.array(a[name]).ravel(), np.array(b[name]).ravel()
        m = np.isfinite(x) & np.isfinite(y)
        check(np.array_equal(np.isfinite(x), np.isfinite(y)), "analyze blanks the same bins (%s)" % name)
        scale = max(np.abs(x[m]).max(), 1e-300)
        worst = max(worst, np.abs(x[m] - y[m]).max() / scale)
    print("[measured] analyze vs in-run coarse-graining: largest relative difference %.2e" % worst)
    check(worst < 1e-9, "analyze recomputes the in-run fields to round-off")
fit = json.load(open(os.path.join(ana, "rheology_fit.json")))
check("mu_i" in fit["fits"] and fit["rheology_samples"] > 0, "rheology_fit.json holds a mu(I) fit of flowing bins")
rows = list(csv.DictReader(open(os.path.join(ana, "rheology_samples.csv"))))
check(len(rows) == fit["rheology_samples"], "rheology_samples.csv lists every sample")

# shoal fit on exact synthetic mu(I) data.
synthetic = os.path.join(tmp, "mu_i.csv")
with open(synthetic, "w") as f:
    f.write("inertial_number,friction\n")
    for k in range(25):
        I = 10 ** (-3 + 3 * k / 24)
        f.write("%.12g,%.12g\n" % (I, 0.383 + (0.643 - 0.383) / (1 + 0.279 / I)))
p = run("fit", synthetic, "--law", "mu_i")
check(p.returncode == 0, "shoal fit succeeds")
j = json.loads(p.stdout)
check(abs(j["mu_s"] - 0.383) < 1e-6 and abs(j["mu_2"] - 0.643) < 1e-6 and abs(j["I_0"] - 0.279) < 1e-6,
      "shoal fit recovers exact mu(I) parameters (%.6f %.6f %.6f)" % (j["mu_s"], j["mu_2"], j["I_0"]))

# The wet cell (affine liquid): I_v = 0.03 is gamma_dot = 30 1/s; compression 0.1 s, then a strain of about 1.8.
wet_scene = os.path.join(SOURCE, "cases", "rheology", "shear_cell_wet.toml")
w = shear_run(wet_scene, os.path.join(tmp, "shear_wet"), ("viscous_number", 0.03), 0.16, 0.04, 0.0005,
              "wet shear cell").get("shear_cell", {})
iv, i_wet = w.get("viscous_number", 0), w.get("inertial_number", 0)
print("[measured] wet shear cell I_v = %.4f (imposed 0.03), I = %.4f, St = I^2/I_v = %.3f, mu = tau/P %.3f, "
      "sigma_xy/sigma_yy %.3f, plate %.3f, phi %.3f, core P %.0f Pa, %d samples" % (
          iv, i_wet, i_wet ** 2 / max(iv, 1e-12), w.get("friction_mu", 0), w.get("friction_shear_plane", 0),
          w.get("friction_mu_wall", 0), w.get("packing_fraction", 0), w.get("core_pressure_Pa", 0),
          w.get("steady_samples", 0)))
check(w.get("steady_samples", 0) >= 20, "wet: enough steady samples")
# The measured I_v is 0.0235, 0.0290, 0.0274, 0.0266 (seeds 11-14, settings as the dry cell's above;
# seed 11 at 2 threads identical), below the imposed 0.03. Its parts:
#  * I_v is the mean over samples of mu_f gamma_dot / P in the core: 1.03-1.05 times its value at
#    the core's means (band 12%, as dry);
#  * the core shears at 1.07-1.11 times the nominal rate (band as dry);
#  * the core pressure is 1.20-1.41 times the imposed one: the layer is still dilating while it is
#    sampled (the plate rises at 4.9-8.3 mm/s over the last 0.04 s; dry it is still) and the
#    liquid's Stokes drag 18 phi mu_f v_y / d^2 per volume on grains moving up at v_y = V y / h
#    adds 9 phi mu_f V (h^2 - y^2) / (h d^2) to the contact stress below the plate. Averaged over
#    the core that predicts 316-535 Pa; measured excess 200-407 Pa, 0.49-0.76 of it (the plate's
#    rise is that of the whole last interval, the profile only near linear). Band 0.35-1.1.
wet_out = os.path.join(tmp, "shear_wet")
tops = []
for name in sorted(f for f in os.listdir(wet_out) if f.startswith("particles_") and f.endswith(".h5"))[-2:]:
    with h5py.File(os.path.join(wet_out, name)) as h:
        tops.append((float(h.attrs["time"]), float(np.max(h["position"][:, 1]))))
dilation_speed = (tops[1][1] - tops[0][1]) / (tops[1][0] - tops[0][0])
gap = w.get("gap_at_start_m", 0) + 0.5 * (tops[1][1] - tops[0][1])
dm, mu_f = w.get("mean_diameter_m", 1e-3), w.get("affine_fluid_viscosity_Pa_s", 0)
margin = 3 * dm / gap  # core_margin = 3 d from both walls' grains
core_mean = 1 - ((1 - margin) ** 3 - margin ** 3) / (3 * (1 - 2 * margin))  # mean of 1 - (y/h)^2 over the core
drag_excess = 9 * w.get("packing_fraction", 0) * mu_f * dilation_speed * gap / dm ** 2 * core_mean
excess = w.get("core_pressure_Pa", 0) - 1000.0
wet_nominal = w.get("wall_speed_m_per_s", 0) / max(w.get("gap_at_start_m", 1), 1e-12)
wet_rate = w.get("core_shear_rate_per_s", 0)
iv_core = mu_f * wet_rate / max(w.get("core_pressure_Pa", 0), 1e-12)
print("[measured] wet: core shear rate %.3f x nominal; I_v at the core's means %.4f (I_v / that %.3f); plate rising "
      "%.2f mm/s; core pressure excess %.0f Pa, dilation drag %.0f Pa (ratio %.2f)" % (
          wet_rate / max(wet_nominal, 1e-12), iv_core, iv / max(iv_core, 1e-12), dilation_speed * 1e3, excess,
          drag_excess, excess / max(drag_excess, 1e-12)))
check(abs(iv / max(iv_core, 1e-12) - 1) < 0.12, "wet: measured I_v is the core's mu_f gamma_dot / P within 12%")
check(0.75 < wet_rate / max(wet_nominal, 1e-12) < 1.45,
      "wet: core shear rate is the nominal V / gap within the seed scatter")
check(dilation_speed > 0 and 0.35 < excess / max(drag_excess, 1e-12) < 1.1,
      "wet: the core pressure exceeds the imposed one by the Stokes drag of the dilating layer (0.35-1.1 of it)")
check(i_wet ** 2 / max(iv, 1e-12) < 0.2, "wet: Stokes number I^2/I_v below 0.2 (viscous regime)")
check(0.35 < w.get("friction_mu", 0) < 0.65, "wet: mu = tau/P in 0.35-0.65")
check(0.53 < w.get("packing_fraction", 0) < 0.6, "wet: packing fraction of a sheared dense core")
check(w.get("friction_mu_wall", 1) < w.get("friction_shear_plane", 0),
      "wet: the liquid's drag carries part of the shear stress (plate F_x/F_y below the core's sigma_xy/sigma_yy)")

# Scene errors.
text = open(scene).read()
bad = os.path.join(tmp, "bad.toml")
open(bad, "w").write(text.replace('bins = [1, 30, 1]', 'bins = [1, 30, 1]\nbin = "4 d"'))
p = run("check", bad)
check(p.returncode == 2 and "bins" in p.stderr, "[coarse_grain] with both bins and bin is refused")
open(bad, "w").write(text.replace("periodic = [true, false, true]", "periodic = [false, false, true]"))
p = run("check", bad)
check(p.returncode == 2 and "periodic" in p.stderr, "a shear cell without a periodic flow axis is refused")
wet_text = open(wet_scene).read()
open(bad, "w").write(wet_text + '\n[fluid]\ncells = [4, 20, 4]\nviscosity = 1.0\n')
p = run("check", bad)
check(p.returncode == 2 and "affine_fluid_viscosity" in p.stderr, "an affine liquid beside a [fluid] is refused")
open(bad, "w").write(wet_text.replace("affine_fluid_viscosity = 1.0", "affine_fluid_viscosity = 0.0"))
p = run("check", bad)
check(p.returncode == 2 and "viscous_number" in p.stderr, "a viscous number without a liquid is refused")

checks.finish("rheology")
