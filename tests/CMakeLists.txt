# Each test source is compiled once per enabled Kokkos backend; tests that need
# no Kokkos at all (io, parser) are compiled once. CTest labels come from the folder.
find_package(GTest REQUIRED)
include(GoogleTest)

set(SHOAL_TEST_BACKENDS "")
if(Kokkos_ENABLE_SERIAL)
  list(APPEND SHOAL_TEST_BACKENDS "serial=Kokkos::Serial")
endif()
if(Kokkos_ENABLE_OPENMP)
  list(APPEND SHOAL_TEST_BACKENDS "openmp=Kokkos::OpenMP")
endif()
if(Kokkos_ENABLE_CUDA)
  list(APPEND SHOAL_TEST_BACKENDS "cuda=Kokkos::Cuda")
endif()
if(Kokkos_ENABLE_HIP)
  # Kokkos 3.x keeps HIP in Kokkos::Experimental (kernels/kokkos_compat.hpp does the same).
  if(Kokkos_VERSION VERSION_LESS 4.0)
    list(APPEND SHOAL_TEST_BACKENDS "hip=Kokkos::Experimental::HIP")
  else()
    list(APPEND SHOAL_TEST_BACKENDS "hip=Kokkos::HIP")
  endif()
endif()

set(SHOAL_TEST_ENV "OMP_PROC_BIND=spread;OMP_PLACES=threads;SHOAL_BUILD_DIR=${CMAKE_BINARY_DIR};SHOAL_SOURCE_DIR=${CMAKE_SOURCE_DIR}")

