// Many-grain CFD-DEM verification through the same coupled loop `shoal run` uses
// (coupling::CoupledSystem): hindered settling of homogeneous suspensions against
// the drag law's own prediction, the pressure drop across a fixed bed against the
// law and Ergun, a fluidised bed carrying its buoyant weight, and a settled bed in
// still water that stays settled. Study grains (d = 1 mm, rho_s = 2500) in water.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <sstream>
#include <string>
#include <vector>

#include <cstdio>

#include "coupling/coupled_system.hpp"
#include "io/checkpoint.hpp"
#include "dem/packing.hpp"
#include "harness/exec_space.hpp"
#include "harness/record.hpp"
#include "kernels/drag/drag_laws.hpp"

namespace {

using shoal::test::ExecSpace;
using Dem = shoal::dem::DemSystem<ExecSpace>;
using Coupled = shoal::coupling::CoupledSystem<ExecSpace>;

constexpr double kD = 1e-3, kRhoS = 2500, kRho = 1000, kMu = 1e-3, kG = 9.81;

shoal::drag::DragLaw law_named(const std::string& name) {
  shoal::drag::DragLaw law;
  law.law = name == "wen_yu"      ? shoal::drag::Law::wen_yu
            : name == "gidaspow"  ? shoal::drag::Law::gidaspow
            : name == "di_felice" ? shoal::drag::Law::di_felice
            : name == "bvk"       ? shoal::drag::Law::bvk
                                  : shoal::drag::Law::syamlal_obrien;
  return law;
}

/// Grains on a simple-cubic lattice of pitch `pitch` (in d) filling x and z of a box
/// periodic in x and z, `rows` layers from `row0` (in d) up, as scene text.
struct LatticeScene {
  double pitch = 1.0;      // lattice pitch / d
  int across = 6;          // lattice sites along x and z (the box is across * pitch wide)
  int cells_across = 2;    // fluid cells along x and z
  int cells_up = 16;       // fluid cells along y
  double height = 48;      // box height / d
  int rows = 36;
  double row0 = 0;         // lowest lattice layer starts here (/ d)
  double youngs_modulus = 1e5;
  double gravity = -kG;
  std::string law = "syamlal_obrien";
  std::string extra;       // more sections (boundaries, walls, [particles] keys go in particles_extra)
  std::string particles_extra;
  std::string coupling_extra;
  double t_end = 1.0;
  std::string time_keys = "dt_factor = 20\nimpact_velocity = 0.2\n";

