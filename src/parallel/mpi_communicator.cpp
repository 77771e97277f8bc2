// parallel::Communicator over MPI_COMM_WORLD (built when CMake finds MPI: SHOAL_HAVE_MPI).
//
// Sums are not left to MPI_Allreduce, whose combination order depends on the algorithm the
// library picks: every process gathers every process's values and adds them in rank order,
// so all processes hold the same bits and a run's decisions (the rebuild trigger, the stop
// rules) are the same everywhere. The values reduced are a handful of numbers per call.
#include "parallel/communicator.hpp"

#include <algorithm>
#include <cstdio>
#include <stdexcept>

#ifdef SHOAL_HAVE_MPI
#include <mpi.h>
#endif

namespace shoal::parallel {

#ifdef SHOAL_HAVE_MPI
namespace {

class MpiCommunicator final : public Communicator {
 public:
  MpiCommunicator() {
    MPI_Comm_rank(MPI_COMM_WORLD, &rank_);
    MPI_Comm_size(MPI_COMM_WORLD, &size_);
  }
  int rank() const override { return rank_; }
  int size() const override { return size_; }

  void sum(double* values, int count) const override { combine(values, count, MPI_DOUBLE, 0); }
  void sum(std::int64_t* values, int count) const override { combine(values, count, MPI_INT64_T, 0); }
  void min(double* values, int count) const override { combine(values, count, MPI_DOUBLE, 1); }
  void max(double* values, int count) const override { combine(values, count, MPI_DOUBLE, 2); }

  std::vector<double> gather(const std::vector<double>& local) const override { return gather_as(local, MPI_DOUBLE); }
  std::vector<std::int64_t> gather(const std::vector<std::int64_t>& local) const override {
    return gather_as(local, MPI_INT64_T);
  }

  std::vector<std::vector<double>> exchange(const std::vector<std::vector<double>>& send) const override {
    if (static_cast<int>(send.size()) != size_) throw std::logic_error("shoal::parallel: exchange needs one buffer per process");
    std::vector<int> send_counts(size_), recv_counts(size_), sdispl(size_ + 1, 0), rdispl(size_ + 1, 0);
    for (int r = 0; r < size_; ++r) send_counts[r] = static_cast<int>(send[r].size());
    MPI_Alltoall(send_counts.data(), 1, MPI_INT, recv_counts.data(), 1, MPI_INT, MPI_COMM_WORLD);
    for (int r = 0; r < size_; ++r) {
      sdispl[r + 1] = sdispl[r] + send_counts[r];
      rdispl[r + 1] = rdispl[r] + recv_counts[r];
    }
    std::vector<double> out(static_cast<std::size_t>(sdispl[size_])), in(static_cast<std::size_t>(rdispl[size_]));
    for (int r = 0; r < size_; ++r) std::copy(send[r].begin(), send[r].end(), out.begin() + sdispl[r]);
    MPI_Alltoallv(out.data(), send_counts.data(), sdispl.data(), MPI_DOUBLE, in.data(), recv_counts.data(),
                  rdispl.data(), MPI_DOUBLE, MPI_COMM_WORLD);
    std::vector<std::vector<double>> recv(static_cast<std::size_t>(size_));
    for (int r = 0; r < size_; ++r) recv[r].assign(in.begin() + rdispl[r], in.begin() + rdispl[r + 1]);
    return recv;
  }

