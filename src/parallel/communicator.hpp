// The one interface every global decision of a run goes through.
//
// A run decides things that must come out the same on every process of a distributed run:
// when to rebuild the neighbour list (the largest displacement), the time step, the stop
// rules (kinetic energy, deposit at rest), the wall and gate forces, the energies and
// diagnostics, the pressure solve's dot products and its mean removal. Each of those takes
// its local value (a Kokkos reduction over this process's grains or cells) and passes it
// through a Communicator, which combines the values of all processes. The serial
// implementation returns its input; a distributed one (MPI) is one more implementation of
// this class, and no caller changes.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

namespace shoal::parallel {

class Communicator {
 public:
  virtual ~Communicator() = default;
  /// This process's index in [0, size()) and the number of processes.
  virtual int rank() const = 0;
  virtual int size() const = 0;
  /// Element-wise sums, minima and maxima over all processes, in place (every process gets
  /// the result). Sums are combined in rank order, so every process holds the same bits.
  virtual void sum(double* values, int count) const = 0;
  virtual void sum(std::int64_t* values, int count) const = 0;
  virtual void min(double* values, int count) const = 0;
  virtual void max(double* values, int count) const = 0;
  /// Every process's `local` rows, concatenated in rank order, on process 0 (empty elsewhere):
  /// host output (frames, packings, checkpoints) written by one process.
  virtual std::vector<double> gather(const std::vector<double>& local) const = 0;
  virtual std::vector<std::int64_t> gather(const std::vector<std::int64_t>& local) const = 0;

  double sum(double v) const { sum(&v, 1); return v; }
  std::int64_t sum(std::int64_t v) const { sum(&v, 1); return v; }
  double min(double v) const { min(&v, 1); return v; }
  double max(double v) const { max(&v, 1); return v; }
  /// Whether `flag` holds on any process / on every process.
  bool any(bool flag) const { return max(flag ? 1.0 : 0.0) > 0.5; }
  bool all(bool flag) const { return min(flag ? 1.0 : 0.0) > 0.5; }
  bool root() const { return rank() == 0; }
};

/// One process: every reduction is its input.
class SerialCommunicator final : public Communicator {
 public:
  int rank() const override { return 0; }
  int size() const override { return 1; }
  void sum(double*, int) const override {}
  void sum(std::int64_t*, int) const override {}
  void min(double*, int) const override {}
  void max(double*, int) const override {}
  std::vector<double> gather(const std::vector<double>& local) const override { return local; }
  std::vector<std::int64_t> gather(const std::vector<std::int64_t>& local) const override { return local; }
  using Communicator::max;
  using Communicator::min;
  using Communicator::sum;
};

/// The communicator of this process's run (serial unless the application installed another).
const Communicator& world();
/// Installs the run's communicator (the application, once, before building a system).
void set_world(std::unique_ptr<Communicator> comm);

}  // namespace shoal::parallel
