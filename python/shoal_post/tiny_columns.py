"""The tiny dense and loose columns (aspect 0.8: L_i = 10 d, H_i = 8 d, W = 6 d, ~700 grains,
E = 1 MPa, stiffness-scaled so that a preparation and a collapse each take about a minute) as
scene templates: the regression tests (tests/regression/test_collapse.py, test_wet_collapse.py)
and the studies on them (studies/tiny_wet_pair.py, studies/tiny_rolling_resistance.py) write
their scenes from these.

    PREPARE.format(kind="dense", **PROTOCOLS["dense"])         a preparation scene
    COLLAPSE.format(kind="dense", packing=PATH, t_end=T_END)   the dry collapse of its packing.h5
    COLLAPSE... + WET.format(viscosity=1e-3)                   the same in a fluid (probes base, mid)
    COLLAPSE... + WET.format(...) + OPEN_TOP                   the same under an open top (pressure outlet)
"""

T_END = 1.5

# The protocols of cases/column_collapse/quick_prepare_small.toml (dense: rain in
# at 0.5 m/s, mu = 0.5) and quick_prepare_loose.toml (loose: inlet 0 with the
# preparation aids mu = 2.0 and rolling resistance 1.0, which the collapse
# removes: it runs both columns with mu = 0.5 and no rolling resistance).
# With mu = 0.5 alone the inlet velocity hardly changes the packing of so small
# a column (docs/validation.md), and the loose/dense comparison would test noise.
PREPARE = """\
[scene]
name = "tiny_prepare_{kind}"
reference_diameter = 1e-3

[domain]
lo = [0.0, 0.0, 0.0]
hi = ["10 d", "36 d", "6 d"]

[particles]
count = {count}
diameter = "1 d"
diameter_std = 0.1
diameter_truncation = 2.0
region_lo = [0.0, "0.5 d", 0.0]
spacing_factor = {spacing}
jitter = 0.5
velocity = [0.0, {inlet}, 0.0]
velocity_noise = {noise}
seed = {seed}

[particles.material]
density = 2500.0
youngs_modulus = 1.0e6
poisson_ratio = 0.23

[contact]
restitution = 0.2
friction = {friction}
rolling_friction = {rolling}

[time]
t_end = 1.0
impact_velocity = 1.0

[preparation]
trim_height = "8 d"
rest_kinetic_energy = 2e-9   # total (a few grains spin in place without rolling resistance)
rest_check_after = 0.08
packing_region_lo = [0.0, 0.0, 0.0]
packing_region_hi = ["10 d", "8 d", "6 d"]
bulk_margin = "2 d"

[output]
interval = 0
log_interval = 0.005
"""

COLLAPSE = """\
[scene]
name = "tiny_collapse_{kind}"
reference_diameter = 1e-3

[domain]
lo = [0.0, 0.0, 0.0]
hi = ["60 d", "12 d", "6 d"]

[particles]
generator = "file"
from = "{packing}"

[particles.material]
density = 2500.0
youngs_modulus = 1.0e6
poisson_ratio = 0.23

[contact]
restitution = 0.2
friction = 0.5

[neighbors]
skin = "0.12 d"

[[wall]]
name = "gate"
kind = "plate"
axis = "x"
position = "10 d"
open_time = 0.0

[time]
t_end = {t_end}
impact_velocity = 1.0

[runout]
flow_axis = "x"
up_axis = "y"
column_length = "10 d"
column_height = "8 d"
bin = "1 d"
threshold = "0.5 d"
stop_when_still = 0.1
still_after = 0.2

[output]
interval = 0
log_interval = 0.005
"""

PROTOCOLS = {
    "dense": dict(count=700, spacing=1.05, inlet=-0.5, noise=0.05, friction=0.5, rolling=0.0, seed=5),
    "loose": dict(count=700, spacing=1.05, inlet=0.0, noise=0.05, friction=2.0, rolling=1.0, seed=5),
}

DOMAIN_HI = (60e-3, 12e-3, 6e-3)  # the collapse domain of COLLAPSE (60 d x 12 d x 6 d)

# The pore fluid of the wet collapses (2 d cells, Syamlal-O'Brien drag) and the probes `base`
# (2 d up, 0.25 L_i behind the gate) and `mid` (5 d up); appended to COLLAPSE.
WET = """
[fluid]
cells = [30, 6, 3]
density = 1000.0
viscosity = {viscosity}

[coupling]
drag_law = "syamlal_obrien"

[[probe]]
name = "base"
position = ["7.5 d", "2 d", "3 d"]

[[probe]]
name = "mid"
position = ["7.5 d", "5 d", "3 d"]
"""

# An open top for the wet collapses: the face above the column is a pressure outlet (p' = 0 on
# it), so the probes read the excess pressure against the free water above rather than against
# the closed box's zero domain mean; the fluid the grains displace leaves through it.
OPEN_TOP = """
[fluid.boundary.y_hi]
kind = "outlet"
"""
