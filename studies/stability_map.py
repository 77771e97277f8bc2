#!/usr/bin/env python3
"""Stability map of the drag coupling: a settling grain, step / particle relaxation time.

Command (docs/figures/stability_map.png, docs/data/stability_map.csv and cell_size_map.csv;
docs/validation.md, "Stability map"; ~3 min on one core):
    OMP_NUM_THREADS=1 /usr/bin/python3 studies/stability_map.py build/shoal docs/data docs/figures

One study grain (d = 1 mm, rho_s = 2500) settles in a viscous fluid (mu = 0.2 Pa s,
Re_t ~ 0.02, Syamlal-O'Brien); 6 d cells keep the fluid's own explicit limits
above every step tried. The DEM and fluid steps are equal (coupling.max_subcycles
= 1; time.dt forced, the grain touches nothing) and swept so that dt / tau_p runs
from 0.01 to ~30, tau_p = m / (DgA V_p) at the terminal velocity, for the
semi-implicit (default) and the explicit drag update. Writes stability_map.csv
(dt/tau_p, method, final velocity, relative error against the law's terminal
velocity at eps = 1, stable), then sweeps the cell size (1-6 d) and the transfer
kernel width (1, 2 cells) for the study grain in water, two-way, into
cell_size_map.csv; both panels in stability_map.png.
"""
import csv
import math
import os
import subprocess
import sys
import tempfile

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "python"))
from shoal_post.drag import so_coefficient, terminal_velocity  # noqa: E402  (the law, independently of the C++)
from shoal_post.results import Results, read_particles  # noqa: E402

MU, RHO, RHO_S, G, D = 0.2, 1000.0, 2500.0, 9.81, 1e-3


def settling_velocity(shoal, scene, out, sets, timeout):
    """Runs the settling-grain scene with --set overrides; the grain's final downward speed (nan on failure)."""
    args = [shoal, "run", scene, "--out", out, "--quiet"]
    for item in sets:
        args += ["--set", item]
    p = subprocess.run(args, capture_output=True, text=True, timeout=timeout,
                       env=dict(os.environ, OMP_NUM_THREADS=os.environ.get("OMP_NUM_THREADS", "1")))
    if p.returncode != 0:
        return float("nan")
    return -float(read_particles(Results(out).last_frame(), "velocity")[0]["velocity"][0][1])


