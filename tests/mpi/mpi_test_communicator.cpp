// parallel::Communicator over MPI (run under mpiexec -n 1..4 by CTest): every process holds the
// same bits after a sum, and they are the rank-order sum; minima, maxima, gathers in rank
// order, the point-to-point exchange of host buffers and of Kokkos Views (the own segment
// copied, the counts only between neighbours).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include <Kokkos_Core.hpp>

#include "harness/mpi.hpp"
#include "parallel/communicator.hpp"
#include "parallel/view_exchange.hpp"

namespace shoal::parallel {
namespace {

// A value whose sum depends on the order of the additions (1e16 swallows small terms).
double contribution(int rank) { return rank == 0 ? 1e16 : 1.0 + 0.1 * rank; }

TEST(MpiCommunicator, SumsAreTheRankOrderSumOnEveryProcess) {
  const auto& w = world();
  ASSERT_TRUE(built_with_mpi());
  double v[2] = {contribution(w.rank()), -contribution(w.rank())};
  w.sum(v, 2);
  double expected = 0;
  for (int r = 0; r < w.size(); ++r) expected += contribution(r);
  EXPECT_EQ(v[0], expected);
  EXPECT_EQ(v[1], -expected);
  // Every process holds the same bits: their maximum equals their minimum.
  EXPECT_EQ(w.max(v[0]), w.min(v[0]));
  std::int64_t n[1] = {w.rank() + 1};
  w.sum(n, 1);
  EXPECT_EQ(n[0], std::int64_t(w.size()) * (w.size() + 1) / 2);
}

TEST(MpiCommunicator, MinMaxAnyAll) {
  const auto& w = world();
  EXPECT_EQ(w.min(double(w.rank())), 0.0);
  EXPECT_EQ(w.max(double(w.rank())), double(w.size() - 1));
  EXPECT_TRUE(w.any(w.rank() == w.size() - 1));
  EXPECT_FALSE(w.all(w.rank() > 0));  // process 0 says no
  EXPECT_TRUE(w.all(true));
}

TEST(MpiCommunicator, GatherConcatenatesInRankOrderOnTheRoot) {
  const auto& w = world();
  std::vector<std::int64_t> mine(std::size_t(w.rank()) + 1, w.rank());  // rank r sends r+1 copies of r
  const auto all = w.gather(mine);
  if (!w.root()) {
    EXPECT_TRUE(all.empty());
    return;
  }
  std::vector<std::int64_t> expected;
  for (int r = 0; r < w.size(); ++r) expected.insert(expected.end(), std::size_t(r) + 1, r);
  EXPECT_EQ(all, expected);
}

TEST(MpiCommunicator, ExchangeDeliversEachSegmentToItsProcess) {
  // To process d: d + 1 values encoding (from, to, k); every pair talks, the own segment is the
  // caller's (exchange_views copies it).
  const auto& w = world();
  const int p = w.size(), me = w.rank();
  std::vector<int> send_count(static_cast<std::size_t>(p)), recv_count(static_cast<std::size_t>(p), me + 1);
  std::vector<double> send;
  for (int d = 0; d < p; ++d) {
    send_count[std::size_t(d)] = d + 1;
    for (int k = 0; k <= d; ++k) send.push_back(1000.0 * me + 10.0 * d + k);
  }
  std::vector<double> recv(std::size_t(p) * std::size_t(me + 1), -1.0);
  w.exchange(send.data(), send_count, recv.data(), recv_count);
  for (int s = 0; s < p; ++s)
    for (int k = 0; k <= me; ++k) {
      const double got = recv[std::size_t(s) * std::size_t(me + 1) + std::size_t(k)];
      EXPECT_EQ(got, s == me ? -1.0 : 1000.0 * s + 10.0 * me + k) << "from " << s;
    }
}

TEST(MpiCommunicator, ViewExchangeCopiesTheOwnSegmentAndTalksOnlyToNeighbours) {
  // A ring: each process sends 2 values to its right neighbour and 1 to itself, nothing else;
  // the counts go only between ring neighbours.
  const auto& w = world();
  const int p = w.size(), me = w.rank();
  const int right = (me + 1) % p, left = (me + p - 1) % p;
  std::vector<int> header(static_cast<std::size_t>(p), 0);
  header[std::size_t(right)] += 2;
  header[std::size_t(me)] += 1;
  std::vector<int> peers{left, me, right};
  std::sort(peers.begin(), peers.end());
  peers.erase(std::unique(peers.begin(), peers.end()), peers.end());
  const auto expect = w.exchange_counts(header, 1, peers);
  ASSERT_EQ(int(expect.size()), p);
  for (int s = 0; s < p; ++s) {
    const int want = (s == left ? 2 : 0) + (s == me ? 1 : 0);
    EXPECT_EQ(expect[std::size_t(s)], want) << "from " << s;
  }
  // The payloads, in process order.
  std::vector<double> out;
  for (int d = 0; d < p; ++d) {
    if (d == me) out.push_back(-1.0 - me);
    if (d == right) {
      out.push_back(double(me));
      out.push_back(0.5);
    }
  }
  using Space = Kokkos::DefaultExecutionSpace;
  Kokkos::View<double*, Space::memory_space> send("send", out.size()), recv("recv", 3);
  auto hs = Kokkos::create_mirror_view(send);
  for (std::size_t k = 0; k < out.size(); ++k) hs(k) = out[k];
  Kokkos::deep_copy(send, hs);
  exchange_views(Space(), w, send, header, recv, expect);
  auto hr = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), recv);
  std::vector<double> want;
  for (int s = 0; s < p; ++s) {
    if (s == me) want.push_back(-1.0 - me);
    if (s == left) {
      want.push_back(double(left));
      want.push_back(0.5);
    }
  }
  for (std::size_t k = 0; k < 3; ++k) EXPECT_EQ(hr(k), want[k]) << k;
}

}  // namespace
}  // namespace shoal::parallel

int main(int argc, char** argv) { return shoal::test::mpi_test_main(argc, argv); }
