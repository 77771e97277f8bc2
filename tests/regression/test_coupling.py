#!/usr/bin/env python3
"""CFD-DEM coupling end to end: one study grain settling in water.

    /usr/bin/python3 tests/regression/test_coupling.py PATH/TO/shoal SOURCE_DIR

Runs cases/verification/settling_grain.toml (d = 1 mm, rho_s = 2500, water,
3 d cells, Syamlal-O'Brien) through the real binary:
  * one-way (the fluid is not dragged along): the final settling velocity equals
    the drag law's terminal velocity at the fluid fraction the grain sees, within 1%
    (the law is re-implemented in shoal_post/drag.py from Syamlal, Rogers & O'Brien (1993), MFIX
    documentation: theory guide, DOE/METC-94/1004, independently of the C++);
  * a grain at rest on the floor weighs exactly its buoyant weight and the water
    round it stays at rest;
  * one-way the fluid only makes way (it rises in the grain's cell); two-way it is
    dragged down round the grain, gains kinetic energy, and the grain, in a
    co-moving fluid, settles faster than one-way;
  * the semi-implicit drag update at a step of 30 particle relaxation times tau_p settles at the
    velocity of a step of 0.1 tau_p (stable and accurate at any step: docs/validation.md, "the
    stability map"), and the explicit update diverges at 5 tau_p (forward Euler on
    dv/dt = (v_t - v)/tau_p amplifies an error by |1 - dt/tau_p| = 4 per step).
"""
import math
import os
import subprocess
import sys
import tempfile

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "python"))
from shoal_post.drag import so_coefficient, terminal_velocity  # noqa: E402
from shoal_post.results import Results, read_grid, read_particles  # noqa: E402


def cic(x, h, n):
    """Cloud-in-cell weights on cell centres along one axis, reflected at the walls."""
    s = x / h - 0.5
    i = math.floor(s)
    w = s - i
    out = {}
    for c, wt in ((i, 1 - w), (i + 1, w)):
        c = -1 - c if c < 0 else (2 * n - 1 - c if c >= n else c)
        out[c] = out.get(c, 0.0) + wt
    return out


