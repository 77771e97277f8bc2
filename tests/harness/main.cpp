// GoogleTest main for shoal: initialises Kokkos once for the whole binary.
#include <gtest/gtest.h>

#include "kernels/kokkos_compat.hpp"

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  shoal::initialize_kokkos(0);
  const int result = RUN_ALL_TESTS();
  Kokkos::finalize();
  return result;
}
