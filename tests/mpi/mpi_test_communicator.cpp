// parallel::Communicator over MPI (run under mpiexec -n 1..4 by CTest): every process holds the
// same bits after a sum, and they are the rank-order sum; minima, maxima, gathers in rank
// order, the point-to-point exchange, and the rank grid's coordinates on every process.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "parallel/communicator.hpp"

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

TEST(MpiCommunicator, ExchangeDeliversEachBufferToItsProcess) {
  const auto& w = world();
  std::vector<std::vector<double>> send(std::size_t(w.size()));
  for (int d = 0; d < w.size(); ++d)  // to d: (d + 1) values encoding (from, to, k)
    for (int k = 0; k <= d; ++k) send[std::size_t(d)].push_back(1000.0 * w.rank() + 10.0 * d + k);
  const auto recv = w.exchange(send);
  ASSERT_EQ(int(recv.size()), w.size());
  for (int s = 0; s < w.size(); ++s) {
    ASSERT_EQ(int(recv[std::size_t(s)].size()), w.rank() + 1) << "from " << s;
    for (int k = 0; k <= w.rank(); ++k) EXPECT_EQ(recv[std::size_t(s)][std::size_t(k)], 1000.0 * s + 10.0 * w.rank() + k);
  }
}

TEST(MpiCommunicator, KnownSizeExchangeTalksOnlyToNeighbours) {
  // A ring: each process sends k + 1 values to its right neighbour and to itself, nothing else.
  const auto& w = world();
  const int right = (w.rank() + 1) % w.size(), left = (w.rank() + w.size() - 1) % w.size();
  std::vector<std::vector<double>> send(std::size_t(w.size()));
  send[std::size_t(right)] = {double(w.rank()), 0.5};
  send[std::size_t(w.rank())].push_back(-1.0 - w.rank());
  std::vector<int> expect(std::size_t(w.size()), 0);
  expect[std::size_t(left)] += 2;
  expect[std::size_t(w.rank())] += 1;
  const auto recv = w.exchange_known(send, expect);
  if (w.size() == 1) {
    ASSERT_EQ(recv[0].size(), 3u);  // one process: its own buffer, both messages in it
    return;
  }
  ASSERT_EQ(recv[std::size_t(left)].size(), 2u);
  EXPECT_EQ(recv[std::size_t(left)][0], double(left));
  EXPECT_EQ(recv[std::size_t(left)][1], 0.5);
  ASSERT_EQ(recv[std::size_t(w.rank())].size(), 1u);
  EXPECT_EQ(recv[std::size_t(w.rank())][0], -1.0 - w.rank());
}

}  // namespace
}  // namespace shoal::parallel

int main(int argc, char** argv) {
  shoal::parallel::MpiSession mpi(argc, argv);
  shoal::parallel::set_world(shoal::parallel::make_world_communicator());
  ::testing::InitGoogleTest(&argc, argv);
  // Only the root reports; every process runs every test (the collectives need them all).
  if (!shoal::parallel::world().root()) {
    auto& listeners = ::testing::UnitTest::GetInstance()->listeners();
    delete listeners.Release(listeners.default_result_printer());
  }
  int failed = RUN_ALL_TESTS();
  // A failure on any process fails the run on every process.
  failed = shoal::parallel::world().max(double(failed)) > 0 ? 1 : 0;
  shoal::parallel::set_world(nullptr);
  return failed;
}