def run(shoal, scene, out, *sets):
    args = [shoal, "run", scene, "--out", out, "--quiet"]
    for s in sets:
        args += ["--set", s]
    env = dict(os.environ, OMP_NUM_THREADS=os.environ.get("OMP_NUM_THREADS", "1"))
    p = subprocess.run(args, capture_output=True, text=True, timeout=600, env=env)
    if p.returncode != 0:
        raise AssertionError("shoal run failed:\n" + p.stdout + p.stderr)
    results = Results(out)
    summary = results.require_summary()
    g, _ = read_particles(results.last_frame(), "position", "velocity", "radius", "drag_force")
    x, v, r = g["position"][0].copy(), g["velocity"][0].copy(), g["radius"][0]
    summary["particle_drag_y_last"] = float(g["drag_force"][0][1])
    u, grid = read_grid(results.last_frame("fields"), "velocity")
    i, j, k = (int(x[a] // grid["spacing"][a]) for a in range(3))
    summary["fluid_vy_at_grain"] = float(u[k, j, i, 1])
    return summary, x, v, r


def main():
    shoal, source = os.path.abspath(sys.argv[1]), os.path.abspath(sys.argv[2])
    scene = os.path.join(source, "cases", "verification", "settling_grain.toml")
    failures = []
    with tempfile.TemporaryDirectory(prefix="shoal_coupling_") as tmp:
        rho_s, rho, g = 2500.0, 1000.0, 9.81
        h = 3e-3  # 12 d / 4 cells
        n = (4, 15, 4)

        def eps_seen_at(x, r):
            vp = 4.0 / 3.0 * math.pi * r ** 3
            weights = [cic(x[a], h, n[a]) for a in range(3)]
            eps = 0.0
            for i, wi in weights[0].items():
                for j, wj in weights[1].items():
                    for k, wk in weights[2].items():
                        w = wi * wj * wk
                        eps += w * (1 - vp * w / h ** 3)
            return eps

        # Terminal Reynolds numbers from ~0.02 to ~230: water, a thinner fluid, then more viscous ones.
        one = None
        for mu, t_end in ((1e-3, 0.12), (6.5e-4, 0.14), (1e-2, 0.06), (4e-2, 0.03), (2e-1, 0.02)):
            summary, x, v, r = run(shoal, scene, os.path.join(tmp, "one_way_%g" % mu), "time.t_end=%g" % t_end,
                                   "fluid.viscosity=%g" % mu, "output.interval=%g" % (t_end / 4))
            d = 2 * r
            eps_seen = eps_seen_at(x, r)
            vt = terminal_velocity(eps_seen, d, rho_s, rho, mu, g)
            err = abs(-v[1] - vt) / vt
            print("one-way, mu %.0e: v = %.6f m/s, law at eps %.4f: %.6f m/s, Re_t %.2f, error %.2f%%; "
                  "%d fluid steps, %.1f DEM substeps each" % (mu, -v[1], eps_seen, vt, rho * vt * d / mu, 100 * err,
                                                              summary["fluid_steps"],
                                                              summary["dem_substeps_per_fluid_step"]))
            if err > 0.01:
                failures.append("one-way terminal velocity off by %.2f%% at mu %g" % (100 * err, mu))
            if abs(v[0]) > 1e-5 * vt / 0.13 or abs(v[2]) > 1e-5 * vt / 0.13:
                failures.append("the grain drifts sideways: %s" % v)
            if one is None:
                one, v_one = summary, v
                # At terminal velocity the drag carries the buoyant weight and the pressure force is
                # the buoyancy: both logged per grain in timeseries.csv, the drag also per grain in
                # the particle frames.
                last = Results(os.path.join(tmp, "one_way_%g" % mu)).timeseries.last()
                vp = 4.0 / 3.0 * math.pi * r ** 3
                drag_expected, buoyancy = (rho_s - rho) * vp * g, rho * vp * g
                print("  drag %.4e N (buoyant weight %.4e N), pressure force %.4e N (buoyancy %.4e N)" % (
                    float(last["drag_mean_N"]), drag_expected, float(last["pressure_force_mean_N"]), buoyancy))
                if abs(float(last["drag_mean_N"]) / drag_expected - 1) > 0.01:
                    failures.append("drag in timeseries.csv does not carry the buoyant weight")
                # Lubrication test of summary.json: a lone grain at terminal velocity slips at U_T,
                # X = v_rel / U_T -> 1 (log10 X -> 0 from below), and sees no fluid motion (Y ~ 0).
                lub = summary["lubrication"]
                print("  lubrication: U_T %.5f m/s, max log10 X %.4f" % (lub["terminal_velocity_m_per_s"],
                                                                         lub["max_log10_X"]))
                if abs(lub["terminal_velocity_m_per_s"] / terminal_velocity(1.0, d, rho_s, rho, mu, g) - 1) > 1e-6:
                    failures.append("lubrication U_T is not the law's terminal velocity")
                if not -0.02 < lub["max_log10_X"] < 0.005 or lub["significant_fraction"] != 0:
                    failures.append("lubrication X of a grain at terminal velocity should be ~1: %s" % lub)
                if abs(float(last["pressure_force_mean_N"]) / buoyancy - 1) > 0.01:
                    failures.append("pressure force in timeseries.csv is not the buoyancy")
                if abs(summary["particle_drag_y_last"] / drag_expected - 1) > 0.01:
                    failures.append("drag_force in the particle frame does not carry the buoyant weight")
        v = v_one
        two, x2, v2, _ = run(shoal, scene, os.path.join(tmp, "two_way"), "time.t_end=0.12", "coupling.two_way=true")
        print("two-way: v = %.5f m/s, fluid kinetic energy %.3e J (one-way %.3e J); fluid v_y in the grain's "
              "cell %.2e m/s (one-way %.2e m/s)" % (-v2[1], two["fluid_kinetic_energy_J"], one["fluid_kinetic_energy_J"],
                                                  two["fluid_vy_at_grain"], one["fluid_vy_at_grain"]))
        # One-way, the grain only displaces fluid: it rises in the grain's cell. Two-way, the grain's
        # drag pulls the fluid round it down with it.
        if not one["fluid_vy_at_grain"] > 0:
            failures.append("one-way: no displacement flow in the grain's cell")
        if not two["fluid_vy_at_grain"] < 0:
            failures.append("two-way: the fluid in the grain's cell is not dragged down")
        if not two["fluid_kinetic_energy_J"] > 5 * one["fluid_kinetic_energy_J"]:
            failures.append("two-way coupling does not set the fluid in motion")
        if not -v2[1] > -v[1]:
            failures.append("a grain in fluid it drags along should settle faster than in still fluid")
        # A grain resting on the floor in still water: the floor carries exactly its buoyant
        # weight, and the fluid stays at rest (no spurious flow from the coupling).
        rest, xr, vr, rr = run(shoal, scene, os.path.join(tmp, "rest"), "time.t_end=0.05", "coupling.two_way=true",
                               'particles.region_lo=["5.5 d", 0.0, "5.5 d"]')
        floor = -rest["final"]["wall_force_N"]["y_lo"][1]
        buoyant = (rho_s - rho) * 4.0 / 3.0 * math.pi * rr ** 3 * g
        print("at rest on the floor: floor force %.7e N, buoyant weight %.7e N (relative %.1e); fluid kinetic "
              "energy %.1e J" % (floor, buoyant, abs(floor / buoyant - 1), rest["fluid_kinetic_energy_J"]))
        if abs(floor / buoyant - 1) > 1e-5:
            failures.append("a grain at rest in water does not weigh its buoyant weight")
        if rest["fluid_kinetic_energy_J"] > 1e-12:
            failures.append("spurious flow round a grain at rest")
        for s in (one, two):
            if s["continuity_residual_max_per_s"] > 1e-4:
                failures.append("continuity residual %.2e" % s["continuity_residual_max_per_s"])
        # The drag update against the step (studies/stability_map.py's settings: mu = 0.2 Pa s,
        # Re_t ~ 0.02, 6 d cells, DEM step = fluid step forced, 12 tau_p or 12 steps). Measured
        # (2026-12-21): semi-implicit -0.151% (0.1 tau_p), -0.150% (1.9), -0.143% (10), -0.135% (30)
        # from the law's isolated terminal velocity: the step moves it by 0.016% over the range,
        # the rest is the same at every step (the grain in its own 6 d cell). Bands: 0.05% between
        # 30 and 0.1 tau_p, 0.2% from the law.
        mu_s = 0.2
        vt_s = terminal_velocity(1.0, 1e-3, rho_s, rho, mu_s, g)
        tau_p = rho_s / so_coefficient(1.0, vt_s, 1e-3, rho, mu_s)
        settled = {}
        for ratio, method in ((0.1, "semi_implicit"), (30.0, "semi_implicit"), (5.0, "explicit")):
            dt = ratio * tau_p
            t_end = max(12 * tau_p, 12 * dt)
            out = os.path.join(tmp, "step_%s_%g" % (method, ratio))
            args = [shoal, "run", scene, "--out", out, "--quiet"]
            for item in ("fluid.viscosity=%g" % mu_s, "fluid.cells=[2, 8, 2]", "coupling.max_subcycles=1",
                         'coupling.drag_update="%s"' % method, "time.dt=%g" % dt, "time.force_dt=true",
                         "time.t_end=%g" % t_end, "output.interval=0", "output.log_interval=%g" % (t_end / 10)):
                args += ["--set", item]
            p = subprocess.run(args, capture_output=True, text=True, timeout=600,
                               env=dict(os.environ, OMP_NUM_THREADS=os.environ.get("OMP_NUM_THREADS", "1")))
            v_end = float("nan")
            if p.returncode == 0:
                v_end = -float(read_particles(Results(out).last_frame(), "velocity")[0]["velocity"][0][1])
            settled[method, ratio] = (p.returncode, v_end)
            print("drag update %s at dt = %g tau_p: exit %d, v = %.6e m/s (law %.6e, %+.3f%%)" % (
                method, ratio, p.returncode, v_end, vt_s, 100 * (v_end / vt_s - 1)))
        fine, coarse = settled["semi_implicit", 0.1][1], settled["semi_implicit", 30.0][1]
        if not (math.isfinite(coarse) and abs(coarse / fine - 1) < 5e-4):
            failures.append("semi-implicit drag at 30 tau_p settles at %g, at 0.1 tau_p %g" % (coarse, fine))
        if not (math.isfinite(fine) and abs(fine / vt_s - 1) < 2e-3 and abs(coarse / vt_s - 1) < 2e-3):
            failures.append("semi-implicit drag: terminal velocity off the law by more than 0.2%")
        rc, v_exp = settled["explicit", 5.0]
        if rc == 0 and math.isfinite(v_exp) and abs(v_exp / vt_s - 1) < 0.5:
            failures.append("explicit drag at 5 tau_p should diverge (|1 - dt/tau_p| = 4): v = %g" % v_exp)
    for f in failures:
        print("FAIL:", f)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
