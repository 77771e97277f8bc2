cmake_minimum_required(VERSION 3.16)
project(shoal VERSION 0.1.0 LANGUAGES C CXX)

option(SHOAL_ENABLE_TESTS "Build the GoogleTest suite" ON)
option(SHOAL_ENABLE_PERF "Build the benchmark programs in perf/" ON)
option(SHOAL_ENABLE_GBENCH "With SHOAL_ENABLE_PERF: the Google Benchmark micro-benchmarks too, where found" ON)
set(SHOAL_SANITIZE "" CACHE STRING "Sanitizers to build with, e.g. address,undefined")
option(SHOAL_ENABLE_MPI "Distributed runs over MPI where MPI is installed" ON)
option(SHOAL_ENABLE_HYPRE "The hypre pressure solve (fluid.pressure_solver = hypre_pfmg | hypre_smg) where MPI and hypre are installed" ON)
option(SHOAL_DEVICE_AWARE_MPI "Hand device buffers to MPI directly (a CUDA- or ROCm-aware MPI); off: through host copies" OFF)
option(SHOAL_NATIVE "Tune for the build machine's CPU (-march=native); off for portable binaries" ON)
option(SHOAL_STRICT_FP "No contraction of multiply-adds (-ffp-contract=off): a run's bits do not depend on when it is observed or restarted; about 3% slower" OFF)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

find_package(Kokkos 3.4 REQUIRED)
# Kokkos Kernels: BLAS-1 for the Krylov solver of the fluid layer; optional until then,
# so a user's own Kokkos 4.x without Kernels builds the DEM code.
find_package(KokkosKernels QUIET)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(HDF5 REQUIRED COMPONENTS C)
find_package(tomlplusplus REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)

add_compile_options(-Wall -Wextra)
# sqrt without the errno branch: shoal never reads errno (about +10% in the contact kernel).
add_compile_options(-fno-math-errno)
if(SHOAL_NATIVE)
  include(CheckCXXCompilerFlag)
  check_cxx_compiler_flag(-march=native SHOAL_HAS_MARCH_NATIVE)
  if(SHOAL_HAS_MARCH_NATIVE)
    add_compile_options(-march=native)
  endif()
endif()
if(SHOAL_STRICT_FP)
  # The compiler contracts a*b+c into one fused multiply-add per inlining context: the kick
  # deferred into the next step and the same kick applied when a log row, frame or checkpoint
  # observes the velocities can then round differently (docs/validation.md, "Restarts").
  add_compile_options(-ffp-contract=off)
endif()
if(SHOAL_SANITIZE)
  add_compile_options(-fsanitize=${SHOAL_SANITIZE} -fno-omit-frame-pointer)
  add_link_options(-fsanitize=${SHOAL_SANITIZE})
endif()