  std::vector<std::vector<double>> exchange_known(const std::vector<std::vector<double>>& send,
                                                  const std::vector<int>& recv_counts) const override {
    if (static_cast<int>(send.size()) != size_ || static_cast<int>(recv_counts.size()) != size_)
      throw std::logic_error("shoal::parallel: exchange_known needs one buffer and one count per process");
    std::vector<std::vector<double>> recv(static_cast<std::size_t>(size_));
    std::vector<MPI_Request> requests;
    requests.reserve(2 * static_cast<std::size_t>(size_));
    for (int r = 0; r < size_; ++r) {
      recv[std::size_t(r)].resize(std::size_t(recv_counts[std::size_t(r)]));
      if (r == rank_ || recv_counts[std::size_t(r)] == 0) continue;
      requests.emplace_back();
      MPI_Irecv(recv[std::size_t(r)].data(), recv_counts[std::size_t(r)], MPI_DOUBLE, r, 7, MPI_COMM_WORLD,
                &requests.back());
    }
    for (int r = 0; r < size_; ++r) {
      if (r == rank_ || send[std::size_t(r)].empty()) continue;
      requests.emplace_back();
      MPI_Isend(send[std::size_t(r)].data(), static_cast<int>(send[std::size_t(r)].size()), MPI_DOUBLE, r, 7,
                MPI_COMM_WORLD, &requests.back());
    }
    recv[std::size_t(rank_)] = send[std::size_t(rank_)];  // periodic images of this process's own grains
    MPI_Waitall(static_cast<int>(requests.size()), requests.data(), MPI_STATUSES_IGNORE);
    return recv;
  }

  void abort(const std::string& message) const override {
    std::fprintf(stderr, "%s (process %d of %d; ending the run on every process)\n", message.c_str(), rank_, size_);
    std::fflush(stderr);
    MPI_Abort(MPI_COMM_WORLD, 2);
  }

  using Communicator::max;
  using Communicator::min;
  using Communicator::sum;

 private:
  template <class T>
  void combine(T* values, int count, MPI_Datatype type, int op) const {
    if (size_ == 1 || count == 0) return;
    std::vector<T> all(std::size_t(count) * std::size_t(size_));
    MPI_Allgather(values, count, type, all.data(), count, type, MPI_COMM_WORLD);
    for (int k = 0; k < count; ++k) {
      T v = all[std::size_t(k)];
      for (int r = 1; r < size_; ++r) {
        const T x = all[std::size_t(r) * std::size_t(count) + std::size_t(k)];
        v = op == 0 ? v + x : (op == 1 ? (x < v ? x : v) : (x > v ? x : v));
      }
      values[k] = v;
    }
  }

  template <class T>
  std::vector<T> gather_as(const std::vector<T>& local, MPI_Datatype type) const {
    int n = static_cast<int>(local.size());
    std::vector<int> counts(static_cast<std::size_t>(size_)), displ(static_cast<std::size_t>(size_) + 1, 0);
    MPI_Gather(&n, 1, MPI_INT, counts.data(), 1, MPI_INT, 0, MPI_COMM_WORLD);
    for (int r = 0; r < size_; ++r) displ[std::size_t(r) + 1] = displ[std::size_t(r)] + counts[std::size_t(r)];
    std::vector<T> out(rank_ == 0 ? std::size_t(displ[std::size_t(size_)]) : 0);
    MPI_Gatherv(local.data(), n, type, out.data(), counts.data(), displ.data(), type, 0, MPI_COMM_WORLD);
    return out;
  }

  int rank_ = 0, size_ = 1;
};

}  // namespace

MpiSession::MpiSession(int& argc, char**& argv) {
  int provided = 0;
  MPI_Init_thread(&argc, &argv, MPI_THREAD_FUNNELED, &provided);
  started_ = true;
}
MpiSession::~MpiSession() {
  int down = 0;
  MPI_Finalized(&down);
  if (started_ && !down) MPI_Finalize();
}

std::unique_ptr<Communicator> make_world_communicator() {
  int up = 0;
  MPI_Initialized(&up);
  if (!up) return std::make_unique<SerialCommunicator>();
  return std::make_unique<MpiCommunicator>();
}
bool built_with_mpi() { return true; }
#else
MpiSession::MpiSession(int&, char**&) {}
MpiSession::~MpiSession() = default;
std::unique_ptr<Communicator> make_world_communicator() { return std::make_unique<SerialCommunicator>(); }
bool built_with_mpi() { return false; }
#endif

}  // namespace shoal::parallel
