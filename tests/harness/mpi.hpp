// What the MPI test binaries (tests/mpi/, run under mpiexec -n 1..4) share: their main, the
// one-process reference each process builds inside them, and per-grain rows gathered by id.
#pragma once

#include <gtest/gtest.h>

#include <array>
#include <cstddef>
#include <cstdint>
#include <map>
#include <memory>
#include <utility>
#include <vector>

#include <Kokkos_Core.hpp>

#include "kernels/kokkos_compat.hpp"
#include "parallel/communicator.hpp"

namespace shoal::test {

/// f() with the serial communicator installed on this process (the one-process reference that
/// every process builds for itself), the run's communicator installed again afterwards. Any
/// reference to parallel::world() taken before does not survive the swap.
template <class F>
auto on_one_process(F&& f) {
  struct Restore {
    std::unique_ptr<parallel::Communicator> run;
    ~Restore() { parallel::set_world(std::move(run)); }
  } restore{parallel::make_world_communicator()};
  parallel::set_world(std::make_unique<parallel::SerialCommunicator>());
  return f();
}

/// Rows of `Width` values per grain (values: Width per id, in the order of ids) from every
/// process, by global id, on the first process (empty elsewhere).
template <std::size_t Width>
std::map<std::int64_t, std::array<double, Width>> gather_by_id(const std::vector<std::int64_t>& ids,
                                                              const std::vector<double>& values) {
  const auto& w = parallel::world();
  const auto all_ids = w.gather(ids);
  const auto all_values = w.gather(values);
  std::map<std::int64_t, std::array<double, Width>> out;
  for (std::size_t k = 0; k < all_ids.size(); ++k)
    for (std::size_t c = 0; c < Width; ++c) out[all_ids[k]][c] = all_values[Width * k + c];
  return out;
}

/// The binaries' main: MPI, the world communicator, Kokkos; every process runs every test (the
/// collectives need them all), only the first reports, and a failure on any process fails the
/// run on every process.
inline int mpi_test_main(int argc, char** argv) {
  parallel::MpiSession mpi(argc, argv);
  parallel::set_world(parallel::make_world_communicator());
  ::testing::InitGoogleTest(&argc, argv);
  initialize_kokkos(0);
  if (!parallel::world().root()) {
    auto& listeners = ::testing::UnitTest::GetInstance()->listeners();
    delete listeners.Release(listeners.default_result_printer());
  }
  int failed = RUN_ALL_TESTS();
  failed = parallel::world().max(double(failed)) > 0 ? 1 : 0;
  Kokkos::finalize();
  parallel::set_world(nullptr);
  return failed;
}

}  // namespace shoal::test