  shoal::core::Scene scene() const {
    std::ostringstream s;
    s.precision(15);
    // The box a hair wider than `across` pitches so that `across` sites surely fit.
    const double width = across * pitch * (1 + 1e-10);
    s << "[scene]\nname = \"suspension\"\nreference_diameter = " << kD << "\n"
      << "[domain]\nlo = [0.0, 0.0, 0.0]\nhi = [\"" << width << " d\", \"" << height << " d\", \"" << width
      << " d\"]\nperiodic = [true, false, true]\ngravity = [0.0, " << gravity << ", 0.0]\n"
      << "[particles]\ncount = " << across * across * rows << "\ndiameter = \"1 d\"\nspacing_factor = "
      << pitch << "\njitter = 0.0\nregion_lo = [0.0, \"" << row0 << " d\", 0.0]\nregion_hi = [\""
      << width << " d\", \"" << row0 + rows * pitch + 1e-6 << " d\", \"" << width << " d\"]\n"
      << particles_extra << "[particles.material]\ndensity = " << kRhoS << "\nyoungs_modulus = " << youngs_modulus
      << "\n[contact]\nrestitution = 0.2\nfriction = 0.5\n"
      << "[fluid]\ncells = [" << cells_across << ", " << cells_up << ", " << cells_across << "]\ndensity = " << kRho
      << "\nviscosity = " << kMu << "\n"
      << "[coupling]\ndrag_law = \"" << law << "\"\n" << coupling_extra << "[time]\nt_end = " << t_end << "\n"
      << time_keys << "[output]\nprogress = \"never\"\n" << extra;
    return shoal::core::load_scene_text(s.str(), "suspension.toml");
  }
};

struct Band {
  double v = 0, spread = 0, fluid_v = 0, eps = 0;
};

/// Mean vertical grain velocity over the central fifth of the suspension (40th-60th
/// percentile of height: away from the bed building up below and the clear fluid above),
/// with the fluid velocity the grains see there.
Band central_band(Coupled& c, const std::vector<double>& uf_y) {
  const auto h = c.dem().to_host();
  std::vector<double> y(h.size());
  for (std::size_t i = 0; i < h.size(); ++i) y[i] = h.position[3 * i + 1];
  std::vector<double> sorted = y;
  std::sort(sorted.begin(), sorted.end());
  const double lo = sorted[sorted.size() * 2 / 5], hi = sorted[sorted.size() * 3 / 5];
  Band b;
  double n = 0, v2 = 0;
  for (std::size_t i = 0; i < h.size(); ++i)
    if (y[i] >= lo && y[i] <= hi) {
      b.v += h.velocity[3 * i + 1];
      v2 += h.velocity[3 * i + 1] * h.velocity[3 * i + 1];
      b.fluid_v += uf_y[i];
      n += 1;
    }
  b.v /= n;
  b.fluid_v /= n;
  b.spread = std::sqrt(std::max(0.0, v2 / n - b.v * b.v));
  return b;
}

std::vector<double> fluid_velocity_y(Coupled& c) {
  auto uf = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), c.dem().hydrodynamics().fluid_velocity);
  std::vector<double> out(uf.extent(0));
  for (std::size_t i = 0; i < out.size(); ++i) out[i] = uf(i, 1);
  return out;
}

/// The momentum tests' cloud: 216 grains at 0.1 m/s along x in water at rest, 4^3 cells.
shoal::core::Scene cloud_scene(const std::string& hi, const std::string& periodic, double gravity,
                               const std::string& region, const std::string& coupling, double t_end) {
  std::ostringstream s;
  s.precision(15);
  s << "[scene]\nname = \"cloud\"\nreference_diameter = " << kD << "\n"
    << "[domain]\nlo = [0.0, 0.0, 0.0]\nhi = " << hi << "\n" << periodic << "gravity = [0.0, " << gravity << ", 0.0]\n"
    << "[particles]\ncount = 216\ndiameter = \"1 d\"\nspacing_factor = 1.3\njitter = 0.1\nvelocity = [0.1, 0.0, 0.0]\n"
    << region << "[particles.material]\ndensity = " << kRhoS << "\nyoungs_modulus = 1e6\n"
    << "[contact]\nrestitution = 0.2\nfriction = 0.5\n"
    << "[fluid]\ncells = [4, 4, 4]\ndensity = " << kRho << "\nviscosity = " << kMu << "\n"
    << "[coupling]\n" << coupling << "[time]\nt_end = " << t_end
    << "\ndt_factor = 20\nimpact_velocity = 0.2\n[output]\nprogress = \"never\"\n";
  return shoal::core::load_scene_text(s.str(), "cloud.toml");
}

}  // namespace

