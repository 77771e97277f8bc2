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

  void exchange(const double* send, const std::vector<int>& send_count, double* recv,
                const std::vector<int>& recv_count) const override {
    if (static_cast<int>(send_count.size()) != size_ || static_cast<int>(recv_count.size()) != size_)
      throw std::logic_error("shoal::parallel: exchange needs one count per process");
    std::vector<MPI_Request> requests;
    requests.reserve(2 * static_cast<std::size_t>(size_));
    std::size_t at = 0;
    for (int r = 0; r < size_; ++r) {
      const int c = recv_count[std::size_t(r)];
      if (r != rank_ && c > 0) {
        requests.emplace_back();
        MPI_Irecv(recv + at, c, MPI_DOUBLE, r, kTag, MPI_COMM_WORLD, &requests.back());
      }
      at += std::size_t(c);
    }
    at = 0;
    for (int r = 0; r < size_; ++r) {
      const int c = send_count[std::size_t(r)];
      if (r != rank_ && c > 0) {
        requests.emplace_back();
        MPI_Isend(send + at, c, MPI_DOUBLE, r, kTag, MPI_COMM_WORLD, &requests.back());
      }
      at += std::size_t(c);
    }
    MPI_Waitall(static_cast<int>(requests.size()), requests.data(), MPI_STATUSES_IGNORE);
  }

  std::vector<int> exchange_counts(const std::vector<int>& send, int width,
                                   const std::vector<int>& peers) const override {
    if (static_cast<int>(send.size()) != size_ * width)
      throw std::logic_error("shoal::parallel: exchange_counts needs width values per process");
    std::vector<int> recv(send.size(), 0);
    if (peers.empty()) {
      MPI_Alltoall(send.data(), width, MPI_INT, recv.data(), width, MPI_INT, MPI_COMM_WORLD);
      return recv;
    }
    std::vector<MPI_Request> requests;
    requests.reserve(2 * peers.size());
    for (int r : peers) {
      if (r == rank_) continue;
      requests.emplace_back();
      MPI_Irecv(recv.data() + std::size_t(r) * std::size_t(width), width, MPI_INT, r, kTag + 1, MPI_COMM_WORLD,
                &requests.back());
    }
    for (int r : peers) {
      if (r == rank_) continue;
      requests.emplace_back();
      MPI_Isend(send.data() + std::size_t(r) * std::size_t(width), width, MPI_INT, r, kTag + 1, MPI_COMM_WORLD,
                &requests.back());
    }
    for (int k = 0; k < width; ++k)
      recv[std::size_t(rank_) * std::size_t(width) + std::size_t(k)] = send[std::size_t(rank_) * std::size_t(width) + std::size_t(k)];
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

  static constexpr int kTag = 7;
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