# Version and commit baked in at configure time (re-run when HEAD moves); summary.json reports both.
execute_process(COMMAND git rev-parse --short=12 HEAD WORKING_DIRECTORY ${CMAKE_SOURCE_DIR}
                OUTPUT_VARIABLE SHOAL_GIT_COMMIT OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
if(NOT SHOAL_GIT_COMMIT)
  set(SHOAL_GIT_COMMIT "unknown")
else()
  # Re-run this configure step when HEAD moves (a commit, a checkout), so that a build made
  # after a commit reports that commit, not the one the build folder was configured at.
  execute_process(COMMAND git rev-parse --git-path HEAD WORKING_DIRECTORY ${CMAKE_SOURCE_DIR}
                  OUTPUT_VARIABLE _shoal_head OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
  execute_process(COMMAND git symbolic-ref -q HEAD WORKING_DIRECTORY ${CMAKE_SOURCE_DIR}
                  OUTPUT_VARIABLE _shoal_ref OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
  set(_shoal_git_files ${_shoal_head})
  if(_shoal_ref)
    execute_process(COMMAND git rev-parse --git-path ${_shoal_ref} WORKING_DIRECTORY ${CMAKE_SOURCE_DIR}
                    OUTPUT_VARIABLE _shoal_ref_file OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
    list(APPEND _shoal_git_files ${_shoal_ref_file})
  endif()
  execute_process(COMMAND git rev-parse --git-path packed-refs WORKING_DIRECTORY ${CMAKE_SOURCE_DIR}
                  OUTPUT_VARIABLE _shoal_packed OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
  list(APPEND _shoal_git_files ${_shoal_packed})
  foreach(_f IN LISTS _shoal_git_files)
    if(NOT IS_ABSOLUTE "${_f}")
      set(_f "${CMAKE_SOURCE_DIR}/${_f}")
    endif()
    if(EXISTS "${_f}")
      set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS "${_f}")
    endif()
  endforeach()
endif()
configure_file(src/core/version.hpp.in ${CMAKE_BINARY_DIR}/generated/shoal/version.hpp @ONLY)

file(GLOB_RECURSE SHOAL_CORE_SOURCES CONFIGURE_DEPENDS
     ${CMAKE_SOURCE_DIR}/src/core/*.cpp ${CMAKE_SOURCE_DIR}/src/dem/*.cpp
     ${CMAKE_SOURCE_DIR}/src/io/*.cpp ${CMAKE_SOURCE_DIR}/src/analysis/*.cpp
     ${CMAKE_SOURCE_DIR}/src/cfd/*.cpp ${CMAKE_SOURCE_DIR}/src/coupling/*.cpp
     ${CMAKE_SOURCE_DIR}/src/sim/*.cpp ${CMAKE_SOURCE_DIR}/src/parallel/*.cpp)
add_library(shoal_core ${SHOAL_CORE_SOURCES})
# The scene parser is plain host C++ (toml++, no Kokkos). With a CUDA Kokkos the
# project compiler is nvcc_wrapper, whose front end cannot parse toml++: send
# these files straight to the host compiler.
if(Kokkos_ENABLE_CUDA)
  set_source_files_properties(src/core/scene.cpp src/core/scene_reader.cpp PROPERTIES COMPILE_OPTIONS "--host-only")
endif()
target_include_directories(shoal_core PUBLIC ${CMAKE_SOURCE_DIR}/src ${CMAKE_SOURCE_DIR}
                                             ${CMAKE_BINARY_DIR}/generated)
target_link_libraries(shoal_core PUBLIC Kokkos::kokkos Eigen3::Eigen
                                        HDF5::HDF5 tomlplusplus::tomlplusplus
                                        nlohmann_json::nlohmann_json)

# Kokkos Kernels BLAS-1 drives the pressure solver's Krylov vectors when present
# (src/cfd/blas1.hpp falls back to plain Kokkos reductions otherwise). The
# LayoutRight-only instantiation build of Kokkos Kernels 3.4.01 leaves unused
# LayoutLeft symbols undefined in libkokkoskernels.so; shoal never calls them, so
# links must not insist on resolving a shared library's every symbol.
if(TARGET Kokkos::kokkoskernels)
  message(STATUS "shoal: Kokkos Kernels found: BLAS-1 for the Krylov solver")
  target_link_libraries(shoal_core PUBLIC Kokkos::kokkoskernels)
  target_compile_definitions(shoal_core PUBLIC SHOAL_HAVE_KOKKOS_KERNELS)
  target_link_options(shoal_core INTERFACE -Wl,--allow-shlib-undefined)
else()
  message(STATUS "shoal: Kokkos Kernels not found: plain Kokkos BLAS-1 for the Krylov solver")
endif()

# MPI (Debian: libopenmpi-dev): distributed runs, parallel::Communicator over MPI_COMM_WORLD.
# Optional: without it every run is one process.
if(SHOAL_ENABLE_MPI)
  find_package(MPI COMPONENTS CXX QUIET)
endif()
if(MPI_CXX_FOUND)
  message(STATUS "shoal: MPI ${MPI_CXX_VERSION} found: distributed runs")
  # Only the communicator includes mpi.h; the rest of the code sees parallel::Communicator.
  set_source_files_properties(src/parallel/mpi_communicator.cpp PROPERTIES COMPILE_DEFINITIONS SHOAL_HAVE_MPI
                              INCLUDE_DIRECTORIES "${MPI_CXX_INCLUDE_DIRS}")
  target_link_libraries(shoal_core PUBLIC ${MPI_CXX_LIBRARIES})
  set(SHOAL_HAVE_MPI ON)
  if(SHOAL_DEVICE_AWARE_MPI)
    target_compile_definitions(shoal_core PUBLIC SHOAL_DEVICE_AWARE_MPI)
    message(STATUS "shoal: device buffers go to MPI directly (SHOAL_DEVICE_AWARE_MPI)")
  endif()
else()
  message(STATUS "shoal: MPI not found or disabled: every run is one process")
  set(SHOAL_HAVE_MPI OFF)
endif()

# hypre (Debian: libhypre-dev, built on OpenMPI): the distributed pressure solve's second
# candidate, Struct PCG + PFMG/SMG (src/cfd/hypre_poisson.cpp). Needs MPI; optional.
set(SHOAL_HAVE_HYPRE OFF)
if(SHOAL_ENABLE_HYPRE AND SHOAL_HAVE_MPI)
  find_path(HYPRE_INCLUDE_DIR HYPRE_struct_ls.h PATH_SUFFIXES hypre)
  find_library(HYPRE_LIBRARY NAMES HYPRE)
  if(HYPRE_INCLUDE_DIR AND HYPRE_LIBRARY)
    message(STATUS "shoal: hypre found (${HYPRE_LIBRARY}): fluid.pressure_solver = hypre_pfmg | hypre_smg")
    set_source_files_properties(src/cfd/hypre_poisson.cpp PROPERTIES COMPILE_DEFINITIONS SHOAL_HAVE_HYPRE
                                INCLUDE_DIRECTORIES "${HYPRE_INCLUDE_DIR};${MPI_CXX_INCLUDE_DIRS}")
    target_link_libraries(shoal_core PUBLIC ${HYPRE_LIBRARY})
    set(SHOAL_HAVE_HYPRE ON)
  endif()
endif()
if(NOT SHOAL_HAVE_HYPRE)
  message(STATUS "shoal: hypre not found or disabled (or no MPI): the multigrid pressure solve only")
endif()

add_executable(shoal src/app/main.cpp)
target_link_libraries(shoal PRIVATE shoal_core CLI11::CLI11)

if(SHOAL_ENABLE_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(SHOAL_ENABLE_PERF)
  add_subdirectory(perf)
endif()