TEST(Suspension, HinderedSettlingVelocityFollowsTheDragLaw) {
  // A homogeneous suspension in a box closed below and above, periodic across: the
  // grains settle, the fluid flows back up (no net volume flux). The interior settles
  // at eps s, s the slip at which the drag balances eps times the buoyant weight
  // (drag_laws.hpp: hindered_slip_velocity). Measured once the interior is steady and
  // before the bed growing from the floor reaches it (times from the relaxation times).
  const shoal::drag::DragLaw law;
  const double vt = shoal::drag::terminal_velocity(law, 1.0, kD, kRhoS, kRho, kMu, kG);
  // Time-averaged over a window after the interior has relaxed (several relaxation times)
  // and before the bed growing from the floor reaches the central band.
  struct Case {
    double eps, t0, t1;
  };
  for (const Case k : {Case{0.6, 0.02, 0.05}, Case{0.7, 0.03, 0.055}, Case{0.8, 0.035, 0.07}, Case{0.9, 0.06, 0.12},
                       Case{0.95, 0.08, 0.16}}) {
    LatticeScene ls;
    ls.pitch = std::cbrt(M_PI / 6 / (1 - k.eps));
    ls.height = 16 * 3 * ls.pitch;  // cells 3 pitches: the lattice deposits a uniform eps
    ls.rows = static_cast<int>(0.75 * ls.height / ls.pitch);
    ls.t_end = k.t1;
    const auto scene = ls.scene();
    Dem dem(scene, shoal::dem::make_initial_particles(scene));
    Coupled c(scene, dem);
    Band b;
    int samples = 0;
    const auto every = static_cast<std::int64_t>(std::lround(2.5e-3 / scene.time.dt));
    while (dem.time() < k.t1 - 0.5 * scene.time.dt) {
      c.step();
      if (dem.time() >= k.t0 && dem.steps() % every == 0) {
        const Band now = central_band(c, fluid_velocity_y(c));
        b.v += now.v;
        b.fluid_v += now.fluid_v;
        b.spread = std::max(b.spread, now.spread);
        ++samples;
      }
    }
    ASSERT_GT(samples, 5);
    b.v /= samples;
    b.fluid_v /= samples;
    const double s = shoal::drag::hindered_slip_velocity(law, k.eps, kD, kRhoS, kRho, kMu, kG);
    const double settle = k.eps * s;
    const double slip = b.fluid_v - b.v;
    EXPECT_NEAR(-b.v / settle, 1.0, 0.03) << "eps " << k.eps;
    EXPECT_NEAR(slip / s, 1.0, 0.03) << "eps " << k.eps;
    EXPECT_LT(b.spread, 0.05 * settle) << "eps " << k.eps << ": the interior is not uniform";
    // The fluid carries the displaced volume back up: eps u_f + (1 - eps) v_p = 0.
    EXPECT_NEAR(k.eps * b.fluid_v + (1 - k.eps) * b.v, 0.0, 0.03 * (1 - k.eps) * settle) << "eps " << k.eps;
    shoal::test::record("hindered_settling",
                        "eps,settling_measured_m_per_s,settling_predicted_m_per_s,slip_measured_m_per_s,"
                        "slip_predicted_m_per_s,richardson_zaki_slip_m_per_s,terminal_m_per_s",
                        shoal::test::row("%.4f,%.6e,%.6e,%.6e,%.6e,%.6e,%.6e", k.eps, -b.v, settle, slip, s,
                                         std::pow(k.eps, 4.14) * vt, vt));
  }
}