def main():
    if len(sys.argv) != 4:
        sys.stderr.write(__doc__)
        return 2
    shoal, data_dir, fig_dir = sys.argv[1], sys.argv[2], sys.argv[3]
    scene = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "cases", "verification", "settling_grain.toml")
    vt = terminal_velocity(1.0, D, RHO_S, RHO, MU, G)
    vp = math.pi / 6 * D ** 3
    tau = RHO_S * vp / (so_coefficient(1.0, vt, D, RHO, MU) * vp)
    rows = []
    with tempfile.TemporaryDirectory(prefix="shoal_stability_") as tmp:
        for ratio in (0.01, 0.1, 0.5, 1.0, 1.9, 2.1, 5.0, 10.0, 30.0):
            dt = ratio * tau
            t_end = max(12 * tau, 12 * dt)
            for method in ("semi_implicit", "explicit"):
                out = os.path.join(tmp, "%s_%g" % (method, ratio))
                v = settling_velocity(shoal, scene, out, [
                    "fluid.viscosity=%g" % MU, "fluid.cells=[2, 8, 2]", "coupling.max_subcycles=1",
                    "coupling.drag_update=%s" % method, "time.dt=%g" % dt, "time.force_dt=true",
                    "time.t_end=%g" % t_end, "output.interval=0", "output.log_interval=%g" % (t_end / 10)], 600)
                err = abs(v - vt) / vt if math.isfinite(v) else float("inf")
                stable = math.isfinite(v) and err < 0.5
                rows.append({"dt_over_tau_p": ratio, "method": method, "velocity_m_per_s": v,
                             "relative_error": err, "stable": int(stable)})
                print("dt/tau_p %6.2f  %-13s  v = %-12.5g error %.3g%s" % (ratio, method, v, err,
                                                                            "" if stable else "  UNSTABLE"))
    # Cell size: the study grain in water (Re_t ~ 133), two-way, against the isolated-grain
    # answer (the law at eps = 1), for cells 1-6 d and transfer kernels 1 (trilinear) and 2 cells wide.
    vt_water = terminal_velocity(1.0, D, RHO_S, RHO, 1e-3, G)
    size_rows = []
    with tempfile.TemporaryDirectory(prefix="shoal_cellsize_") as tmp:
        for cells_across in (12, 6, 4, 2):
            h_over_d = 12 / cells_across
            ny = int(round(45 / h_over_d))
            for width in (1.0, 2.0):
                out = os.path.join(tmp, "h%g_w%g" % (h_over_d, width))
                v = settling_velocity(shoal, scene, out, [
                    "coupling.two_way=true", "fluid.cells=[%d, %d, %d]" % (cells_across, ny, cells_across),
                    "coupling.kernel_width=%g" % width, "time.t_end=0.12", "output.interval=0"], 900)
                err = (v - vt_water) / vt_water
                size_rows.append({"cell_over_d": h_over_d, "kernel_width": width, "velocity_m_per_s": v,
                                  "relative_error": err})
                print("h/d %3.0f  kernel %g  v = %.5f  error %+.2f%%" % (h_over_d, width, v, 100 * err))
    os.makedirs(data_dir, exist_ok=True)
    with open(os.path.join(data_dir, "cell_size_map.csv"), "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(size_rows[0]))
        w.writeheader()
        w.writerows(size_rows)
    with open(os.path.join(data_dir, "stability_map.csv"), "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    from shoal_post.plots import plt
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(11, 4))
    for width, marker in ((1.0, "o-"), (2.0, "s-")):
        pts = [(r["cell_over_d"], r["relative_error"] * 100) for r in size_rows if r["kernel_width"] == width]
        bx.plot(*zip(*sorted(pts)), marker, label="kernel half-width %g cell%s" % (width, "" if width == 1 else "s"))
    bx.axhline(0, color="grey", lw=0.8)
    bx.set_xlabel("cell size / grain diameter")
    bx.set_ylabel("terminal velocity error vs isolated grain [%]")
    bx.set_title("study grain in water, two-way (Re_t ~ 133)")
    bx.grid(True, alpha=0.3)
    bx.legend(fontsize=8)
    for method, marker in (("semi_implicit", "o-"), ("explicit", "s--")):
        pts = [(r["dt_over_tau_p"], max(r["relative_error"], 1e-6)) for r in rows if r["method"] == method and r["stable"]]
        bad = [r["dt_over_tau_p"] for r in rows if r["method"] == method and not r["stable"]]
        if pts:
            ax.loglog(*zip(*pts), marker, label=method.replace("_", "-") + " drag")
        if bad:
            ax.loglog(bad, [1.0] * len(bad), "rx", ms=10, label="explicit: unstable" if method == "explicit" else "unstable")
    ax.axvline(2.0, color="grey", lw=0.8, ls=":")
    ax.set_xlabel("step / particle relaxation time")
    ax.set_ylabel("terminal-velocity error")
    ax.set_title("settling grain, mu = 0.2 Pa s (Re_t ~ 0.02)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    os.makedirs(fig_dir, exist_ok=True)
    fig.savefig(os.path.join(fig_dir, "stability_map.png"), dpi=130)
    plt.close(fig)
    print("stability_map: tau_p = %.3e s, v_t(eps=1) = %.5g m/s; %s" % (tau, vt, os.path.join(fig_dir, "stability_map.png")))
    return 0


if __name__ == "__main__":
    sys.exit(main())
