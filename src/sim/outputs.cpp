#include "sim/outputs.hpp"

#include <Kokkos_Timer.hpp>
#include <algorithm>
#include <cmath>
#include <numeric>
#include <cstdio>
#include <filesystem>

#include "io/checkpoint.hpp"
#include "io/hdf5_io.hpp"
#include "kernels/kokkos_compat.hpp"
#include "analysis/grain_stress.hpp"
#include "parallel/communicator.hpp"
#include "shoal/version.hpp"
#include "sim/simulation.hpp"

namespace shoal::sim {

namespace {

io::ParticleFrame make_frame(const dem::HostParticles& h, double time, std::int64_t step,
                             const std::string& scene_name) {
  io::ParticleFrame f;
  f.time = time;
  f.step = step;
  f.n = h.size();
  f.reals.push_back({"position", 3, h.position});
  f.reals.push_back({"velocity", 3, h.velocity});
  f.reals.push_back({"angular_velocity", 3, h.angular_velocity});
  f.reals.push_back({"radius", 1, h.radius});
  std::vector<double> speed(h.size());
  for (std::size_t i = 0; i < h.size(); ++i)
    speed[i] = std::sqrt(h.velocity[3 * i] * h.velocity[3 * i] + h.velocity[3 * i + 1] * h.velocity[3 * i + 1] +
                         h.velocity[3 * i + 2] * h.velocity[3 * i + 2]);
  f.reals.push_back({"speed", 1, std::move(speed)});
  f.ints.push_back({"id", 1, h.id});
  f.attributes["scene"] = scene_name;
  f.attributes["shoal_version"] = shoal::version_string;
  return f;
}

/// Every per-grain field of `f` with its rows in ascending grain id: a frame's rows do not
/// depend on how the run orders its grains (cell sorting, process boxes), so the frames of a
/// run on any process count hold the same rows in the same order.
void order_rows_by_id(io::ParticleFrame& f) {
  const auto id = std::find_if(f.ints.begin(), f.ints.end(), [](const io::IntField& x) { return x.name == "id"; });
  if (id == f.ints.end() || id->data.size() != f.n) return;
  std::vector<std::size_t> order(f.n);
  std::iota(order.begin(), order.end(), std::size_t(0));
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return id->data[a] < id->data[b]; });
  auto permute = [&](auto& data, int width) {
    auto old = data;
    const std::size_t w = std::size_t(width);
    for (std::size_t k = 0; k < f.n; ++k)
      std::copy_n(old.begin() + long(order[k] * w), w, data.begin() + long(k * w));
  };
  for (auto& r : f.reals)
    if (r.data.size() == f.n * std::size_t(r.components)) permute(r.data, r.components);
  for (auto& r : f.ints)
    if (r.data.size() == f.n * std::size_t(r.components)) permute(r.data, r.components);
}

std::string field_frame_name(int k) {
  char name[64];
  std::snprintf(name, sizeof name, "fields_%06d.h5", k);
  return name;
}

}  // namespace

std::string particle_frame_name(int k) {
  char name[64];
  std::snprintf(name, sizeof name, "particles_%06d.h5", k);
  return name;
}

void checkpoint_fixed_keys(io::Checkpoint& c) {
  c.reals["run.observers"] = {-1.0, 0.0, 0.0, -1.0};
  c.set_int("run.prep_phase", 0);
  c.set_int("run.trimmed", 0);
  c.reals["probes.stats"] = {};
  c.ints["probes.counts"] = {};
}

// ---- FrameWriter ----

template <class ExecSpace>
FrameWriter<ExecSpace>::FrameWriter(const Sim& sim)
    : xdmf_((sim.out() / "particles.xmf").string()), fields_xdmf_((sim.out() / "fields.xmf").string()) {}

