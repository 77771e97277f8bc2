"""Accumulated shear and volumetric strain of a column collapse since its gate opened.

The reference state is the last particle frame at or before the gate's opening time (the column
at rest; the first frame if none is that early); the grains are grouped into material patches by
their reference position (squares of side `patch` in the flow-vertical plane, through the whole
depth of the slab). For a later frame, every patch's deformation gradient F (2-D, flow and
vertical axes) is the least-squares fit x = F X + c over its grains (matched by id), and
  equivalent shear strain  gamma = sqrt(2 E_dev : E_dev),  E = (F^T F - I) / 2
  (gamma for a small simple shear),
  volumetric strain        det F - 1  (> 0 dilation, < 0 compaction).
plot-strain draws them (shoal_post.plots.strain).
"""
import numpy as np

from .results import DataError, Results, read_particles


def _sorted_frame(path):
    g, _ = read_particles(path, "id", "position")
    order = np.argsort(g["id"])
    return g["id"][order], g["position"][order]


def patch_strain(X, x, patch_of, npatch, min_grains=6):
    """Per patch: (gamma, detF - 1) of the least-squares F with x - <x> = F (X - <X>); NaN for a
    patch of fewer than min_grains grains or (nearly) collinear ones."""
    count = np.bincount(patch_of, minlength=npatch).astype(float)
    ok = count >= min_grains
    safe = np.where(ok, count, 1.0)
    mX = np.stack([np.bincount(patch_of, X[:, a], npatch) / safe for a in range(2)], 1)
    mx = np.stack([np.bincount(patch_of, x[:, a], npatch) / safe for a in range(2)], 1)
    dX = X - mX[patch_of]
    dx = x - mx[patch_of]
    # Normal equations per patch: F = (sum dx dX^T) (sum dX dX^T)^-1
    A = np.zeros((npatch, 2, 2))
    B = np.zeros((npatch, 2, 2))
    for a in range(2):
        for b in range(2):
            A[:, a, b] = np.bincount(patch_of, dX[:, a] * dX[:, b], npatch)
            B[:, a, b] = np.bincount(patch_of, dx[:, a] * dX[:, b], npatch)
    det_a = A[:, 0, 0] * A[:, 1, 1] - A[:, 0, 1] * A[:, 1, 0]
    ok &= det_a > 1e-6 * (0.5 * (A[:, 0, 0] + A[:, 1, 1])) ** 2  # not (nearly) collinear
    det_a = np.where(ok, det_a, 1.0)
    inv = np.empty_like(A)
    inv[:, 0, 0] = A[:, 1, 1] / det_a
    inv[:, 1, 1] = A[:, 0, 0] / det_a
    inv[:, 0, 1] = -A[:, 0, 1] / det_a
    inv[:, 1, 0] = -A[:, 1, 0] / det_a
    F = np.einsum("pab,pbc->pac", B, inv)
    C = np.einsum("pba,pbc->pac", F, F)
    E = 0.5 * (C - np.eye(2))
    tr = 0.5 * (E[:, 0, 0] + E[:, 1, 1])
    dev = E - tr[:, None, None] * np.eye(2)
    gamma = np.sqrt(2.0 * np.einsum("pab,pab->p", dev, dev))
    vol = F[:, 0, 0] * F[:, 1, 1] - F[:, 0, 1] * F[:, 1, 0] - 1.0
    gamma[~ok] = np.nan
    vol[~ok] = np.nan
    return gamma, vol


def analyse(run, after, patch_spec):
    """The strain of run's frames nearest gate + each time in `after` [s], patches of side
    patch_spec (metres, or "N d"). Returns {"run", "scene", "ref_t", "patch", "length", "height",
    "frames": [{"after", "x" (flow, up positions), "gamma", "vol" (per grain), "patch_gamma",
    "patch_vol"}]}."""
    results = run if isinstance(run, Results) else Results(run)
    scene = results.scene
    ro = scene.get("runout", {})
    flow = "xyz".index(ro.get("flow_axis", "x"))
    up = results.vertical_axis()
    try:
        patch = float(patch_spec)
    except ValueError:
        patch = results.length(patch_spec)
    t_gate = results.gate_time()
    fr = results.frames()
    if not fr:
        raise DataError("no particle frames in %s" % results.folder)
    before = [f for f in fr if f[0] <= t_gate + 1e-9]
    ref_t, ref_path = before[-1] if before else fr[0]
    ids0, pos0 = _sorted_frame(ref_path)
    X = pos0[:, [flow, up]]
    lo = X.min(0)
    cell = np.floor((X - lo) / patch).astype(int)
    nx = cell[:, 0].max() + 1
    patch_of = cell[:, 0] + nx * cell[:, 1]
    npatch = int(patch_of.max()) + 1
    out = []
    for dt in after:
        t, path = min(fr, key=lambda f: abs(f[0] - (t_gate + dt)))
        ids, pos = _sorted_frame(path)
        keep = np.isin(ids0, ids)
        sel = np.searchsorted(ids, ids0[keep])
        x = pos[sel][:, [flow, up]]
        g, v = patch_strain(X[keep], x, patch_of[keep], npatch)
        out.append({"after": t - t_gate, "x": x, "gamma": g[patch_of[keep]], "vol": v[patch_of[keep]],
                    "patch_gamma": g, "patch_vol": v})
    return {"run": results.folder, "scene": scene, "ref_t": ref_t, "patch": patch, "frames": out,
            "length": results.length(ro.get("column_length", 0.0)),
            "height": results.length(ro.get("column_height", 0.0))}