TEST(Suspension, FixedBedPressureDropFollowsTheDragLawAndErgun) {
  // Water driven up through a fixed simple-cubic bed (eps = 1 - pi/6 = 0.476): the
  // pressure gradient inside the bed is (1 - eps) DgA(eps, U/eps) U / eps^2 for each law
  // (drag_laws.hpp: bed_pressure_gradient); Ergun for reference.
  for (const std::string name : {"syamlal_obrien", "gidaspow", "wen_yu", "di_felice", "bvk"})
    for (const double U : {5e-4, 5e-3, 2e-2}) {
      LatticeScene ls;
      ls.pitch = 1.0;
      ls.height = 60;
      ls.cells_up = 20;
      ls.rows = 30;
      ls.row0 = 15;
      ls.gravity = 0;
      ls.law = name;
      ls.youngs_modulus = 1e7;
      ls.particles_extra = "fixed = true\n";
      ls.coupling_extra = "fluid_dt = 0.005\n";
      ls.time_keys = "dt = 1e-3\nforce_dt = true\n";
      ls.t_end = 0.25;
      std::ostringstream extra;
      extra << "[fluid.boundary.y_lo]\nkind = \"inflow\"\nvelocity = [0.0, " << U
            << ", 0.0]\n[fluid.boundary.y_hi]\nkind = \"outlet\"\n";
      ls.extra = extra.str();
      const auto scene = ls.scene();
      Dem dem(scene, shoal::dem::make_initial_particles(scene));
      Coupled c(scene, dem);
      while (dem.time() < scene.time.t_end - 0.5 * scene.time.dt) c.step();
      // Probes 9 d inside the bed's faces (the transfer kernel smears them over a cell).
      const auto s = c.sample({{3e-3, 24e-3, 3e-3}, {3e-3, 36e-3, 3e-3}});
      const double measured = (s[0].excess_pressure - s[1].excess_pressure) / 12e-3;
      const double eps = s[0].fluid_fraction;
      EXPECT_NEAR(eps, 1 - M_PI / 6, 1e-9);
      const double predicted = shoal::drag::bed_pressure_gradient(law_named(name), eps, U, kD, kRho, kMu);
      const double ergun = shoal::drag::ergun_pressure_gradient(eps, U, kD, kRho, kMu);
      EXPECT_NEAR(measured / predicted, 1.0, 0.02) << name << " U " << U;
      // Gidaspow is Ergun below eps 0.8. The other laws are not Ergun: Syamlal-O'Brien with
      // MFiX's default C1 = 0.8, D1 = 2.65 gives 30-18% less at Re_p 0.5-20 here (its V_r is
      // calibrated on U_mf, docs/validation.md); the table in docs/data/fixed_bed_*.csv.
      if (name == "gidaspow") {
        EXPECT_NEAR(measured / ergun, 1.0, 0.10) << "U " << U;
      }
      shoal::test::record("fixed_bed", "law,superficial_velocity_m_per_s,reynolds,eps,gradient_measured_Pa_per_m,"
                          "gradient_law_Pa_per_m,gradient_ergun_Pa_per_m",
                          shoal::test::row("%s,%.4e,%.4f,%.6f,%.6e,%.6e,%.6e", name.c_str(), U, kRho * U * kD / kMu,
                                           eps, measured, predicted, ergun));
    }
}

