// The backend a test binary was compiled for (category pattern: each test
// source is compiled once per enabled Kokkos backend, see tests/CMakeLists.txt).
#pragma once

#include <Kokkos_Core.hpp>

#ifndef SHOAL_TEST_EXEC_SPACE
#error "compile tests through tests/CMakeLists.txt, which defines SHOAL_TEST_EXEC_SPACE"
#endif

namespace shoal::test {
using ExecSpace = SHOAL_TEST_EXEC_SPACE;
using MemorySpace = ExecSpace::memory_space;
}  // namespace shoal::test
