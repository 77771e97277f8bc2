// The run's snapshots: particle frames (particles_NNNNNN.h5 + particles.xmf, with the fluid's
// fields_NNNNNN.h5 + fields.xmf in a CFD-DEM run) at output.interval, and checkpoint.bin,
// rewritten atomically beside every frame and at the end of the run.
#pragma once

#include <string>

#include "io/xdmf.hpp"
#include "sim/observer.hpp"

namespace shoal::sim {

/// Name of particle frame k ("particles_%06d.h5").
std::string particle_frame_name(int k);

template <class ExecSpace>
class FrameWriter final : public Observer<ExecSpace> {
 public:
  using typename Observer<ExecSpace>::Sim;
  explicit FrameWriter(const Sim& sim);
  /// Particle frames written, this run's and (a restart) the earlier run's.
  int frames() const { return frames_; }
  void start(Sim& sim) override;
  void end_step(Sim& sim) override;
  void finish(Sim& sim) override;
  /// Keys "run.frames", "run.field_frames".
  void save(io::Checkpoint& c) const override;
  void restore(const io::Checkpoint& c, Sim& sim) override;
  /// "frames"; "last_good_frame" after a failure.
  void summary(nlohmann::json& j, Sim& sim) override;

 private:
  void write(Sim& sim);
  io::XdmfParticleSeries xdmf_;
  io::XdmfGridSeries fields_xdmf_;
  int frames_ = 0, field_frames_ = 0;
};

/// The keys every checkpoint.bin holds whether or not the scene has the observer that fills
/// them (the restart format fixes them), at their neutral values; Simulation::save writes them
/// first and the observers present overwrite theirs: "run.observers" (slots 0-2 the runout's
/// at-rest watch, slot 3 the preparation's trim time), "run.prep_phase", "run.trimmed",
/// "probes.stats", "probes.counts".
void checkpoint_fixed_keys(io::Checkpoint& c);

/// checkpoint.bin: every key of the systems and the observers (Simulation::save), written by
/// the root process beside each particle frame and at the end. Must follow the FrameWriter
/// and every other observer that writes at end_step or finish (their counts go in the file).
template <class ExecSpace>
class Checkpointer final : public Observer<ExecSpace> {
 public:
  using typename Observer<ExecSpace>::Sim;
  explicit Checkpointer(const Sim& sim);
  void end_step(Sim& sim) override;
  void finish(Sim& sim) override;
  /// "checkpoint".
  void summary(nlohmann::json& j, Sim& sim) override;

 private:
  void write(Sim& sim);
  std::string path_;
};

}  // namespace shoal::sim