TEST(Suspension, FluidisedBedCarriesItsBuoyantWeight) {
  // A bed of 360 grains on the floor, which is the fluid's inflow face (a porous
  // distributor): the pressure drop across the bed plus the floor's force per area is
  // always the bed's buoyant weight per area; above minimum fluidisation the floor carries
  // nothing and the pressure drop alone levels off at the buoyant weight. The pressure at
  // the floor is extrapolated linearly from the two lowest cell centres. Below minimum
  // fluidisation the drop is the fixed bed's at the bed's eps and height, less the bed's
  // edges smeared over a cell (checked on 3 d and 1.5 d cells).
  const double area = 36e-6;  // 6 d x 6 d
  const double grain_volume = M_PI / 6 * kD * kD * kD;
  const double weight = 360 * (kRhoS - kRho) * kG * grain_volume / area;  // [Pa]
  // Minimum fluidisation of the Syamlal-O'Brien bed at its initial eps (simple cubic).
  const double eps0 = 1 - M_PI / 6;
  double lo = 0, hi = 1;
  for (int it = 0; it < 100; ++it) {
    const double mid = 0.5 * (lo + hi);
    const double gradient = shoal::drag::bed_pressure_gradient({}, eps0, mid, kD, kRho, kMu);
    (gradient * 10e-3 < weight ? lo : hi) = mid;  // a bed 10 d deep
  }
  const double u_mf = 0.5 * (lo + hi);
  struct Case {
    double ratio;  // U / U_mf
    int cells_up;  // fluid cells over the 60 d height
  };
  std::vector<double> deficit;  // 1 - drop / (fixed-bed drop) below U_mf, per cell size
  for (const Case k : {Case{0.5, 20}, Case{0.5, 40}, Case{2.0, 20}}) {
    const double ratio = k.ratio;
    LatticeScene ls;
    ls.pitch = 1.0;
    ls.height = 60;
    ls.cells_up = k.cells_up;
    ls.rows = 10;
    ls.youngs_modulus = 1e7;
    // The fluidised bed expands for ~0.35 s; averages over the second half of the run.
    ls.t_end = ratio > 1 ? 1.2 : 0.2;
    std::ostringstream extra;
    extra << "[fluid.boundary.y_lo]\nkind = \"inflow\"\nvelocity = [0.0, " << ratio * u_mf
          << ", 0.0]\n[fluid.boundary.y_hi]\nkind = \"outlet\"\n";
    ls.extra = extra.str();
    const auto scene = ls.scene();
    Dem dem(scene, shoal::dem::make_initial_particles(scene));
    Coupled c(scene, dem);
    const auto& names = dem.wall_names();
    const std::size_t wall = std::find(names.begin(), names.end(), "y_lo") - names.begin();
    ASSERT_LT(wall, names.size());
    const double cell = 60e-3 / k.cells_up;
    double drop = 0, support = 0, mean_y = 0;
    int samples = 0;
    while (dem.time() < scene.time.t_end - 0.5 * scene.time.dt) {
      c.step();
      if (dem.time() > (ratio > 1 ? 0.45 : 0.1) && dem.steps() % 50 == 0) {
        const auto s = c.sample({{3e-3, 0.5 * cell, 3e-3}, {3e-3, 1.5 * cell, 3e-3}, {3e-3, 60e-3 - 0.5 * cell, 3e-3}});
        drop += 1.5 * s[0].excess_pressure - 0.5 * s[1].excess_pressure - s[2].excess_pressure;
        support += -dem.diagnostics().wall_force[wall][1] / area;
        const auto h = dem.to_host();
        double y = 0;
        for (std::size_t i = 0; i < h.size(); ++i) y += h.position[3 * i + 1];
        mean_y += y / h.size();
        ++samples;
      }
    }
    drop /= samples;
    support /= samples;
    mean_y /= samples;
    EXPECT_NEAR((drop + support) / weight, 1.0, 0.02) << "U/U_mf " << ratio << ", " << k.cells_up << " cells";
    if (ratio > 1) {
      EXPECT_NEAR(drop / weight, 1.0, 0.02) << "fluidised";
      EXPECT_LT(std::fabs(support), 0.02 * weight);
    } else {
      // Below U_mf the bed stays put on the floor (it keeps its simple-cubic lattice over the
      // run: measured H = 9.995 d, eps = 0.4761) and the floor carries what the fluid does not.
      // The fixed bed of that eps and height, H = 2 y_mean (a uniform layer from the floor up),
      // eps = 1 - N V_p / (A H), drops G(eps, U) H, G the law's fixed-bed gradient
      // (bed_pressure_gradient: (1 - eps) DgA(eps, U/eps) U / eps^2; DgA against the published
      // formula in host_test_drag_laws). The grid smears the bed's edges over a cell: the
      // grains of the top cell see a higher eps and are dragged less, a deficit of first order
      // in cell/H. Measured 1 - drop/(G H) = 0.183 (3 d cells, H = 10 d), 0.100 (1.5 d cells,
      // H = 10 d), 0.097 (3 d, 20 d), 0.063 (3 d, 30 d): kappa cell/H with kappa = 0.61-0.67
      // (2026-12-21). Band: kappa in 0.5-0.8, and halving the cell halves the deficit
      // (ratio 0.5 +- 0.1: first order).
      const double height = 2 * mean_y;
      const double eps_bed = 1 - 360 * grain_volume / (area * height);
      const double fixed_bed = shoal::drag::bed_pressure_gradient({}, eps_bed, ratio * u_mf, kD, kRho, kMu) * height;
      deficit.push_back(1 - drop / fixed_bed);
      const double kappa = deficit.back() * height / cell;
      std::printf("[measured] U/U_mf %.2f, %.2f d cells: bed H %.3f d, eps %.4f, drop %.4f W (fixed bed %.4f W, "
                  "deficit %.3f = %.3f cell/H), floor %.4f W\n", ratio, cell / kD, height / kD, eps_bed,
                  drop / weight, fixed_bed / weight, deficit.back(), kappa, support / weight);
      EXPECT_NEAR(eps_bed, eps0, 0.01) << "the bed kept its lattice";
      EXPECT_GT(kappa, 0.5) << k.cells_up << " cells";
      EXPECT_LT(kappa, 0.8) << k.cells_up << " cells";
      // The floor carries the rest, W - drop, with the drop in that band.
      EXPECT_GT(support / weight, 1 - fixed_bed * (1 - 0.5 * cell / height) / weight - 0.02);
      EXPECT_LT(support / weight, 1 - fixed_bed * (1 - 0.8 * cell / height) / weight + 0.02);
    }
    shoal::test::record("fluidisation",
                        "velocity_over_umf,cell_m,superficial_velocity_m_per_s,pressure_drop_Pa,distributor_Pa,"
                        "weight_Pa",
                        shoal::test::row("%.3f,%.4e,%.6e,%.6e,%.6e,%.6e", ratio, cell, ratio * u_mf, drop, support,
                                         weight));
  }
  ASSERT_EQ(deficit.size(), 2u);
  EXPECT_NEAR(deficit[1] / deficit[0], 0.5, 0.1) << "the deficit halves with the cell";
}

