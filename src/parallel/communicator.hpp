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
#include <string>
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
  /// Point to point over flat buffers: `send` holds the values for process 0, then those for
  /// process 1, ... (send_count[r] for process r); `recv` gets recv_count[s] values from each
  /// process s, in the same order. A message goes only where a count is non-zero, so processes
  /// that share nothing exchange nothing; this process's own segment is left to the caller
  /// (parallel::exchange_views copies it). Every process whose counts are non-zero takes part.
  /// The pointers are host memory, or device memory where device_aware_mpi() holds.
  virtual void exchange(const double* send, const std::vector<int>& send_count, double* recv,
                        const std::vector<int>& recv_count) const = 0;
  /// `width` integers for each process (send: size() x width, process r's at r x width): returns
  /// what each process sent to this one (size() x width). With `peers` empty every process
  /// talks to every other (a collective); otherwise only the listed processes do (each must
  /// list the other, and every entry for a process not listed reads 0). This process's own
  /// entry is copied.
  virtual std::vector<int> exchange_counts(const std::vector<int>& send, int width,
                                           const std::vector<int>& peers) const = 0;
  /// Ends every process of the run with `message` on this one's standard error (an error on
  /// one process must not leave the others waiting at a collective).
  virtual void abort(const std::string& message) const = 0;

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
  void exchange(const double*, const std::vector<int>&, double*, const std::vector<int>&) const override {}
  std::vector<int> exchange_counts(const std::vector<int>& send, int, const std::vector<int>&) const override {
    return send;
  }
  void abort(const std::string&) const override {}
  using Communicator::max;
  using Communicator::min;
  using Communicator::sum;
};

/// MPI for the lifetime of the application (MPI_Init_thread, funnelled: only the thread that
/// steps the run calls MPI; MPI_Finalize at the end); nothing in a build without MPI. A
/// process started without mpirun is a run of one process.
class MpiSession {
 public:
  MpiSession(int& argc, char**& argv);
  ~MpiSession();
  MpiSession(const MpiSession&) = delete;
  MpiSession& operator=(const MpiSession&) = delete;

 private:
  bool started_ = false;
};

/// MPI_COMM_WORLD when shoal was built with MPI (SHOAL_HAVE_MPI) and MPI is initialised,
/// else the serial communicator.
std::unique_ptr<Communicator> make_world_communicator();
/// Whether this build has MPI.
bool built_with_mpi();
/// Whether this build hands device pointers to MPI (CMake SHOAL_DEVICE_AWARE_MPI: a CUDA- or
/// ROCm-aware MPI); otherwise buffers in device memory go through host copies.
constexpr bool device_aware_mpi() {
#ifdef SHOAL_DEVICE_AWARE_MPI
  return true;
#else
  return false;
#endif
}

/// The communicator of this process's run (serial unless the application installed another).
const Communicator& world();
/// Installs the run's communicator (the application, once, before building a system).
void set_world(std::unique_ptr<Communicator> comm);
/// The processes a fluid grid is split over, for the fluid's own reductions (CFL, continuity,
/// energy, the pressure solve's dot products and mean). Every process holds the whole grid
/// (a distributed CFD-DEM run sums the grains' deposits over world(): coupling/coupler.cpp),
/// so this is the serial communicator: each process reduces its own, complete copy.
const Communicator& grid_world();

}  // namespace shoal::parallel
