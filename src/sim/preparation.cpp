#include "sim/preparation.hpp"

#include <cmath>
#include <cstdio>

#include "io/hdf5_io.hpp"
#include "kernels/kokkos_compat.hpp"
#include "parallel/communicator.hpp"
#include "sim/outputs.hpp"
#include "sim/simulation.hpp"

namespace shoal::sim {

namespace {
/// Packing fraction sum V_p / V over grains whose centres lie in [lo, hi] (minus a margin).
double packing_fraction(const dem::HostParticles& h, const std::array<double, 3>& lo,
                        const std::array<double, 3>& hi, double margin) {
  double volume = 1, solid = 0;
  for (std::size_t a = 0; a < 3; ++a) volume *= hi[a] - lo[a] - 2 * margin;
  for (std::size_t i = 0; i < h.size(); ++i) {
    bool inside = true;
    for (std::size_t a = 0; a < 3; ++a) {
      const double x = h.position[3 * i + a];
      inside = inside && x >= lo[a] + margin && x <= hi[a] - margin;
    }
    if (inside) solid += 4.0 / 3.0 * M_PI * h.radius[i] * h.radius[i] * h.radius[i];
  }
  return volume > 0 ? solid / volume : 0.0;
}
}  // namespace

template <class ExecSpace>
void Preparation<ExecSpace>::after_log(Sim& sim, const LogRow& row) {
  kinetic_ = row.diagnostics.kinetic();
  if (!(kinetic_ < spec_.rest_kinetic_energy)) return;
  auto& system = sim.dem();
  if (phase_ == 0 && system.time() >= spec_.rest_check_after) {
    trimmed_ = system.remove_above(spec_.axis, spec_.trim_height);
    t_trim_ = system.time();
    phase_ = 1;
    if (!sim.quiet() && parallel::world().root())
      std::fprintf(stderr, "[shoal] preparation: at rest at t = %.4g s, trimmed %zu grains above %.4g m\n", t_trim_,
                   trimmed_, spec_.trim_height);
  } else if (phase_ == 1 && system.time() >= t_trim_ + spec_.rest_check_after) {
    sim.stop("prepared");
  }
}

template <class ExecSpace>
std::string Preparation<ExecSpace>::progress_note(const Sim&) const {
  char note[256];
  std::snprintf(note, sizeof note, "[%s: KE %.2g J, at rest below %.2g J]",
                phase_ == 0 ? "pour and settle" : "trimmed, settling again", kinetic_, spec_.rest_kinetic_energy);
  return note;
}

template <class ExecSpace>
void Preparation<ExecSpace>::save(io::Checkpoint& c) const {
  c.set_int("run.prep_phase", phase_);
  c.set_int("run.trimmed", static_cast<std::int64_t>(trimmed_));
  auto& slots = c.reals["run.observers"];
  slots.resize(4, 0.0);
  slots[3] = t_trim_;
}

template <class ExecSpace>
void Preparation<ExecSpace>::restore(const io::Checkpoint& c, Sim&) {
  t_trim_ = c.array("run.observers").at(3);
  phase_ = static_cast<int>(c.integer("run.prep_phase"));
  trimmed_ = static_cast<std::size_t>(c.integer("run.trimmed"));
}

template <class ExecSpace>
void Preparation<ExecSpace>::summary(nlohmann::json& j, Sim& sim) {
  auto& system = sim.dem();
  const int frames = sim.particle_frames();
  const dem::HostParticles h = system.to_host();
  nlohmann::json p;
  p["completed"] = phase_ == 1;
  p["t_trim_s"] = t_trim_;
  p["trimmed_grains"] = trimmed_;
  p["n_particles"] = h.size();
  // The study's definition: N V_p over the nominal column volume (grains' centres inside it).
  p["packing_fraction"] = packing_fraction(h, spec_.region_lo, spec_.region_hi, 0.0);
  p["packing_fraction_bulk"] = packing_fraction(h, spec_.region_lo, spec_.region_hi, spec_.bulk_margin);
  p["bulk_margin_m"] = spec_.bulk_margin;
  p["packing_region_lo_m"] = spec_.region_lo;
  p["packing_region_hi_m"] = spec_.region_hi;
  p["packing_file"] = frames > 0 ? particle_frame_name(frames - 1) : "";
  // A stable name for collapse scenes to load (the frame numbers vary with the run): the last
  // frame and the grain-grain springs of the settled packing (a collapse loads both: its
  // contacts start where the preparation left them).
  if (phase_ == 1 && frames > 0) {
    const io::ContactTable springs = system.contact_springs();
    if (parallel::world().root()) {
      io::ParticleFrame packing = io::read_particle_frame((sim.out() / particle_frame_name(frames - 1)).string());
      packing.contacts = springs;
      io::write_particle_frame((sim.out() / "packing.h5").string(), packing);
    }
    p["packing_file"] = "packing.h5";
    p["contact_springs"] = springs.size();
  }
  j["preparation"] = p;
}

#define SHOAL_INSTANTIATE_PREPARATION(SPACE) template class Preparation<SPACE>;
SHOAL_FOR_EACH_EXEC_SPACE(SHOAL_INSTANTIATE_PREPARATION)

}  // namespace shoal::sim
