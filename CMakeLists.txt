cmake_minimum_required(VERSION 3.25)
project(hybridlearn VERSION 0.1.0 DESCRIPTION "Low-dimensional learning for complex robots: a vectorised hybrid-system trainer" LANGUAGES CXX)

option(HYBRIDLEARN_BUILD_TESTS "Build the GoogleTest suite" ON)
option(HYBRIDLEARN_BUILD_BENCH "Build the Google Benchmark suite" ON)
option(HYBRIDLEARN_FUZZ "Build the libFuzzer targets in tests/fuzz (needs clang)" OFF)
option(HYBRIDLEARN_NATIVE "Compile everything for this machine's instruction set (-march=native)" OFF)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(HYBRIDLEARN_NATIVE)
  # Every target, not just the library: Eigen's alignment must agree across translation units.
  add_compile_options(-march=native)
endif()
if(HYBRIDLEARN_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "HYBRIDLEARN_FUZZ needs clang++ (libFuzzer); use the 'fuzz' preset")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# Dependencies: Debian packages only (scripts/install-deps.sh), found with find_package.
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(SUNDIALS 6.4 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(TBB REQUIRED)
find_package(tomlplusplus 3 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)

add_library(hybridlearn_warnings INTERFACE)
target_compile_options(hybridlearn_warnings INTERFACE -Wall -Wextra -Wpedantic)
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
  # GCC 12 false positive on "literal" + std::string at -O2 (GCC bug 105329).
  target_compile_options(hybridlearn_warnings INTERFACE -Wno-restrict)
endif()

add_library(hybridlearn
  core/src/batch.cpp
  core/src/batch_io.cpp
  core/src/boundary_set.cpp
  core/src/brockett.cpp
  core/src/controller_set.cpp
  core/src/guards.cpp
  core/src/hybrid_system.cpp
  core/src/learner.cpp
  core/src/learner_params.cpp
  core/src/polytope.cpp
  core/src/problem.cpp
  core/src/robot_emulator.cpp
  core/src/robot_protocol.cpp
  core/src/robot_serial_port.cpp
  core/src/robot_system.cpp
  core/src/serpent.cpp
  core/src/simulator.cpp
  core/src/scooter.cpp
  core/src/sweep_config.cpp
  core/src/sweep_results.cpp
  core/src/sweep_runner.cpp
  core/src/trace_csv.cpp
  core/src/trainer.cpp
  core/src/tuning.cpp
  kernels/src/brockett.cpp
  kernels/src/serpent.cpp
  kernels/src/sincos.cpp
  integrators/src/analytic.cpp
  integrators/src/cvode_integrator.cpp
  integrators/src/cvode_session.cpp
  integrators/src/dopri.cpp
  integrators/src/robot_plant.cpp
)
add_library(hybridlearn::hybridlearn ALIAS hybridlearn)
target_include_directories(hybridlearn PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/core/include>
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/kernels/include>
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/integrators/include>
  $<INSTALL_INTERFACE:include>)
target_link_libraries(hybridlearn
  PUBLIC Eigen3::Eigen
  PRIVATE SUNDIALS::cvode_shared SUNDIALS::nvecserial_shared SUNDIALS::sunnonlinsolfixedpoint_shared
          TBB::tbb tomlplusplus::tomlplusplus nlohmann_json::nlohmann_json
          $<BUILD_INTERFACE:hybridlearn_warnings>)  # warnings: not exported
# Recorded in a sweep's manifest.json (the commit at configure time).
execute_process(COMMAND git rev-parse --short=12 HEAD WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}
                OUTPUT_VARIABLE HYBRIDLEARN_GIT_COMMIT OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
if(NOT HYBRIDLEARN_GIT_COMMIT)
  set(HYBRIDLEARN_GIT_COMMIT unknown)
endif()
set_source_files_properties(core/src/sweep_runner.cpp PROPERTIES COMPILE_DEFINITIONS
  "HYBRIDLEARN_VERSION=\"${PROJECT_VERSION}\";HYBRIDLEARN_GIT_COMMIT=\"${HYBRIDLEARN_GIT_COMMIT}\"")
# -fopenmp-simd: honour '#pragma omp simd' in the lane kernels without an OpenMP runtime.
# -ffp-contract=off: g++ would otherwise fuse a*b+c in some places and not others, so a lane's
#   numbers could depend on whether the vector body or a scalar remainder computed it; the kernels
#   fuse explicitly (kernels::fmadd) where they want to.
# -fno-math-errno: lets sqrt vectorise (no errno side effect); changes no result.
target_compile_options(hybridlearn PRIVATE -fopenmp-simd -ffp-contract=off -fno-math-errno)

add_executable(hybridlearn_cli cli/main.cpp cli/mpi_sweep.cpp cli/robot.cpp cli/robot_emulator.cpp cli/simulate.cpp
                              cli/sweep.cpp)
set_target_properties(hybridlearn_cli PROPERTIES OUTPUT_NAME hybridlearn RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
target_link_libraries(hybridlearn_cli PRIVATE hybridlearn CLI11::CLI11 hybridlearn_warnings)
# mpirun -np R hybridlearn sweep ...: on when Open MPI is found (it comes with SUNDIALS).
set(MPI_CXX_SKIP_MPICXX ON)  # the C API only, not the deprecated C++ bindings
find_package(MPI COMPONENTS CXX QUIET)
option(HYBRIDLEARN_MPI "Let 'hybridlearn sweep' farm learners over MPI ranks" ${MPI_CXX_FOUND})
if(HYBRIDLEARN_MPI)
  find_package(MPI REQUIRED COMPONENTS CXX)
  target_link_libraries(hybridlearn_cli PRIVATE MPI::MPI_CXX)
  target_compile_definitions(hybridlearn_cli PRIVATE HYBRIDLEARN_HAVE_MPI)
endif()

add_executable(train_brockett_batch examples/train_brockett_batch.cpp)
set_target_properties(train_brockett_batch PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/examples)
target_link_libraries(train_brockett_batch PRIVATE hybridlearn hybridlearn_warnings)

if(HYBRIDLEARN_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(HYBRIDLEARN_BUILD_BENCH)
  add_subdirectory(bench)
endif()
if(HYBRIDLEARN_FUZZ)
  add_subdirectory(tests/fuzz)
endif()

# Installation: headers, the library, the CLI and a package config for
# find_package(hybridlearn 0.1) + hybridlearn::hybridlearn (examples/custom_system uses it).
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)
set(HL_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/hybridlearn)
get_target_property(HL_TYPE hybridlearn TYPE)
string(COMPARE EQUAL "${HL_TYPE}" STATIC_LIBRARY HYBRIDLEARN_STATIC)  # hybridlearnConfig.cmake.in
install(TARGETS hybridlearn EXPORT hybridlearnTargets)
# $ORIGIN: an installed CLI finds a shared libhybridlearn (-DBUILD_SHARED_LIBS=ON) beside it.
set_target_properties(hybridlearn_cli PROPERTIES INSTALL_RPATH "$ORIGIN/../${CMAKE_INSTALL_LIBDIR}")
install(TARGETS hybridlearn_cli)
install(DIRECTORY core/include/ kernels/include/ integrators/include/ TYPE INCLUDE)
install(EXPORT hybridlearnTargets NAMESPACE hybridlearn:: DESTINATION ${HL_CMAKE_DIR})
configure_package_config_file(core/cmake/hybridlearnConfig.cmake.in hybridlearnConfig.cmake
                              INSTALL_DESTINATION ${HL_CMAKE_DIR})
# Before 1.0 a minor release may break the API, so 0.1 accepts 0.1.x only.
write_basic_package_version_file(hybridlearnConfigVersion.cmake COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/hybridlearnConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/hybridlearnConfigVersion.cmake
        DESTINATION ${HL_CMAKE_DIR})