TEST(Suspension, SettledBedInStillWaterStaysSettled) {
  // 720 grains stacked on the floor of a closed box of water: once the stack has come to
  // rest the floor carries exactly their buoyant weight and the water does not move.
  LatticeScene ls;
  ls.pitch = 1.0;
  ls.height = 30;
  ls.cells_up = 10;
  ls.rows = 20;
  ls.youngs_modulus = 1e7;
  ls.t_end = 0.3;
  const auto scene = ls.scene();
  Dem dem(scene, shoal::dem::make_initial_particles(scene));
  Coupled c(scene, dem);
  while (dem.time() < scene.time.t_end - 0.5 * scene.time.dt) c.step();
  const auto d = dem.diagnostics();
  const auto& names = dem.wall_names();
  const std::size_t floor = std::find(names.begin(), names.end(), "y_lo") - names.begin();
  ASSERT_LT(floor, names.size());
  const double buoyant = 720 * (kRhoS - kRho) * kG * M_PI / 6 * kD * kD * kD;
  EXPECT_NEAR(-d.wall_force[floor][1] / buoyant, 1.0, 1e-3);
  const double fluid_ke = c.fluid().kinetic_energy();
  const double bed_pe = buoyant * 10e-3;  // the bed's buoyant weight times its half-height
  EXPECT_LT(fluid_ke, 1e-9 * bed_pe);
  EXPECT_LT(d.max_speed, 1e-4);
  shoal::test::record("settled_bed", "floor_force_over_buoyant_weight,fluid_kinetic_energy_J,max_grain_speed_m_per_s",
                      shoal::test::row("%.9f,%.3e,%.3e", -d.wall_force[floor][1] / buoyant, fluid_ke, d.max_speed));
}

