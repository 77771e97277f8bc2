// A validated scene: every value in SI units, defaults applied, derived
// values (DEM time step and the contact time it came from) computed.
// This header includes neither toml++ nor Kokkos: it is shared by host-only
// parsing code and by device code (nvcc cannot digest toml++).
#pragma once

#include <array>
#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "core/scene_error.hpp"

namespace shoal::core {

struct GrainMaterial {
  double density = 2500;
  double youngs_modulus = 1e7;
  double poisson_ratio = 0.23;
};

struct ParticleSpec {
  std::string generator = "lattice";  // "lattice" | "file"
  std::string from;                   // packing file for generator = "file"
  std::array<int, 3> tile{1, 1, 1};   // copies of the packing along each axis
  std::array<double, 3> tile_period{};  // shift between copies (the packing's periodic box)
  std::int64_t count = 0;             // lattice: as given; file: grains in the file x tiles
  std::array<double, 3> region_lo{}, region_hi{};
  double diameter = 0;           // mean diameter [m]
  double diameter_std = 0;       // relative standard deviation of the diameter
  double diameter_truncation = 2;  // truncation of the normal PSD, in standard deviations
  double spacing_factor = 1.05;  // lattice pitch / largest diameter
  double jitter = 0.02;          // random lattice offset, as a fraction of the mean diameter
  std::array<double, 3> velocity{};
  double velocity_noise = 0;  // standard deviation of a random velocity component [m/s]
  std::uint64_t seed = 1;
  bool fixed = false;  // grains never move (a porous matrix for flow through a fixed bed)
  GrainMaterial material;
  double min_diameter() const { return diameter * (1 - diameter_truncation * diameter_std); }
  double max_diameter() const { return diameter * (1 + diameter_truncation * diameter_std); }
};

struct ContactSpec {
  std::string model = "hertz_mindlin";  // "hertz_mindlin" | "linear"
  std::string damping = "exact";        // "exact" | "mfix" | "tsuji"
  double restitution = 0.2;
  double friction = 0.5;
  double rolling_friction = 0.0;
  double rolling_spin_limit = 0.0;  // (0, 1]: rolling torque <= this x I* |w_rel| / dt (0: off)
  std::string rolling_model = "constant";  // "constant" torque | elastic-plastic "spring"
  // Preparation aids held on after a packing is loaded: grain-grain friction aid_friction and
  // rolling resistance aid_rolling_friction until t = aids_until [s] (0: none), then the
  // values above. A loose packing made with aids then stands at rest (in a fluid: drained)
  // until its gate opens, instead of compacting as soon as it is loaded.
  double aids_until = 0;
  double aid_friction = 0;
  double aid_rolling_friction = 0;
  double linear_normal_stiffness = 0;  // [N/m], linear model
  double linear_stiffness_ratio = 2.0 / 7.0;
};

struct WallSpec {
  std::string name;
  std::string kind = "plane";  // "plane" (half-space) | "plate" (finite, two-sided rectangle)
  int axis = 0;                // 0, 1, 2
  int side = 1;                // plane: grains live on the +axis (1) or -axis (-1) side
  double position = 0;
  std::array<double, 3> lo{}, hi{};  // plate extent in the two other axes
  double youngs_modulus = 0, poisson_ratio = 0, restitution = 0, friction = 0;
  double open_time = std::numeric_limits<double>::infinity();  // gate schedule
  std::string open_mode = "remove";                            // "remove" | "move"
  std::array<double, 3> open_velocity{};
  bool is_gate() const { return open_time < std::numeric_limits<double>::infinity(); }
};

struct TimeSpec {
  double t_end = 0;
  double dt = 0;  // resolved DEM step
  bool dt_given = false;
  double dt_factor = 50;
  double impact_velocity = 1.0;
  bool force_dt = false;
  std::string integrator = "velocity_verlet";  // "velocity_verlet" | "euler"
  double stop_kinetic_energy = 0;              // stop when total KE [J] falls below (0: off)
  double stop_check_after = 0;                 // ... but not before this time
  // Derived
  double contact_time = 0;        // shortest contact time of any pair at impact_velocity
  std::string contact_time_pair;  // which pair set it
  double stability_limit = 0;     // largest dt accepted without force_dt
};

struct NeighborSpec {
  double skin = 0;                 // [m]
  std::int64_t sort_interval = 20;  // reorder particles by cell every this many rebuilds (0: never)
  std::string force_list = "auto";  // "auto" | "half" | "full"
};

/// Column preparation: settle, trim above a height, settle again, report the packing fraction.
struct PreparationSpec {
  bool enabled = false;
  double trim_height = 0;         // [m] along the gravity axis; grains with centres above are removed
  int axis = 1;                   // the gravity axis
  double rest_kinetic_energy = 0;  // [J] at rest below this
  double rest_check_after = 0;    // [s] no rest check before this (and as long again after the trim)
  std::array<double, 3> region_lo{}, region_hi{};  // for phi = sum V_p / V_region (centres inside)
  double bulk_margin = 0;         // [m] the bulk region is the packing region shrunk by this
};

/// Runout of a collapsing column, from the deposit (see dem::DepositProfile).
/// [parallel]: how a run under `mpirun -np N` splits its domain over the N processes.
struct ParallelSpec {
  /// Processes along x, y, z (their product must be N); all 0: "auto", every process a slab
  /// along the longest axis.
  std::array<int, 3> ranks{0, 0, 0};
  /// Cut planes move to even out the grain counts once max/mean grains per process exceeds this.
  double rebalance_threshold = 1.2;
  /// A pair of grains on two processes (one a ghost on the other's side): "both" processes
  /// evaluate it, each for its own grain (no forces sent back); "once": the owner of the grain
  /// with the smaller id evaluates it and sends the reaction to the other grain's owner.
  std::string boundary_pairs = "both";
};

struct RunoutSpec {
  bool enabled = false;
  int flow_axis = 0, up_axis = 1;
  double bin = 0;        // [m]
  double packing = 0.6;  // packing fraction of the deposit, to turn volume into thickness
  double threshold = 0;  // [m] thinnest deposit that still counts as the front
  int median_bins = 5;   // the front walks the thickness median-filtered over this many bins (1: raw)
  double origin = 0;     // [m] where runout is measured from (the back wall)
  double column_length = 0, column_height = 0;  // L_i, H_i [m]
  double stop_when_still = 0;  // [s] stop once front and height have not moved for this long (0: off)
  double still_after = 0;      // [s] ... but not before this time
  double still_front_tolerance = 0;  // [m] how far the front may move and still count as still (default 2 bins)
};

/// [fluid]: the volume-averaged Navier-Stokes solver on a Cartesian grid over the domain
/// (cfd::FluidSolver). A scene with [fluid] and no [particles] runs the fluid alone.
struct FluidFaceSpec {
  std::string kind = "wall";  // wall | slip | inflow | outlet | periodic
  std::array<double, 3> velocity{};
};
struct FluidSpec {
  bool enabled = false;
  std::array<int, 3> cells{};
  double density = 1000.0, viscosity = 1.0e-3;
  std::array<FluidFaceSpec, 6> faces{};  // x_lo, x_hi, y_lo, y_hi, z_lo, z_hi
  std::array<double, 3> body_acceleration{};
  std::string limiter = "van_leer";
  double cfl = 0.5, viscous_number = 0.4, max_dt = 0;
  double pressure_tolerance = 1e-8;
  int pressure_max_iterations = 200;
  std::string pressure_solver = "multigrid";  // multigrid | jacobi | hypre_pfmg | hypre_smg
  std::string initial = "rest";    // rest | taylor_green
  double steady_rate = 0;          // stop once max |du/dt| falls below this [m/s^2] (0: off)
  double field_interval = 0;       // between fields_*.h5 frames [s] (0: first and last only)
};

/// [coupling]: CFD-DEM coupling, for a scene with both [particles] and [fluid].
struct CouplingSpec {
  bool enabled = false;
  std::string drag_law = "syamlal_obrien";  // syamlal_obrien | wen_yu | gidaspow | di_felice | bvk | stokes
  double kernel_width = 1.0;                // transfer kernel half-width in cells
  double min_fluid_fraction = 0.25;
  bool two_way = true;
  std::string drag_update = "semi_implicit";  // semi_implicit | explicit (for the stability map)
  double fluid_dt = 0;   // largest fluid step [s] (0: the fluid's own CFL/viscous limit)
  int max_subcycles = 1000;
  double particle_cfl = 0.1;
  double relaxation_cfl = 0.1;
  bool conserve_momentum = true;  // take the exchange's leftover back from both phases each fluid step  // two-way: a fluid step is at most this many particle relaxation times  // a fluid step moves no grain further than this many (smallest) cells
};

/// [[probe]]: a point where the fluid is sampled at every log row (probes.csv, summary.json).
struct ProbeSpec {
  std::string name;
  std::array<double, 3> position{};
};

/// [coarse_grain]: continuum fields on RVE bins at output times (analysis::CoarseGrainer).
struct CoarseGrainSpec {
  bool enabled = false;
  std::array<int, 3> bins{1, 1, 1};  // from `bins` or from the cubic bin size `bin`
  double interval = 0;               // between cg_*.h5 frames [s]
  bool kinetic = false;              // add the kinetic stress to the contact stress
  double alpha = 1.232;              // K = I_v + alpha I^2 (the study's alpha)
  double min_grains = 3;             // bins with fewer grains are left blank
};

/// [shear_cell]: plane shear between two rough walls made of grains; the top wall is held at
/// a pressure and driven along flow_axis (periodic flow and vorticity axes).
struct ShearCellSpec {
  bool enabled = false;
  int flow_axis = 0, gradient_axis = 1;
  double wall_thickness = 0;   // grains with centres this close to the packing's bottom/top are wall grains [m]
  double pressure = 0;         // [Pa] on the top wall
  double inertial_number = 0;  // imposed: wall speed U = I H sqrt(P/rho_s)/d at the start of shearing
  double viscous_number = 0;   // imposed instead (wet): U = I_v H P / mu_f
  double compress_time = 0;    // [s] the top wall settles at the pressure before shearing starts
  double steady_strain = 1.0;  // averages start at this shear strain U t / H
  double core_margin = 0;      // [m] the sheared core keeps this far from either wall's grains
  double plate_mass_factor = 1.0;  // servo mass / mass of the top wall's grains
  // > 0: the grains move through a liquid of this viscosity [Pa s] whose velocity is the affine
  // shear profile between the walls (Trulsson et al. 2012): Stokes drag 3 pi mu_f d (U(y) - v)
  // on each free grain, no fluid solve, no pore pressure. Instead of a [fluid].
  double affine_fluid_viscosity = 0;
};

/// [permeability]: Darcy permeability of a fixed bed from the excess-pressure difference between
/// two [[probe]]s along the flow axis and the inflow face's (superficial) velocity.
struct PermeabilitySpec {
  bool enabled = false;
  std::string lower, upper;  // probe names, lower upstream
  int axis = 1;
};

/// [triaxial]: a specimen between the six domain walls; the three walls on the high sides are
/// servo-controlled. Isotropic stages hold each mean stress in turn (loading, then unloading);
/// a drained shear stage then moves the axial wall at a constant strain rate at constant
/// lateral stress (poromechanics: the compressibility E and dilation strength beta).
struct TriaxialSpec {
  bool enabled = false;
  int axis = 1;                       // axial (loading) axis
  std::vector<double> stresses;       // [Pa] isotropic stages; the first loads, the others unload
  double stage_time = 0;              // [s] per isotropic stage
  double servo_rate = 5;              // [1/s] wall speed = rate x length x relative stress error (capped at 1)
  double compaction_rate = 0;         // [1/s] inward strain rate while a wall feels < 10% of its target (0: servo_rate)
  bool servo_both = false;            // "both": both walls of an axis move, symmetrically, on their mean stress
  double shear_rate = 0;              // [1/s] axial strain rate of the shear stage (0: none)
  double shear_strain = 0.05;         // axial strain of the shear stage
  double shear_confinement = 0;       // [Pa] lateral stress while shearing (default: the last stage's)
  // Specimen preparation: grain-grain friction and rolling resistance while the first stage
  // compacts the specimen (from a lattice gas); the [contact] values replace them once it holds
  // its stress, and the stage is held again before the strains' reference is taken.
  bool preparation = false;
  double preparation_friction = 0, preparation_rolling_friction = 0;
  // [Pa] the isotropic stress the aided specimen is held at before the aids come off (0: the
  // first stage's); the specimen is then compacted to the first stage with the [contact] values.
  double preparation_stress = 0;
};

struct OutputSpec {
  double interval = 0;      // between particle frames [s] (0: first and last only)
  double log_interval = 0;  // between timeseries rows [s]
  bool particles = true;
  std::string progress = "auto";  // "auto" | "always" | "never"
};

struct Scene {
  std::string file;
  std::string name;
  std::optional<double> reference_diameter;
  std::array<double, 3> lo{}, hi{};
  std::array<bool, 3> periodic{};
  std::array<double, 3> gravity{0, -9.81, 0};
  bool domain_walls = true;
  ParticleSpec particles;
  ContactSpec contact;
  WallSpec wall_defaults;
  std::vector<WallSpec> walls;  // domain walls (non-periodic faces) first, then [[wall]] entries
  TimeSpec time;
  NeighborSpec neighbors;
  OutputSpec output;
  PreparationSpec preparation;
  RunoutSpec runout;
  ParallelSpec parallel;
  FluidSpec fluid;
  CouplingSpec coupling;
  std::vector<ProbeSpec> probes;
  CoarseGrainSpec coarse_grain;
  ShearCellSpec shear_cell;
  PermeabilitySpec permeability;
  TriaxialSpec triaxial;
  bool has_particles = true;  // false: a fluid-only scene
  std::string resolved_toml;  // scene.resolved.toml content

  /// The axis most aligned with gravity (-1 without gravity).
  int gravity_axis() const {
    int axis = -1;
    double largest = 0;
    for (int a = 0; a < 3; ++a) {
      const double g = gravity[static_cast<std::size_t>(a)];
      if ((g < 0 ? -g : g) > largest) {
        largest = g < 0 ? -g : g;
        axis = a;
      }
    }
    return axis;
  }

  double domain_volume() const {
    return (hi[0] - lo[0]) * (hi[1] - lo[1]) * (hi[2] - lo[2]);
  }
};

/// Reads, validates and resolves a scene. Throws SceneError (exit status 2).
Scene load_scene(const std::string& file, const std::vector<std::string>& overrides = {});
/// The same from scene text (tests), `label` standing for the file name.
Scene load_scene_text(const std::string& text, const std::string& label,
                      const std::vector<std::string>& overrides = {});

}  // namespace shoal::core
