#!/usr/bin/env python3
"""Oblique sphere-wall impacts (Chung & Ooi 2011 style) from the verification test's output.

Command (docs/figures/oblique_impacts.png; docs/validation.md, binary impacts):
    /usr/bin/python3 studies/plot_oblique_impacts.py build docs/figures/oblique_impacts.png

usage: /usr/bin/python3 studies/plot_oblique_impacts.py BUILD_DIR OUT.png
Runs BUILD_DIR/tests/verification_serial --gtest_filter=*Oblique*, reads its
"[measured] oblique" lines and plots the rebound tangential velocity and spin
against the normalised incidence psi = v_t / (mu (1 + e) v_n), beside the
rigid-body Coulomb limits (sliding throughout: v_t'/v_t = 1 - 1/psi,
R w'/v_t = -5/(2 psi); rolling at separation: v_t'/v_t = 5/7).
"""
import os
import re
import subprocess
import sys

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "python"))
from shoal_post.plots import plt  # noqa: E402


def main():
    if len(sys.argv) != 3:
        print(__doc__)
        return 2
    exe = sys.argv[1] + "/tests/verification_serial"
    out = subprocess.run([exe, "--gtest_filter=*Oblique*"], capture_output=True, text=True, check=True).stdout
    rows = [tuple(map(float, m.groups())) for m in re.finditer(
        r"oblique psi = ([0-9.]+): J_t/\(mu J_n\) = ([-0-9.]+), v_t'/v_t = ([-0-9.]+), R w'/v_t = ([-0-9.]+)", out)]
    psi, ratio, vt, wr = map(np.array, zip(*rows))
    p = np.linspace(0.1, 9, 300)
    fig, ax = plt.subplots(1, 2, figsize=(10, 4))
    ax[0].plot(psi, vt, "o", label="shoal (Hertz-Mindlin, e = 0.5, mu = 0.3)")
    ax[0].plot(p[p > 3.5], 1 - 1 / p[p > 3.5], "k--", label="gross sliding (rigid)")
    ax[0].axhline(5 / 7, color="gray", ls=":", label="rolling 5/7")
    ax[0].set_xlabel("normalised incidence  v_t / (mu (1+e) v_n)")
    ax[0].set_ylabel("v_t' / v_t")
    ax[0].legend(fontsize=8)
    ax[1].plot(psi, -wr, "o", label="shoal")
    ax[1].plot(p[p > 3.5], 2.5 / p[p > 3.5], "k--", label="gross sliding (rigid)")
    ax[1].axhline(5 / 7, color="gray", ls=":", label="rolling 5/7")
    ax[1].set_xlabel("normalised incidence")
    ax[1].set_ylabel("-R w' / v_t")
    ax[1].legend(fontsize=8)
    fig.suptitle("Oblique sphere-wall impacts: sticking below, sliding above the transition (psi = 3.5)")
    fig.tight_layout()
    fig.savefig(sys.argv[2], dpi=110)
    print(sys.argv[2])
    return 0


if __name__ == "__main__":
    sys.exit(main())