TEST(Suspension, GrainAndFluidMomentumIsConservedInAPeriodicBox) {
  // Triply periodic box: a cloud of grains moving at 0.1 m/s through water at rest, without
  // and with gravity. Nothing acts from outside but gravity on the grains' buoyant mass, so
  // grain + fluid momentum must follow p0 + sum (m - rho_f V) g t. The partitioned exchange
  // (implicit on the fluid's faces, semi-implicit on the grains) leaves momentum over each
  // fluid step; coupling.conserve_momentum (default) hands it back to both phases in each
  // cell as one common velocity. Without it the drift is several percent.
  for (const double g : {0.0, -9.81})
    for (const bool conserve : {true, false}) {
      const auto scene = cloud_scene("[\"12 d\", \"12 d\", \"12 d\"]", "periodic = [true, true, true]\n", g,
                                     "region_hi = [\"8 d\", \"8 d\", \"8 d\"]\n",
                                     std::string("conserve_momentum = ") + (conserve ? "true" : "false") + "\n", 0.05);
      Dem dem(scene, shoal::dem::make_initial_particles(scene));
      Coupled c(scene, dem);
      const double buoyant_mass = 216 * (kRhoS - kRho) * M_PI / 6 * kD * kD * kD;
      const auto p0 = c.total_momentum();
      const double scale = std::fabs(p0[0]);
      double worst = 0;
      while (dem.time() < scene.time.t_end - 0.5 * scene.time.dt) {
        c.step();
        if (dem.steps() % 100 == 0) {
          const auto p = c.total_momentum();
          const double expected_y = p0[1] + buoyant_mass * g * dem.time();
          worst = std::max({worst, std::fabs(p[0] - p0[0]), std::fabs(p[1] - expected_y), std::fabs(p[2] - p0[2])});
        }
      }
      const double fluid_share = c.fluid_momentum()[0] / p0[0];
      EXPECT_GT(fluid_share, 0.2) << "the grains did not set the water in motion";
      if (conserve)
        EXPECT_LT(worst / scale, 1e-10) << "g " << g;
      else
        EXPECT_GT(worst / scale, 1e-3) << "g " << g << ": the uncorrected exchange should drift";
      shoal::test::record("momentum_exchange", "gravity_m_per_s2,conserve_momentum,initial_momentum_kg_m_per_s,"
                          "fluid_share_final,max_relative_drift",
                          shoal::test::row("%.2f,%d,%.6e,%.4f,%.3e", g, conserve ? 1 : 0, scale, fluid_share,
                                           worst / scale));
    }
}

TEST(Suspension, GrainAndFluidMomentumChangeOnlyByGravityAndWallsInAClosedBox) {
  // The same cloud in a box closed on every side, under gravity, for as long as it stays
  // clear of the walls (no grain-wall contact): grain + fluid momentum changes by gravity on
  // the grains' buoyant mass plus what the walls push on the fluid (pressure, viscous stress:
  // FluidSolver::boundary_impulse()).
  const auto scene = cloud_scene("[\"16 d\", \"16 d\", \"16 d\"]", "", -9.81,
                                 "region_lo = [\"4 d\", \"4 d\", \"4 d\"]\nregion_hi = [\"12 d\", \"12 d\", \"12 d\"]\n", "",
                                 0.03);
  Dem dem(scene, shoal::dem::make_initial_particles(scene));
  Coupled c(scene, dem);
  const double buoyant_mass = 216 * (kRhoS - kRho) * M_PI / 6 * kD * kD * kD;
  const auto p0 = c.total_momentum();
  const double scale = std::fabs(p0[0]);
  double worst = 0;
  while (dem.time() < scene.time.t_end - 0.5 * scene.time.dt) {
    c.step();
    if (dem.steps() % 100 == 0) {
      const auto p = c.total_momentum();
      const auto walls = c.fluid().boundary_impulse();
      const double gravity[3] = {0, -9.81 * buoyant_mass * dem.time(), 0};
      for (int a = 0; a < 3; ++a) worst = std::max(worst, std::fabs(p[a] - p0[a] - gravity[a] - walls[a]));
      for (const auto& f : dem.diagnostics().wall_force) ASSERT_EQ(f[0] * f[0] + f[1] * f[1] + f[2] * f[2], 0.0);
    }
  }
  const auto walls = c.fluid().boundary_impulse();
  EXPECT_GT(std::fabs(walls[1]), 0.1 * buoyant_mass * 9.81 * dem.time()) << "the walls should carry some weight";
  EXPECT_LT(worst / scale, 1e-8);
  shoal::test::record("momentum_closed_box", "initial_momentum_kg_m_per_s,wall_impulse_y_kg_m_per_s,max_relative_drift",
                      shoal::test::row("%.6e,%.6e,%.3e", scale, walls[1], worst / scale));
}

