#include "core/scene.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>

#include "cfd/hypre_poisson.hpp"
#include "core/scene_reader.hpp"
#include "dem/scene_checks.hpp"
#include "io/hdf5_io.hpp"

namespace shoal::core {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

int axis_index(Section& s, const std::string& key) {
  const std::string a = s.string(key, std::nullopt, {"x", "y", "z"});
  return a == "x" ? 0 : (a == "y" ? 1 : 2);
}

void read_wall_material(Section& s, WallSpec& w, const WallSpec& defaults) {
  w.youngs_modulus = s.real("youngs_modulus", defaults.youngs_modulus, Range::positive());
  w.poisson_ratio = s.real("poisson_ratio", defaults.poisson_ratio, Range{-1.0, 0.5, true, true});
  w.restitution = s.real("restitution", defaults.restitution, Range::left_open(0, 1));
  w.friction = s.real("friction", defaults.friction, Range::non_negative());
}

/// Diameters of the grains in a packing file (the time step depends on the smallest,
/// the neighbour skin on the largest, deposit bins on the mean); `count` gets its grains.
struct FileDiameters {
  double min = 0, mean = 0, max = 0;
};
FileDiameters diameters_in_file(Section& particles, const std::string& path, std::int64_t& count) {
  io::ParticleFrame frame;
  try {
    frame = io::read_particle_frame(path);
  } catch (const std::exception& e) {
    particles.fail("from", std::string("cannot read packing file: ") + e.what());
  }
  for (const auto& f : frame.reals)
    if (f.name == "radius") {
      if (f.data.empty()) particles.fail("from", "packing file " + path + " holds no particles");
      count = static_cast<std::int64_t>(f.data.size());
      FileDiameters d;
      d.min = 2.0 * *std::min_element(f.data.begin(), f.data.end());
      d.max = 2.0 * *std::max_element(f.data.begin(), f.data.end());
      double sum = 0;
      for (double r : f.data) sum += 2.0 * r;
      d.mean = sum / static_cast<double>(f.data.size());
      return d;
    }
  particles.fail("from", "packing file " + path + " has no /radius dataset");
}

/// Grain diameters that later sections' checks and defaults derive from.
struct GrainSizes {
  double min = 0;                  // the smallest: the time step
  double file_mean = 0, file_max = 0;  // of a packing file's grains
  /// Mean diameter: deposit bins, thresholds, the bulk margin.
  double mean(const ParticleSpec& p) const { return p.generator == "file" ? file_mean : p.diameter; }
  /// Largest diameter: the neighbour skin.
  double largest(const ParticleSpec& p) const { return p.generator == "file" ? file_max : p.max_diameter(); }
};

void parse_scene(Section& root, SceneReader& reader, Scene& sc, const std::string& file) {
  Section scene = root.table("scene");
  sc.name = scene.string("name", std::filesystem::path(file).stem().string());
  scene.string("description", std::string());
  if (scene.has("reference_diameter")) {
    sc.reference_diameter = scene.real("reference_diameter", std::nullopt, Range::positive());
    reader.set_reference_diameter(*sc.reference_diameter);
  }
}

void parse_domain(Section& root, Scene& sc) {
  Section domain = root.table("domain");
  sc.lo = domain.vec3("lo", std::nullopt, true);
  sc.hi = domain.vec3("hi", std::nullopt, true);
  for (int a = 0; a < 3; ++a)
    if (!(sc.hi[static_cast<std::size_t>(a)] > sc.lo[static_cast<std::size_t>(a)]))
      domain.fail("hi", "the domain box has no volume: hi must exceed lo in every axis (axis " +
                            std::string(1, "xyz"[a]) + ")");
  sc.periodic = domain.bool3("periodic", {false, false, false});
  sc.gravity = domain.vec3("gravity", std::array<double, 3>{0, -9.81, 0});
  sc.domain_walls = domain.boolean("walls", true);
}

GrainSizes parse_particles(Section& root, Scene& sc, const std::string& file) {
  Section particles = root.table("particles");
  ParticleSpec& p = sc.particles;
  GrainSizes sizes;
  p.generator = particles.string("generator", std::string("lattice"), {"lattice", "file"});
  Section material = particles.table("material");
  p.material.density = material.real("density", 2500.0, Range::positive());
  p.material.youngs_modulus = material.real("youngs_modulus", std::nullopt, Range::positive());
  p.material.poisson_ratio = material.real("poisson_ratio", 0.23, Range{-1.0, 0.5, true, true});
  p.velocity = particles.vec3("velocity", std::array<double, 3>{0, 0, 0});
  p.velocity_noise = particles.real("velocity_noise", 0.0, Range::non_negative());
  p.seed = static_cast<std::uint64_t>(particles.integer("seed", 1, Range::non_negative()));
  p.fixed = particles.boolean("fixed", false);
  if (p.generator == "file") {
    std::string from = particles.string("from", std::nullopt);
    std::filesystem::path fp(from);
    if (fp.is_relative()) fp = std::filesystem::path(file).parent_path() / fp;
    p.from = fp.string();
    std::int64_t in_file = 0;
    const FileDiameters fd = diameters_in_file(particles, p.from, in_file);
    sizes.min = fd.min;
    sizes.file_mean = fd.mean;
    sizes.file_max = fd.max;
    const auto tile = particles.vec3("tile", std::array<double, 3>{1, 1, 1}, false, Range::closed(1, 1e4));
    bool tiled = false;
    for (std::size_t a = 0; a < 3; ++a) {
      if (tile[a] != std::floor(tile[a]))
        particles.fail("tile", "expected whole numbers of copies, e.g. [10, 1, 10]");
      p.tile[a] = static_cast<int>(tile[a]);
      tiled = tiled || p.tile[a] > 1;
    }
    if (tiled || particles.has("tile_period"))
      p.tile_period = particles.vec3("tile_period", std::nullopt, true, Range::positive());
    p.count = in_file * p.tile[0] * p.tile[1] * p.tile[2];
  } else {
    p.diameter = particles.length("diameter", std::nullopt, Range::positive());
    p.diameter_std = particles.real("diameter_std", 0.0, Range::closed(0, 0.3));
    p.diameter_truncation = particles.real("diameter_truncation", 2.0, Range::positive());
    if (p.min_diameter() <= 0)
      particles.fail("diameter_truncation", "diameter_std * diameter_truncation must be below 1");
    p.region_lo = particles.vec3("region_lo", sc.lo, true);
    p.region_hi = particles.vec3("region_hi", sc.hi, true);
    for (int a = 0; a < 3; ++a) {
      const auto ua = static_cast<std::size_t>(a);
      if (!(p.region_hi[ua] > p.region_lo[ua]))
        particles.fail("region_hi", "the particle region has no volume (axis " +
                                        std::string(1, "xyz"[a]) + ")");
      if (p.region_lo[ua] < sc.lo[ua] || p.region_hi[ua] > sc.hi[ua])
        particles.fail("region_hi", "the particle region must lie inside the domain");
    }
    p.spacing_factor = particles.real("spacing_factor", 1.05, Range::closed(1.0, 10.0));
    p.jitter = particles.real("jitter", 0.02, Range::closed(0.0, 0.5));
    p.count = particles.integer("count", std::nullopt, Range::non_negative());
    if (const long capacity = dem::lattice_capacity(p); p.count > capacity)
      particles.fail("count", std::to_string(p.count) + " grains do not fit the region: its lattice of pitch " +
                                  std::to_string(p.spacing_factor * p.max_diameter()) + " m holds at most " +
                                  std::to_string(capacity) +
                                  " (enlarge particles.region_lo/hi or lower particles.spacing_factor)");
    sizes.min = p.min_diameter();
  }
  return sizes;
}

void parse_contact(Section& root, Scene& sc) {
  Section contact = root.table("contact");
  ContactSpec& c = sc.contact;
  c.model = contact.string("model", std::string("hertz_mindlin"), {"hertz_mindlin", "linear"});
  c.damping = contact.string("damping", std::string("exact"), {"exact", "mfix", "tsuji"});
  c.restitution = contact.real("restitution", 0.2, Range::left_open(0, 1));
  c.friction = contact.real("friction", 0.5, Range::non_negative());
  c.rolling_friction = contact.real("rolling_friction", 0.0, Range::non_negative());
  c.rolling_spin_limit = contact.real("rolling_spin_limit", 0.0, Range::closed(0.0, 1.0));
  c.rolling_model = contact.string("rolling_model", std::string("constant"), {"constant", "spring"});
  if (c.rolling_model == "spring" && c.rolling_spin_limit > 0)
    contact.fail("rolling_spin_limit", "applies to the constant rolling torque only; remove it or set "
                 "contact.rolling_model = \"constant\"");
  c.aids_until = contact.real("aids_until", 0.0, Range::non_negative());
  if (c.aids_until > 0) {
    c.aid_friction = contact.real("aid_friction", c.friction, Range::non_negative());
    c.aid_rolling_friction = contact.real("aid_rolling_friction", 0.0, Range::non_negative());
  } else {
    for (const char* key : {"aid_friction", "aid_rolling_friction"})
      if (contact.has(key)) contact.fail(key, "applies only with contact.aids_until > 0 (the time the aids come off)");
  }
  if (c.model == "linear") {
    c.linear_normal_stiffness = contact.real("normal_stiffness", std::nullopt, Range::positive());
    c.linear_stiffness_ratio = contact.real("stiffness_ratio", 2.0 / 7.0, Range::positive());
  }
}

/// [walls] (defaults for the domain walls and for every [[wall]]), the domain walls, [[wall]].
void parse_walls(Section& root, Scene& sc) {
  Section walls = root.table("walls");
  WallSpec grain_defaults;
  grain_defaults.youngs_modulus = sc.particles.material.youngs_modulus;
  grain_defaults.poisson_ratio = sc.particles.material.poisson_ratio;
  grain_defaults.restitution = sc.contact.restitution;
  grain_defaults.friction = sc.contact.friction;
  read_wall_material(walls, sc.wall_defaults, grain_defaults);

  if (sc.domain_walls) {
    static const char* face_names[3][2] = {{"x_lo", "x_hi"}, {"y_lo", "y_hi"}, {"z_lo", "z_hi"}};
    for (int a = 0; a < 3; ++a) {
      if (sc.periodic[static_cast<std::size_t>(a)]) continue;
      for (int s = 0; s < 2; ++s) {
        WallSpec w = sc.wall_defaults;
        w.name = face_names[a][s];
        w.kind = "plane";
        w.axis = a;
        w.side = s == 0 ? 1 : -1;
        w.position = s == 0 ? sc.lo[static_cast<std::size_t>(a)] : sc.hi[static_cast<std::size_t>(a)];
        sc.walls.push_back(w);
      }
    }
  }
  for (Section& ws : root.tables("wall")) {
    WallSpec w;
    w.name = ws.string("name", std::nullopt);
    for (const auto& other : sc.walls)
      if (other.name == w.name) ws.fail("name", "a wall named '" + w.name + "' already exists");
    w.kind = ws.string("kind", std::string("plane"), {"plane", "plate"});
    w.axis = axis_index(ws, "axis");
    w.position = ws.length("position", std::nullopt);
    if (w.kind == "plane") {
      w.side = static_cast<int>(ws.integer("side", 1, Range::closed(-1, 1)));
      if (w.side == 0) ws.fail("side", "expected 1 (grains on the +axis side) or -1");
    } else {
      w.lo = ws.vec3("lo", sc.lo, true);
      w.hi = ws.vec3("hi", sc.hi, true);
    }
    read_wall_material(ws, w, sc.wall_defaults);
    w.open_time = ws.real("open_time", kInf, Range::non_negative());
    if (ws.has("open_time")) {
      w.open_mode = ws.string("open_mode", std::string("remove"), {"remove", "move"});
      if (w.open_mode == "move") w.open_velocity = ws.vec3("open_velocity", std::nullopt);
    }
    sc.walls.push_back(w);
  }
}

/// [time] of a particle run: the DEM time step from the smallest grain's contact time.
void parse_time(Section& root, Scene& sc, const GrainSizes& sizes) {
  Section time = root.table("time");
  TimeSpec& t = sc.time;
  t.t_end = time.real("t_end", std::nullopt, Range::positive());
  t.dt_factor = time.real("dt_factor", 50.0, Range::closed(dem::kMinStepsPerContact, 1e6));
  t.impact_velocity = time.real("impact_velocity", 1.0, Range::positive());
  t.force_dt = time.boolean("force_dt", false);
  t.integrator = time.string("integrator", std::string("velocity_verlet"), {"velocity_verlet", "euler"});
  t.stop_kinetic_energy = time.real("stop_kinetic_energy", 0.0, Range::non_negative());
  t.stop_check_after = time.real("stop_check_after", 0.0, Range::non_negative());
  if (time.has("dt")) {
    t.dt = time.real("dt", std::nullopt, Range::positive());
    t.dt_given = true;
  }
  if (const std::string why = dem::resolve_time_step(sc, sizes.min); !why.empty()) time.fail("dt", why);
  if (!t.dt_given) time.real("dt", t.dt, Range::positive());  // record the derived step
}

void parse_neighbors(Section& root, Scene& sc, const GrainSizes& sizes) {
  Section nb = root.table("neighbors");
  sc.neighbors.skin = nb.length("skin", 0.1 * sizes.largest(sc.particles), Range::positive());
  sc.neighbors.sort_interval = nb.integer("sort_interval", 20, Range::non_negative());
  sc.neighbors.force_list = nb.string("force_list", std::string("auto"), {"auto", "half", "full"});
}

/// [preparation] (optional): settle, trim, settle again.
void parse_preparation(Section& root, Scene& sc, const GrainSizes& sizes) {
  if (!root.has("preparation")) return;
  Section prep = root.table("preparation");
  PreparationSpec& ps = sc.preparation;
  ps.enabled = true;
  const int g_axis = sc.gravity_axis();
  if (g_axis < 0) prep.fail("", "a preparation needs gravity (domain.gravity is zero)");
  if (sc.gravity[static_cast<std::size_t>(g_axis)] > 0)
    prep.fail("", "a preparation expects gravity to point down its axis (negative component)");
  ps.axis = g_axis;
  ps.trim_height = prep.length("trim_height", std::nullopt);
  ps.rest_kinetic_energy = prep.real("rest_kinetic_energy", std::nullopt, Range::positive());
  ps.rest_check_after = prep.real("rest_check_after", 0.0, Range::non_negative());
  ps.region_lo = prep.vec3("packing_region_lo", std::nullopt, true);
  ps.region_hi = prep.vec3("packing_region_hi", std::nullopt, true);
  for (std::size_t a = 0; a < 3; ++a)
    if (!(ps.region_hi[a] > ps.region_lo[a]))
      prep.fail("packing_region_hi", "the packing region has no volume (axis " + std::string(1, "xyz"[a]) + ")");
  ps.bulk_margin = prep.length("bulk_margin", 5 * sizes.mean(sc.particles), Range::non_negative());
  for (std::size_t a = 0; a < 3; ++a)
    if (!(ps.region_hi[a] - ps.region_lo[a] > 2 * ps.bulk_margin))
      prep.fail("bulk_margin", "the bulk region (packing region shrunk by bulk_margin) has no volume");
}

/// [runout] (optional): front and height of the deposit.
void parse_runout(Section& root, Scene& sc, const GrainSizes& sizes) {
  if (!root.has("runout")) return;
  Section ro = root.table("runout");
  RunoutSpec& rs = sc.runout;
  rs.enabled = true;
  rs.flow_axis = axis_index(ro, "flow_axis");
  rs.up_axis = axis_index(ro, "up_axis");
  if (rs.up_axis == rs.flow_axis) ro.fail("up_axis", "must differ from runout.flow_axis");
  const double d_mean = sizes.mean(sc.particles);
  rs.bin = ro.length("bin", d_mean, Range::positive());
  rs.packing = ro.real("packing", 0.6, Range::left_open(0, 0.75));
  rs.threshold = ro.length("threshold", 0.5 * d_mean, Range::positive());
  rs.median_bins = static_cast<int>(ro.integer("median_bins", 5, Range::closed(1, 101)));
  if (rs.median_bins % 2 == 0) ro.fail("median_bins", "must be odd (a window centred on each bin)");
  rs.origin = ro.length("origin", sc.lo[static_cast<std::size_t>(rs.flow_axis)]);
  rs.column_length = ro.length("column_length", std::nullopt, Range::positive());
  rs.column_height = ro.length("column_height", std::nullopt, Range::positive());
  rs.stop_when_still = ro.real("stop_when_still", 0.0, Range::non_negative());
  rs.still_after = ro.real("still_after", 0.0, Range::non_negative());
  rs.still_front_tolerance = ro.length("still_front_tolerance", 2.0 * rs.bin, Range::positive());
}

/// [fluid] (optional) and its [fluid.boundary.*] faces.
void parse_fluid(Section& root, Scene& sc) {
  if (!root.has("fluid")) return;
  Section fl = root.table("fluid");
  FluidSpec& f = sc.fluid;
  f.enabled = true;
  const auto cells = fl.vec3("cells", std::nullopt, false, Range::positive());
  for (int a = 0; a < 3; ++a) {
    f.cells[static_cast<std::size_t>(a)] = static_cast<int>(std::lround(cells[static_cast<std::size_t>(a)]));
    if (std::fabs(cells[static_cast<std::size_t>(a)] - f.cells[static_cast<std::size_t>(a)]) > 1e-9)
      fl.fail("cells", "cell counts must be whole numbers");
  }
  f.density = fl.real("density", 1000.0, Range::positive());
  f.viscosity = fl.real("viscosity", 1.0e-3, Range::non_negative());
  f.body_acceleration = fl.vec3("body_acceleration", std::array<double, 3>{0, 0, 0});
  f.limiter = fl.string("limiter", std::string("van_leer"),
                        {"van_leer", "minmod", "monotonized_central", "none", "first_order"});
  f.cfl = fl.real("cfl", 0.5, Range::left_open(0, 1));
  f.viscous_number = fl.real("viscous_number", 0.4, Range::left_open(0, 0.5));
  f.max_dt = fl.real("max_dt", 0.0, Range::non_negative());
  f.pressure_tolerance = fl.real("pressure_tolerance", 1e-8, Range::left_open(0, 1e-2));
  f.pressure_max_iterations = static_cast<int>(fl.integer("pressure_max_iterations", 200, Range::closed(1, 100000)));
  f.pressure_solver = fl.string("pressure_solver", std::string("multigrid"), {"multigrid", "jacobi", "hypre_pfmg", "hypre_smg"});
  if (f.pressure_solver.rfind("hypre", 0) == 0 && !cfd::hypre_available())
    fl.fail("pressure_solver", "this build has no hypre (it needs MPI and Debian's libhypre-dev at configure time): "
                               "use \"multigrid\"");
  if (f.pressure_solver == "hypre_smg" && (sc.periodic[0] || sc.periodic[1] || sc.periodic[2]))
    fl.fail("pressure_solver", "hypre_smg does not converge with periodic axes: use \"hypre_pfmg\" or \"multigrid\"");
  f.initial = fl.string("initial", std::string("rest"), {"rest", "taylor_green"});
  f.steady_rate = fl.real("steady_rate", 0.0, Range::non_negative());
  f.field_interval = fl.real("field_interval", 0.0, Range::non_negative());
  Section bnd = fl.table("boundary");
  static const char* face_names[6] = {"x_lo", "x_hi", "y_lo", "y_hi", "z_lo", "z_hi"};
  for (int face = 0; face < 6; ++face) {
    const int axis = face / 2;
    FluidFaceSpec& fs = f.faces[static_cast<std::size_t>(face)];
    const bool periodic = sc.periodic[static_cast<std::size_t>(axis)];
    Section fsec = bnd.table(face_names[face]);
    fs.kind = fsec.string("kind", std::string(periodic ? "periodic" : "wall"),
                          {"wall", "slip", "inflow", "outlet", "periodic"});
    if ((fs.kind == "periodic") != periodic)
      fsec.fail("kind", std::string("periodic fluid faces go with domain.periodic (axis ") + "xyz"[axis] + ")");
    fs.velocity = fsec.vec3("velocity", std::array<double, 3>{0, 0, 0});
    const int n = f.cells[static_cast<std::size_t>(axis)];
    if (periodic && n > 1 && n % 2)
      fl.fail("cells", std::string("a periodic axis needs an even cell count (axis ") + "xyz"[axis] + ")");
    if (!periodic && n < 2)
      fl.fail("cells", std::string("a bounded axis needs at least two cells (axis ") + "xyz"[axis] + ")");
  }
}

/// [coupling]: only with both phases.
void parse_coupling(Section& root, Scene& sc) {
  if (sc.has_particles && sc.fluid.enabled) {
    Section cp = root.table("coupling");
    CouplingSpec& c = sc.coupling;
    c.enabled = true;
    c.drag_law = cp.string("drag_law", std::string("syamlal_obrien"),
                           {"syamlal_obrien", "wen_yu", "gidaspow", "di_felice", "bvk", "stokes"});
    c.kernel_width = cp.real("kernel_width", 1.0, Range::closed(1.0, 3.5));
    c.min_fluid_fraction = cp.real("min_fluid_fraction", 0.25, Range::left_open(0.0, 1.0));
    c.two_way = cp.boolean("two_way", true);
    c.drag_update = cp.string("drag_update", std::string("semi_implicit"), {"semi_implicit", "explicit"});
    c.fluid_dt = cp.real("fluid_dt", 0.0, Range::non_negative());
    c.max_subcycles = static_cast<int>(cp.integer("max_subcycles", 1000, Range::closed(1, 1000000)));
    c.particle_cfl = cp.real("particle_cfl", 0.1, Range::left_open(0.0, 1.0));
    c.relaxation_cfl = cp.real("relaxation_cfl", 0.1, Range::positive());
    c.conserve_momentum = cp.boolean("conserve_momentum", true);
  } else if (root.has("coupling")) {
    root.table("coupling").fail("", "[coupling] needs both [particles] and [fluid]");
  }
}

/// [coarse_grain] (optional): RVE fields at output times.
void parse_coarse_grain(Section& root, Scene& sc) {
  if (!(sc.has_particles && root.has("coarse_grain"))) return;
  Section cg = root.table("coarse_grain");
  CoarseGrainSpec& c = sc.coarse_grain;
  c.enabled = true;
  if (cg.has("bins") == cg.has("bin")) cg.fail("", "give either bins = [nx, ny, nz] or a cubic bin size bin");
  const double largest = sc.particles.max_diameter();
  if (cg.has("bins")) {
    const auto b = cg.vec3("bins", std::nullopt, false, Range::positive());
    for (std::size_t a = 0; a < 3; ++a) {
      c.bins[a] = static_cast<int>(std::lround(b[a]));
      if (std::fabs(b[a] - c.bins[a]) > 1e-9) cg.fail("bins", "bin counts must be whole numbers");
    }
  } else {
    const double size = cg.length("bin", std::nullopt, Range::positive());
    for (std::size_t a = 0; a < 3; ++a)
      c.bins[a] = std::max(1, static_cast<int>(std::lround((sc.hi[a] - sc.lo[a]) / size)));
  }
  for (std::size_t a = 0; a < 3; ++a)
    if (largest > 0 && (sc.hi[a] - sc.lo[a]) / c.bins[a] < largest)
      cg.fail(cg.has("bins") ? "bins" : "bin", std::string("bins must be at least one grain diameter wide (axis ") +
                                                   "xyz"[a] + "); RVEs of 3-5 d are usual");
  c.interval = cg.has("interval") ? cg.real("interval", std::nullopt, Range::positive()) : -1.0;  // -1: output.interval
  c.kinetic = cg.boolean("kinetic", false);
  c.alpha = cg.real("alpha", 1.232, Range::positive());
  c.min_grains = cg.real("min_grains", 3.0, Range::positive());
}

/// [shear_cell] (optional).
void parse_shear_cell(Section& root, Scene& sc) {
  if (!(sc.has_particles && root.has("shear_cell"))) return;
  Section sh = root.table("shear_cell");
  ShearCellSpec& c = sc.shear_cell;
  c.enabled = true;
  c.flow_axis = sh.has("flow_axis") ? axis_index(sh, "flow_axis") : 0;
  c.gradient_axis = sh.has("gradient_axis") ? axis_index(sh, "gradient_axis") : 1;
  if (c.flow_axis == c.gradient_axis) sh.fail("gradient_axis", "must differ from shear_cell.flow_axis");
  const int vorticity = 3 - c.flow_axis - c.gradient_axis;
  if (!sc.periodic[std::size_t(c.flow_axis)] || !sc.periodic[std::size_t(vorticity)])
    sh.fail("", "a shear cell needs periodic flow and vorticity axes (domain.periodic)");
  c.wall_thickness = sh.length("wall_thickness", std::nullopt, Range::positive());
  c.pressure = sh.real("pressure", std::nullopt, Range::positive());
  c.inertial_number = sh.real("inertial_number", 0.0, Range::non_negative());
  c.viscous_number = sh.real("viscous_number", 0.0, Range::non_negative());
  if ((c.inertial_number > 0) == (c.viscous_number > 0)) sh.fail("", "impose one of inertial_number or viscous_number");
  c.affine_fluid_viscosity = sh.real("affine_fluid_viscosity", 0.0, Range::non_negative());
  if (c.affine_fluid_viscosity > 0 && sc.fluid.enabled)
    sh.fail("affine_fluid_viscosity", "an affine liquid replaces the [fluid]: give one or the other");
  if (c.viscous_number > 0 && !sc.fluid.enabled && !(c.affine_fluid_viscosity > 0))
    sh.fail("viscous_number", "a viscous number needs a [fluid] or shear_cell.affine_fluid_viscosity");
  c.compress_time = sh.real("compress_time", 0.0, Range::non_negative());
  c.steady_strain = sh.real("steady_strain", 1.0, Range::non_negative());
  c.core_margin = sh.length("core_margin", 0.0, Range::non_negative());
  c.plate_mass_factor = sh.real("plate_mass_factor", 1.0, Range::positive());
}

/// [[probe]]: fluid sampling points.
void parse_probes(Section& root, Scene& sc) {
  for (Section& ps : root.tables("probe")) {
    ProbeSpec pr;
    pr.name = ps.string("name", std::nullopt);
    if (pr.name.empty() || pr.name.find_first_of(", \"\n") != std::string::npos)
      ps.fail("name", "expected a non-empty name without commas, quotes or spaces (it names a CSV column)");
    for (const auto& other : sc.probes)
      if (other.name == pr.name) ps.fail("name", "a probe named '" + pr.name + "' already exists");
    pr.position = ps.vec3("position", std::nullopt, true);
    for (int a = 0; a < 3; ++a) {
      const auto ua = static_cast<std::size_t>(a);
      if (pr.position[ua] < sc.lo[ua] || pr.position[ua] > sc.hi[ua])
        ps.fail("position", "the probe must lie inside the domain");
    }
    if (!sc.coupling.enabled && !sc.coarse_grain.enabled)
      ps.fail("", "[[probe]] samples the fluid of a CFD-DEM scene or the [coarse_grain] fields: it needs [fluid] or "
                  "[coarse_grain]");
    sc.probes.push_back(pr);
  }
}

/// [triaxial] (optional).
void parse_triaxial(Section& root, Scene& sc) {
  if (!(sc.has_particles && root.has("triaxial"))) return;
  Section tx = root.table("triaxial");
  TriaxialSpec& t = sc.triaxial;
  t.enabled = true;
  if (sc.contact.aids_until > 0)
    tx.fail("", "a triaxial test has its own preparation aids ([triaxial] preparation_*); remove contact.aids_until");
  t.axis = tx.has("axis") ? axis_index(tx, "axis") : 1;
  for (int a = 0; a < 3; ++a)
    if (sc.periodic[std::size_t(a)]) tx.fail("", "a triaxial specimen needs walls on every side (no periodic axis)");
  if (!sc.domain_walls) tx.fail("", "a triaxial specimen needs the domain walls (domain.walls = true)");
  t.stresses = tx.reals("stresses", Range::positive());
  t.stage_time = tx.real("stage_time", std::nullopt, Range::positive());
  t.servo_rate = tx.real("servo_rate", 5.0, Range::positive());
  t.compaction_rate = tx.real("compaction_rate", 0.0, Range::non_negative());
  t.servo_both = tx.string("servo_walls", std::string("high"), {"high", "both"}) == "both";
  t.shear_rate = tx.real("shear_rate", 0.0, Range::non_negative());
  t.shear_strain = tx.real("shear_strain", 0.05, Range::left_open(0, 0.5));
  t.shear_confinement = tx.real("shear_confinement", t.stresses.back(), Range::positive());
  t.preparation = tx.has("preparation_friction") || tx.has("preparation_rolling_friction");
  t.preparation_friction = tx.real("preparation_friction", sc.contact.friction, Range::non_negative());
  t.preparation_rolling_friction =
      tx.real("preparation_rolling_friction", sc.contact.rolling_friction, Range::non_negative());
  if (tx.has("preparation_stress")) {
    if (!t.preparation)
      tx.fail("preparation_stress", "needs preparation aids (preparation_friction or preparation_rolling_friction)");
    t.preparation_stress = tx.real("preparation_stress", std::nullopt, Range::positive());
    if (t.preparation_stress > t.stresses.front())
      tx.fail("preparation_stress", "must not exceed the first stage's stress (the aids come off on the way to it)");
  }
}

/// [permeability] (optional): names two probes of a fixed-bed CFD-DEM scene.
void parse_permeability(Section& root, Scene& sc) {
  if (!root.has("permeability")) return;
  Section pm = root.table("permeability");
  PermeabilitySpec& k = sc.permeability;
  k.enabled = true;
  k.lower = pm.string("lower", std::nullopt);
  k.upper = pm.string("upper", std::nullopt);
  k.axis = pm.has("axis") ? axis_index(pm, "axis") : 1;
  auto known = [&](const std::string& name) {
    for (const auto& p : sc.probes)
      if (p.name == name) return true;
    return false;
  };
  if (!known(k.lower)) pm.fail("lower", "no [[probe]] is named '" + k.lower + "'");
  if (!known(k.upper)) pm.fail("upper", "no [[probe]] is named '" + k.upper + "'");
  if (!sc.coupling.enabled || !sc.particles.fixed)
    pm.fail("", "[permeability] measures a fixed bed: it needs [fluid] and particles.fixed = true");
  const auto& inflow = sc.fluid.faces[std::size_t(2 * k.axis)];
  if (inflow.kind != "inflow" || !(inflow.velocity[std::size_t(k.axis)] > 0))
    pm.fail("axis", "the flow axis' low face must be an inflow with a positive velocity along it");
}

void parse_parallel(Section& root, Scene& sc) {
  Section par = root.table("parallel");
  ParallelSpec& ps = sc.parallel;
  if (par.holds_string("ranks")) {
    par.string("ranks", std::nullopt, {"auto"});
    ps.ranks = {0, 0, 0};
  } else if (par.has("ranks")) {
    const auto r = par.reals("ranks", Range::closed(1, 1 << 20));
    if (r.size() != 3) par.fail("ranks", "expected \"auto\" or three process counts [px, py, pz]");
    for (std::size_t a = 0; a < 3; ++a) {
      if (r[a] != std::floor(r[a])) par.fail("ranks", "expected whole process counts");
      ps.ranks[a] = static_cast<int>(r[a]);
    }
  } else {
    par.string("ranks", std::string("auto"), {"auto"});
  }
  ps.rebalance_threshold = par.real("rebalance_threshold", 1.2, Range::closed(1.0, 1e6));
  ps.boundary_pairs = par.string("boundary_pairs", std::string("both"), {"both", "once"});
}

void parse_output(Section& root, Scene& sc) {
  Section out = root.table("output");
  sc.output.interval = out.real("interval", sc.time.t_end / 20, Range::non_negative());
  sc.output.log_interval = out.real("log_interval", sc.time.t_end / 200, Range::positive());
  sc.output.particles = out.boolean("particles", true);
  sc.output.progress = out.string("progress", std::string("auto"), {"auto", "always", "never"});
  if (sc.coarse_grain.enabled && sc.coarse_grain.interval < 0) sc.coarse_grain.interval = sc.output.interval;
}

/// The scene, one section after another (later sections' checks and defaults read earlier ones).
Scene build(SceneReader& reader, const std::string& file) {
  Scene sc;
  sc.file = file;
  Section root = reader.root();
  parse_scene(root, reader, sc, file);
  parse_domain(root, sc);
  sc.has_particles = root.has("particles") || !root.has("fluid");
  if (sc.has_particles) {
    const GrainSizes sizes = parse_particles(root, sc, file);
    parse_contact(root, sc);
    parse_walls(root, sc);
    parse_time(root, sc, sizes);
    parse_neighbors(root, sc, sizes);
    parse_preparation(root, sc, sizes);
    parse_runout(root, sc, sizes);
  }
  parse_fluid(root, sc);
  parse_coupling(root, sc);
  parse_coarse_grain(root, sc);
  parse_shear_cell(root, sc);
  parse_probes(root, sc);
  parse_triaxial(root, sc);
  parse_permeability(root, sc);
  if (!sc.has_particles) {  // a fluid-only run: the fluid's own step, t_end alone
    Section time = root.table("time");
    sc.time.t_end = time.real("t_end", std::nullopt, Range::positive());
  }
  parse_parallel(root, sc);
  parse_output(root, sc);
  reader.reject_unknown_keys();
  sc.resolved_toml = reader.resolved_toml();
  return sc;
}

}  // namespace

Scene load_scene(const std::string& file, const std::vector<std::string>& overrides) {
  SceneReader reader = SceneReader::from_file(file);
  for (const auto& o : overrides) reader.apply_override(o);
  return build(reader, file);
}

Scene load_scene_text(const std::string& text, const std::string& label,
                      const std::vector<std::string>& overrides) {
  SceneReader reader = SceneReader::from_string(text, label);
  for (const auto& o : overrides) reader.apply_override(o);
  return build(reader, label);
}

}  // namespace shoal::core