template <class ExecSpace>
void FrameWriter<ExecSpace>::write(Sim& sim) {
  Kokkos::Timer t;
  auto& system = sim.dem();
  auto* fluid = sim.fluid();
  const bool root = parallel::world().root();
  const std::string name = particle_frame_name(frames_++);
  io::ParticleFrame frame = make_frame(system.to_host(), system.time(), system.steps(), sim.scene().name);
  if (fluid) frame.reals.push_back({"drag_force", 3, system.drag_forces_host()});
  {
    // The contact stress moments, for `shoal analyze` (rows in to_host()'s order).
    auto hs = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), analysis::grain_stress(system));
    std::vector<double> flat(hs.extent(0) * 6);
    for (std::size_t i = 0; i < hs.extent(0); ++i)
      for (std::size_t c = 0; c < 6; ++c) flat[6 * i + c] = hs(i, c);
    // Every process's rows on the first, in rank order: the order of to_host().
    if (system.distributed()) flat = parallel::world().gather(flat);
    frame.reals.push_back({"stress_moment", 6, std::move(flat)});
  }
  if (root) {
    order_rows_by_id(frame);
    io::write_particle_frame((sim.out() / name).string(), frame);
    xdmf_.add(name, frame);
    xdmf_.write();
  }
  if (fluid) {
    const std::string fname = field_frame_name(field_frames_++);
    const io::GridFrame grid = fluid->grid_frame();
    if (root) {
      io::write_grid_frame((sim.out() / fname).string(), grid);
      fields_xdmf_.add(fname, grid);
      fields_xdmf_.write();
    }
  }
  sim.add_output_time(t.seconds());
}

template <class ExecSpace>
void FrameWriter<ExecSpace>::start(Sim& sim) {
  if (!sim.restarted()) {
    if (sim.scene().output.particles) write(sim);
    return;
  }
  // Frames continue their numbering; the XDMF series lists the earlier ones again.
  if (!parallel::world().root()) return;
  for (int k = 0; k < frames_; ++k) {
    const auto path = sim.out() / particle_frame_name(k);
    if (std::filesystem::exists(path)) xdmf_.add(particle_frame_name(k), io::read_particle_frame(path.string()));
  }
  for (int k = 0; k < field_frames_; ++k) {
    const auto path = sim.out() / field_frame_name(k);
    if (std::filesystem::exists(path)) fields_xdmf_.add(field_frame_name(k), io::read_grid_frame(path.string()));
  }
  if (frames_ > 0) xdmf_.write();
  if (field_frames_ > 0) fields_xdmf_.write();
}

template <class ExecSpace>
void FrameWriter<ExecSpace>::end_step(Sim& sim) {
  if (sim.frame_step()) write(sim);
}

template <class ExecSpace>
void FrameWriter<ExecSpace>::finish(Sim& sim) {
  if (sim.scene().output.particles) write(sim);
}

template <class ExecSpace>
void FrameWriter<ExecSpace>::save(io::Checkpoint& c) const {
  c.set_int("run.frames", frames_);
  c.set_int("run.field_frames", field_frames_);
}

template <class ExecSpace>
void FrameWriter<ExecSpace>::restore(const io::Checkpoint& c, Sim&) {
  frames_ = static_cast<int>(c.integer("run.frames"));
  field_frames_ = static_cast<int>(c.integer("run.field_frames"));
}

template <class ExecSpace>
void FrameWriter<ExecSpace>::summary(nlohmann::json& j, Sim& sim) {
  j["frames"] = frames_;
  if (sim.failed()) j["last_good_frame"] = frames_ > 0 ? particle_frame_name(frames_ - 1) : "";
}

// ---- Checkpointer ----

template <class ExecSpace>
Checkpointer<ExecSpace>::Checkpointer(const Sim& sim) : path_((sim.out() / "checkpoint.bin").string()) {}

template <class ExecSpace>
void Checkpointer<ExecSpace>::write(Sim& sim) {
  Kokkos::Timer t;
  io::Checkpoint c;
  sim.save(c);
  if (parallel::world().root()) io::write_checkpoint(path_, c);
  sim.add_output_time(t.seconds());
}

template <class ExecSpace>
void Checkpointer<ExecSpace>::end_step(Sim& sim) {
  if (sim.frame_step()) write(sim);
}

template <class ExecSpace>
void Checkpointer<ExecSpace>::finish(Sim& sim) {
  write(sim);
}

template <class ExecSpace>
void Checkpointer<ExecSpace>::summary(nlohmann::json& j, Sim& sim) {
  j["checkpoint"] = sim.failed() ? "checkpoint.bin (the last good one)" : "checkpoint.bin";
}

#define SHOAL_INSTANTIATE_OUTPUTS(SPACE) \
  template class FrameWriter<SPACE>;     \
  template class Checkpointer<SPACE>;
SHOAL_FOR_EACH_EXEC_SPACE(SHOAL_INSTANTIATE_OUTPUTS)

}  // namespace shoal::sim