foreach(category unit verification regression)
  file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${category}/*.cpp)
  set(backend_sources "")
  set(plain_sources "")
  foreach(src ${sources})
    get_filename_component(base ${src} NAME)
    if(base MATCHES "^host_")
      list(APPEND plain_sources ${src})
    else()
      list(APPEND backend_sources ${src})
    endif()
  endforeach()
  if(plain_sources)
    add_executable(${category}_host ${plain_sources} ${CMAKE_CURRENT_SOURCE_DIR}/harness/main.cpp)
    target_link_libraries(${category}_host PRIVATE shoal_core GTest::gtest)
    target_include_directories(${category}_host PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
    target_compile_definitions(${category}_host PRIVATE SHOAL_TEST_EXEC_SPACE=Kokkos::DefaultHostExecutionSpace)
    gtest_discover_tests(${category}_host TEST_PREFIX "${category}.host." DISCOVERY_TIMEOUT 60 DISCOVERY_MODE PRE_TEST
                         PROPERTIES LABELS ${category} ENVIRONMENT "${SHOAL_TEST_ENV}")
  endif()
  if(backend_sources)
    foreach(pair ${SHOAL_TEST_BACKENDS})
      string(REPLACE "=" ";" parts ${pair})
      list(GET parts 0 tag)
      list(GET parts 1 space)
      set(target ${category}_${tag})
      add_executable(${target} ${backend_sources} ${CMAKE_CURRENT_SOURCE_DIR}/harness/main.cpp)
      target_link_libraries(${target} PRIVATE shoal_core GTest::gtest)
      target_include_directories(${target} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
      target_compile_definitions(${target} PRIVATE SHOAL_TEST_EXEC_SPACE=${space})
      # Threaded backends take every core: ctest -j must not oversubscribe them
      # (an OpenMP barrier with a descheduled thread costs milliseconds).
      set(procs 1)
      if(tag STREQUAL "openmp")
        set(procs 2)
      endif()
      gtest_discover_tests(${target} TEST_PREFIX "${category}.${tag}." DISCOVERY_TIMEOUT 60 DISCOVERY_MODE PRE_TEST
                           PROPERTIES LABELS ${category} PROCESSORS ${procs}
                           ENVIRONMENT "${SHOAL_TEST_ENV};OMP_NUM_THREADS=${procs}")
    endforeach()
  endif()
endforeach()

# CLI and results contract, through the real binary.
# Debian's python3 carries numpy/h5py (a pyenv python on PATH may not).
if(EXISTS /usr/bin/python3 AND NOT Python3_EXECUTABLE)
  set(Python3_EXECUTABLE /usr/bin/python3)
endif()
find_package(Python3 REQUIRED COMPONENTS Interpreter)
add_test(NAME regression.cli
         COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/regression/test_cli.py
                 $<TARGET_FILE:shoal> ${CMAKE_SOURCE_DIR})
set_tests_properties(regression.cli PROPERTIES LABELS regression PROCESSORS 2 ENVIRONMENT "${SHOAL_TEST_ENV}")

# Scenes end to end: column preparation + dry collapse, CFD-DEM settling grain.
add_test(NAME regression.collapse
         COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/regression/test_collapse.py
                 $<TARGET_FILE:shoal> ${CMAKE_SOURCE_DIR})
# One thread: the collapse is chaotic, so its numbers are those of a fixed thread count.
set_tests_properties(regression.collapse PROPERTIES LABELS regression PROCESSORS 1
                     ENVIRONMENT "${SHOAL_TEST_ENV};OMP_NUM_THREADS=1")
# Dense and loose tiny columns in air and in a viscosity-scaled pore fluid: the sign
# of the early excess pore pressure, wet < dry, no grain lost, restart. One thread, as above.
add_test(NAME regression.wet_collapse
         COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/regression/test_wet_collapse.py
                 $<TARGET_FILE:shoal> ${CMAKE_SOURCE_DIR})
set_tests_properties(regression.wet_collapse PROPERTIES LABELS regression PROCESSORS 1
                     ENVIRONMENT "${SHOAL_TEST_ENV};OMP_NUM_THREADS=1")
# A tiny loose column poured without aids stands 0.2 s under mu = 0.5; one poured with them does not.
add_test(NAME regression.loose_stands
         COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/regression/test_loose_stands.py
                 $<TARGET_FILE:shoal> ${CMAKE_SOURCE_DIR})
set_tests_properties(regression.loose_stands PROPERTIES LABELS regression PROCESSORS 1
                     ENVIRONMENT "${SHOAL_TEST_ENV};OMP_NUM_THREADS=1")
add_test(NAME regression.rheology
         COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/regression/test_rheology.py
                 $<TARGET_FILE:shoal> ${CMAKE_SOURCE_DIR})
set_tests_properties(regression.rheology PROPERTIES LABELS regression PROCESSORS 1
                     ENVIRONMENT "${SHOAL_TEST_ENV};OMP_NUM_THREADS=1")
add_test(NAME regression.poromechanics
         COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/regression/test_poromechanics.py
                 $<TARGET_FILE:shoal> ${CMAKE_SOURCE_DIR})
set_tests_properties(regression.poromechanics PROPERTIES LABELS regression PROCESSORS 1
                     ENVIRONMENT "${SHOAL_TEST_ENV};OMP_NUM_THREADS=1")
add_test(NAME regression.coupling
         COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/regression/test_coupling.py
                 $<TARGET_FILE:shoal> ${CMAKE_SOURCE_DIR})
set_tests_properties(regression.coupling PROPERTIES LABELS regression PROCESSORS 1
                     ENVIRONMENT "${SHOAL_TEST_ENV};OMP_NUM_THREADS=1")

# Distributed runs (where CMake found MPI): each test binary under mpiexec on 1 to 4 processes,
# one thread each; beyond 2 processes the 2-core machines oversubscribe (correctness only). A
# timeout on every one: a hang at a collective fails instead of waiting.
if(SHOAL_HAVE_MPI)
  find_program(SHOAL_MPIEXEC NAMES mpiexec mpirun)
  set(SHOAL_MPI_ENV "${SHOAL_TEST_ENV};OMP_NUM_THREADS=1;OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1")
  file(GLOB mpi_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/mpi/*.cpp)
  foreach(src ${mpi_sources})
    get_filename_component(name ${src} NAME_WE)
    string(REGEX REPLACE "^mpi_test_" "" short ${name})
    add_executable(${name} ${src})
    target_link_libraries(${name} PRIVATE shoal_core GTest::gtest)
    target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
    foreach(np 1 2 3 4)
      add_test(NAME mpi.${short}.np${np} COMMAND ${SHOAL_MPIEXEC} --oversubscribe -n ${np} $<TARGET_FILE:${name}>)
      set(procs ${np})
      if(np GREATER 2)
        set(procs 2)
      endif()
      set_tests_properties(mpi.${short}.np${np} PROPERTIES LABELS mpi TIMEOUT 120 PROCESSORS ${procs}
                           ENVIRONMENT "${SHOAL_MPI_ENV}")
    endforeach()
  endforeach()
  add_test(NAME mpi.cli COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/regression/test_mpi_cli.py
                                $<TARGET_FILE:shoal> ${CMAKE_SOURCE_DIR} ${SHOAL_MPIEXEC})
  set_tests_properties(mpi.cli PROPERTIES LABELS mpi TIMEOUT 600 PROCESSORS 2 ENVIRONMENT "${SHOAL_MPI_ENV}")
endif()