TEST(Suspension, RestartFromACheckpointContinuesTheRun) {
  // 720 grains raining onto the floor of a closed box of water (contacts, wall springs, a
  // fluid in motion): N steps straight, against N/2 steps, a checkpoint written to disk, a new
  // system built from it, and N/2 more. Same backend and thread count: the checkpoint keeps
  // the rows, the neighbour list and the slabs, so the restarted run repeats the straight
  // one's arithmetic and the states agree bit for bit.
  LatticeScene ls;
  ls.pitch = 1.2;
  ls.height = 36;
  ls.cells_up = 10;
  ls.rows = 20;
  ls.youngs_modulus = 1e7;
  ls.t_end = 0.04;
  ls.particles_extra = "velocity_noise = 0.05\n";
  const auto scene = ls.scene();
  const auto initial = shoal::dem::make_initial_particles(scene);
  const std::int64_t n_steps = static_cast<std::int64_t>(std::llround(scene.time.t_end / scene.time.dt));
  const std::int64_t half = n_steps / 2;
  auto run = [&](Coupled& c, std::int64_t from, std::int64_t to) {
    for (std::int64_t s = from; s < to; ++s) c.step(n_steps - s);
  };
  Dem straight(scene, initial);
  Coupled cs(scene, straight);
  run(cs, 0, half);
  {
    shoal::io::Checkpoint unused;
    straight.save_state(unused);  // the run that writes a checkpoint synchronises there too
  }
  run(cs, half, n_steps);

  Dem first(scene, initial);
  Coupled c1(scene, first);
  run(c1, 0, half);
  shoal::io::Checkpoint saved;
  first.save_state(saved);
  c1.save_state(saved);
  const std::string path = ::testing::TempDir() + "shoal_restart_test.ckpt";
  shoal::io::write_checkpoint(path, saved);
  const shoal::io::Checkpoint loaded = shoal::io::read_checkpoint(path);
  std::remove(path.c_str());
  Dem second(scene, Dem::checkpoint_particles(loaded));
  Coupled c2(scene, second);
  second.restore_state(loaded);
  c2.restore_state(loaded);
  EXPECT_EQ(second.steps(), half);
  EXPECT_DOUBLE_EQ(second.time(), first.time());
  run(c2, half, n_steps);

  const auto a = straight.to_host(), b = second.to_host();
  ASSERT_EQ(a.size(), b.size());
  std::vector<std::size_t> row_of(a.size());
  for (std::size_t i = 0; i < b.size(); ++i) row_of[static_cast<std::size_t>(b.id[i])] = i;
  double dx = 0, dv = 0, vmax = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    const std::size_t j = row_of[static_cast<std::size_t>(a.id[i])];
    for (int c = 0; c < 3; ++c) {
      dx = std::max(dx, std::fabs(a.position[3 * i + c] - b.position[3 * j + c]));
      dv = std::max(dv, std::fabs(a.velocity[3 * i + c] - b.velocity[3 * j + c]));
      vmax = std::max(vmax, std::fabs(a.velocity[3 * i + c]));
    }
  }
  const auto ds = straight.diagnostics(), dr = second.diagnostics();
  EXPECT_GT(ds.contacts, 100) << "the test should exercise contact springs";
  EXPECT_EQ(dx, 0.0);
  EXPECT_EQ(dv, 0.0);
  EXPECT_EQ(c2.fluid().kinetic_energy(), cs.fluid().kinetic_energy());
  EXPECT_EQ(c2.stats().fluid_steps, cs.stats().fluid_steps);
  shoal::test::record("restart", "steps,contacts,max_position_difference_m,max_velocity_difference_over_max_speed",
                      shoal::test::row("%lld,%lld,%.3e,%.3e", static_cast<long long>(n_steps),
                                       static_cast<long long>(ds.contacts), dx, dv / vmax));
  (void)dr;
}
