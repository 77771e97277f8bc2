"""The Syamlal-O'Brien drag law and the terminal velocity it gives, written out from Syamlal, Rogers &
O'Brien (1993), "MFIX documentation: theory guide", DOE/METC-94/1004 (MFiX's SYAM_OBRIEN with
C1 = 0.8, D1 = 2.65; Dalla Valle's C_D = (0.63 + 4.8/sqrt(Re))^2, Dalla Valle 1948, Micromeritics),
independently of shoal's C++ (kernels/drag/drag_laws.hpp): the settling-grain regression test
(tests/regression/test_coupling.py) and the coupling stability study (studies/stability_map.py)
check shoal against it."""
import math


def so_coefficient(eps, slip, d, rho, mu):
    """Syamlal-O'Brien DgA (per unit grain volume) [kg/(m^3 s)], MFiX constants C1 = 0.8, D1 = 2.65."""
    re = max(d * slip * rho / mu, 1e-12)
    a = eps ** 4.14
    b = 0.8 * eps ** 1.28 if eps <= 0.85 else eps ** 2.65
    vr = 0.5 * (a - 0.06 * re + math.sqrt((0.06 * re) ** 2 + 0.12 * re * (2 * b - a) + a * a))
    cd = (0.63 + 4.8 / math.sqrt(re / vr)) ** 2
    return 0.75 * mu * eps * cd * (re / vr) / (vr * d * d)


def terminal_velocity(eps, d, rho_s, rho, mu, g):
    """The slip at which the drag carries the buoyant weight (bisection on [0, 1] m/s)."""
    weight = (rho_s - rho) * g
    lo, hi = 0.0, 1.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if so_coefficient(eps, mid, d, rho, mu) * mid < weight:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)
