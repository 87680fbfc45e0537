cmake_minimum_required(VERSION 3.25)
project(hybridlearn VERSION 0.1.0 DESCRIPTION "Low-dimensional learning for complex robots: a vectorised hybrid-system trainer" LANGUAGES CXX)

option(HYBRIDLEARN_BUILD_TESTS "Build the GoogleTest suite" ON)
option(HYBRIDLEARN_BUILD_BENCH "Build the Google Benchmark suite" ON)
option(HYBRIDLEARN_FUZZ "Build the libFuzzer targets in tests/fuzz (needs clang)" OFF)
option(HYBRIDLEARN_NATIVE "Compile everything for this machine's instruction set (-march=native)" OFF)
# The sanitizer and fuzz presets: each layer and the CLI compiled as a few unity files, since
# instrumented template code dominates their build (docs/reliability.md, "CI time"). The release
# build, the one benchmarked, compiles file by file.
option(HYBRIDLEARN_UNITY "Unity-build the libraries and the CLI (sanitizer presets)" OFF)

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

# One static library per layer; each sees only its own headers and those of the layers it links,
# so an include against the graph fails to build (tests/layers checks that it does):
#   base -> core -> integrators -> drivers (the only one with TBB) -> sweep -> cli
#   base -> kernels -> systems (and core) -> sweep, robot -> cli
# -fopenmp-simd: honour '#pragma omp simd' in the lane kernels without an OpenMP runtime.
# -ffp-contract=off: g++ would otherwise fuse a*b+c in some places and not others, so a lane's
#   numbers could depend on whether the vector body or a scalar remainder computed it; the kernels
#   fuse explicitly (kernels::fmadd) where they want to.
# -fno-math-errno: lets sqrt vectorise (no errno side effect); changes no result.
function(hybridlearn_layer name dir)
  cmake_parse_arguments(L "" "" "SOURCES;PUBLIC;PRIVATE" ${ARGN})
  add_library(hybridlearn_${name} ${L_SOURCES})
  add_library(hybridlearn::${name} ALIAS hybridlearn_${name})
  target_include_directories(hybridlearn_${name} PUBLIC
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/${dir}/include> $<INSTALL_INTERFACE:include>)
  target_link_libraries(hybridlearn_${name} PUBLIC ${L_PUBLIC}
                        PRIVATE ${L_PRIVATE} $<BUILD_INTERFACE:hybridlearn_warnings>)  # warnings: not exported
  target_compile_options(hybridlearn_${name} PRIVATE -fopenmp-simd -ffp-contract=off -fno-math-errno)
  set_target_properties(hybridlearn_${name} PROPERTIES EXPORT_NAME ${name} UNITY_BUILD ${HYBRIDLEARN_UNITY})
endfunction()

hybridlearn_layer(base base SOURCES base/src/error.cpp base/src/simd_target.cpp)
hybridlearn_layer(core core PUBLIC hybridlearn_base Eigen3::Eigen SOURCES
  core/src/batch.cpp
  core/src/batch_io.cpp
  core/src/boundary_set.cpp
  core/src/corner_rule.cpp
  core/src/flights.cpp
  core/src/controller_set.cpp
  core/src/guards.cpp
  core/src/hybrid_system.cpp
  core/src/learner.cpp
  core/src/learner_params.cpp
  core/src/polytope.cpp
  core/src/problem.cpp
  core/src/result.cpp
  core/src/run_control.cpp
  core/src/policy.cpp
  core/src/schema.cpp
  core/src/simulator.cpp
  core/src/tuning.cpp)
hybridlearn_layer(kernels kernels PUBLIC hybridlearn_base SOURCES
  kernels/src/brockett.cpp
  kernels/src/serpent.cpp
  kernels/src/sincos.cpp)
hybridlearn_layer(integrators integrators PUBLIC hybridlearn_core
  PRIVATE SUNDIALS::cvode_shared SUNDIALS::nvecserial_shared SUNDIALS::sunnonlinsolfixedpoint_shared SOURCES
  integrators/src/analytic.cpp
  integrators/src/cvode_integrator.cpp
  integrators/src/cvode_session.cpp
  integrators/src/dopri.cpp
  integrators/src/dopri_lanes.cpp
  integrators/src/factory.cpp)
# The drivers (many learners across TBB tasks): the only layer that takes TBB.
hybridlearn_layer(drivers drivers PUBLIC hybridlearn_integrators PRIVATE TBB::tbb SOURCES
  drivers/src/chunk_loop.cpp
  drivers/src/policy_search.cpp
  drivers/src/trainer.cpp)
# Runtime SIMD dispatch (core/include/hybridlearn/base/simd_target.hpp): the hot lane kernels once
# more per x86-64 level, each file with its own -march; the rest of the build stays portable.
if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|amd64)$")
  foreach(level 3 4)
    target_sources(hybridlearn_core PRIVATE core/src/flights_x86_64_v${level}.cpp)
    target_sources(hybridlearn_kernels PRIVATE kernels/src/serpent_x86_64_v${level}.cpp)
    target_sources(hybridlearn_integrators PRIVATE integrators/src/dopri_lanes_x86_64_v${level}.cpp)
    set_source_files_properties(core/src/flights_x86_64_v${level}.cpp kernels/src/serpent_x86_64_v${level}.cpp
                                integrators/src/dopri_lanes_x86_64_v${level}.cpp
                                PROPERTIES COMPILE_OPTIONS "-march=x86-64-v${level}")
  endforeach()
else()
  target_compile_definitions(hybridlearn_base PUBLIC HYBRIDLEARN_NO_X86_TARGETS)
endif()
# The flight estimates select between products: without -fno-trapping-math GCC will not compute
# a product it might not need (it could raise a flag), and the loop stays scalar. Results are
# the same either way (the option changes no rounding; nothing here reads the FP flags).
set_property(SOURCE core/src/flights.cpp core/src/flights_x86_64_v3.cpp core/src/flights_x86_64_v4.cpp
             APPEND PROPERTY COMPILE_OPTIONS -fno-trapping-math)
if(HYBRIDLEARN_NATIVE)
  target_compile_definitions(hybridlearn_base PRIVATE HYBRIDLEARN_NATIVE_BUILD)
endif()
# The built-in systems: each systems/src/*.cpp line that starts HYBRIDLEARN_BUILT_IN_SYSTEM(name, order)
# (systems/registry.hpp) lands, by order, in a generated list the registry starts from, so a new
# system is its source, its header and its test, and no list here or in the registry changes.
file(GLOB HYBRIDLEARN_SYSTEM_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/systems/src/*.cpp)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${HYBRIDLEARN_SYSTEM_SOURCES})  # a mark edited
set(hl_systems "")
foreach(src ${HYBRIDLEARN_SYSTEM_SOURCES})
  file(STRINGS ${src} marks REGEX "^HYBRIDLEARN_BUILT_IN_SYSTEM\\(")
  foreach(mark ${marks})
    if(NOT mark MATCHES "^HYBRIDLEARN_BUILT_IN_SYSTEM\\(([a-z][a-z0-9_]*), *([0-9]+)\\)")
      message(FATAL_ERROR "${src}: '${mark}' is not HYBRIDLEARN_BUILT_IN_SYSTEM(name, order)")
    endif()
    string(LENGTH "${CMAKE_MATCH_2}" digits)
    math(EXPR pad "8 - ${digits}")  # zero-padded, so the list sorts by order, then by name
    string(REPEAT "0" ${pad} zeros)
    list(APPEND hl_systems "${zeros}${CMAKE_MATCH_2}:${CMAKE_MATCH_1}")
  endforeach()
endforeach()
list(SORT hl_systems)
set(hl_declare "")
set(hl_list "")
foreach(entry ${hl_systems})
  string(REGEX REPLACE "^[0-9]+:" "" name "${entry}")
  string(APPEND hl_declare "const SystemDescriptor& built_in_${name}_system();\n")
  string(APPEND hl_list "built_in_${name}_system(), ")
endforeach()
file(CONFIGURE OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/generated/built_in_systems.cpp CONTENT
"// Generated by CMakeLists.txt from the HYBRIDLEARN_BUILT_IN_SYSTEM lines of systems/src/*.cpp.
#include \"hybridlearn/systems/registry.hpp\"

namespace hybridlearn {
${hl_declare}
std::vector<SystemDescriptor> built_in_systems() { return {${hl_list}}; }
}  // namespace hybridlearn
")
hybridlearn_layer(systems systems PUBLIC hybridlearn_core hybridlearn_kernels SOURCES
  ${HYBRIDLEARN_SYSTEM_SOURCES} ${CMAKE_CURRENT_BINARY_DIR}/generated/built_in_systems.cpp)
hybridlearn_layer(sweep sweep PUBLIC hybridlearn_systems hybridlearn_drivers PRIVATE tomlplusplus::tomlplusplus nlohmann_json::nlohmann_json SOURCES
  sweep/src/config.cpp
  sweep/src/point.cpp
  sweep/src/policy_file.cpp
  sweep/src/replay.cpp
  sweep/src/results.cpp
  sweep/src/runner.cpp
  sweep/src/snapshots.cpp
  sweep/src/trace_csv.cpp)
hybridlearn_layer(robot robot PUBLIC hybridlearn_systems SOURCES
  robot/src/emulator.cpp
  robot/src/protocol.cpp
  robot/src/robot_plant.cpp
  robot/src/robot_system.cpp
  robot/src/serial_port.cpp)
# Everything, for users of the installed package (hybridlearn::hybridlearn) and the tests.
add_library(hybridlearn INTERFACE)
add_library(hybridlearn::hybridlearn ALIAS hybridlearn)
target_link_libraries(hybridlearn INTERFACE hybridlearn_sweep hybridlearn_robot)
set(HYBRIDLEARN_LAYERS hybridlearn_base hybridlearn_core hybridlearn_kernels hybridlearn_integrators hybridlearn_drivers
    hybridlearn_systems hybridlearn_sweep hybridlearn_robot)
# Recorded in a sweep's manifest.json (the commit at configure time).
execute_process(COMMAND git rev-parse --short=12 HEAD WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}
                OUTPUT_VARIABLE HYBRIDLEARN_GIT_COMMIT OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
if(NOT HYBRIDLEARN_GIT_COMMIT)
  set(HYBRIDLEARN_GIT_COMMIT unknown)
endif()
set_source_files_properties(sweep/src/runner.cpp cli/main.cpp PROPERTIES COMPILE_DEFINITIONS
  "HYBRIDLEARN_VERSION=\"${PROJECT_VERSION}\";HYBRIDLEARN_GIT_COMMIT=\"${HYBRIDLEARN_GIT_COMMIT}\"")

add_executable(hybridlearn_cli cli/main.cpp cli/completion.cpp cli/mpi_sweep.cpp cli/robot.cpp cli/robot_emulator.cpp cli/schema_flags.cpp cli/simulate.cpp
                              cli/sweep.cpp cli/train.cpp cli/search.cpp)
set_target_properties(hybridlearn_cli PROPERTIES OUTPUT_NAME hybridlearn RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}
                                                 UNITY_BUILD ${HYBRIDLEARN_UNITY})
target_link_libraries(hybridlearn_cli PRIVATE hybridlearn_sweep hybridlearn_robot CLI11::CLI11 hybridlearn_warnings)
# CLI11 is header-only and heavy: parsed once for the eight cli/*.cpp, not in each.
target_precompile_headers(hybridlearn_cli PRIVATE <CLI/CLI.hpp>)
# mpirun -np R hybridlearn sweep ...: on when Open MPI is found (it comes with SUNDIALS).
set(MPI_CXX_SKIP_MPICXX ON)  # the C API only, not the deprecated C++ bindings
find_package(MPI COMPONENTS CXX QUIET)
option(HYBRIDLEARN_MPI "Let 'hybridlearn sweep' farm learners over MPI ranks" ${MPI_CXX_FOUND})
if(HYBRIDLEARN_MPI)
  find_package(MPI REQUIRED COMPONENTS CXX)
  target_link_libraries(hybridlearn_cli PRIVATE MPI::MPI_CXX)
  target_compile_definitions(hybridlearn_cli PRIVATE HYBRIDLEARN_HAVE_MPI)
endif()

# import hybridlearn (python/module.cpp, docs/python.md): built when pybind11 is found. Debian's
# interpreter, whose numpy/pytest/pandas the module and tests use (the python3 on PATH may be another).
option(HYBRIDLEARN_PYTHON "Build the Python module when pybind11 is found" ON)
if(HYBRIDLEARN_PYTHON)
  if(NOT DEFINED Python_EXECUTABLE AND EXISTS /usr/bin/python3)
    set(Python_EXECUTABLE /usr/bin/python3)
  endif()
  set(PYBIND11_FINDPYTHON ON)
  find_package(pybind11 CONFIG QUIET)
endif()
if(HYBRIDLEARN_PYTHON AND pybind11_FOUND)
  foreach(layer ${HYBRIDLEARN_LAYERS})
    set_target_properties(${layer} PROPERTIES POSITION_INDEPENDENT_CODE ON)  # linked into a shared module
  endforeach()
  pybind11_add_module(hybridlearn_python python/module.cpp python/convert.cpp python/py_system.cpp python/run_control.cpp)
  set_target_properties(hybridlearn_python PROPERTIES OUTPUT_NAME hybridlearn LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/python)
  target_link_libraries(hybridlearn_python PRIVATE hybridlearn_sweep tomlplusplus::tomlplusplus hybridlearn_warnings)
  set(HYBRIDLEARN_PYTHON_DIR lib/python3/dist-packages CACHE STRING "where cmake --install puts the module (on Debian's sys.path under /usr/local)")
  install(TARGETS hybridlearn_python LIBRARY DESTINATION ${HYBRIDLEARN_PYTHON_DIR})
  set(HYBRIDLEARN_HAVE_PYTHON ON)
else()
  message(STATUS "hybridlearn: no Python module (pybind11 not found or HYBRIDLEARN_PYTHON=OFF)")
endif()

# The scooter's Arduino sketch built for its chip (an Uno: ATmega328P, 16 MHz) by
# scripts/build-firmware, and the firmware-in-the-loop harness that runs it on simavr
# (firmware_sim/, docs/robot-protocol.md). Both optional: on when gcc-avr, arduino-core-avr and
# libsimavr-dev are found (scripts/install-deps.sh installs them; CI has them).
find_program(HYBRIDLEARN_AVR_GXX avr-g++)
find_program(HYBRIDLEARN_AVR_SIZE avr-size)
find_path(HYBRIDLEARN_ARDUINO_CORE cores/arduino/Arduino.h PATHS /usr/share/arduino/hardware/arduino/avr NO_DEFAULT_PATH)
if(HYBRIDLEARN_AVR_GXX AND HYBRIDLEARN_AVR_SIZE AND HYBRIDLEARN_ARDUINO_CORE)
  set(HYBRIDLEARN_HAVE_AVR ON)
endif()
option(HYBRIDLEARN_FIRMWARE "Build the Arduino sketch for the Uno (needs gcc-avr, avr-libc, arduino-core-avr)" ON)
if(HYBRIDLEARN_FIRMWARE AND HYBRIDLEARN_HAVE_AVR)
  set(HYBRIDLEARN_FIRMWARE_ELF ${CMAKE_BINARY_DIR}/firmware/scooter.elf)
  add_custom_command(OUTPUT ${HYBRIDLEARN_FIRMWARE_ELF} ${CMAKE_BINARY_DIR}/firmware/scooter.hex
    COMMAND ${CMAKE_COMMAND} -E env ARDUINO_AVR=${HYBRIDLEARN_ARDUINO_CORE}
            bash ${PROJECT_SOURCE_DIR}/scripts/build-firmware ${CMAKE_BINARY_DIR}/firmware
    DEPENDS ${PROJECT_SOURCE_DIR}/scripts/build-firmware ${PROJECT_SOURCE_DIR}/examples/scooter/firmware/scooter/scooter.ino
    COMMENT "Firmware: scooter.ino for the Uno (avr-g++)" VERBATIM)
  add_custom_target(firmware ALL DEPENDS ${HYBRIDLEARN_FIRMWARE_ELF})
else()
  message(STATUS "hybridlearn: no firmware build (avr-g++, avr-size or the Arduino core not found, or HYBRIDLEARN_FIRMWARE=OFF)")
endif()
find_path(HYBRIDLEARN_SIMAVR_INCLUDE sim_avr.h PATH_SUFFIXES simavr)
find_library(HYBRIDLEARN_SIMAVR_LIBRARY simavr)
# Off in the tsan preset: libsimavr is not instrumented (TSan would report its memory as races).
option(HYBRIDLEARN_FIRMWARE_SIM "Build the firmware-in-the-loop harness when libsimavr is found" ON)
if(HYBRIDLEARN_FIRMWARE_SIM AND HYBRIDLEARN_FIRMWARE_ELF AND HYBRIDLEARN_SIMAVR_INCLUDE AND HYBRIDLEARN_SIMAVR_LIBRARY)
  add_library(hybridlearn_firmware_sim STATIC firmware_sim/avr_loop.cpp)
  target_include_directories(hybridlearn_firmware_sim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/firmware_sim)
  # simavr's headers are C (and not warning-clean in C++): system headers.
  target_include_directories(hybridlearn_firmware_sim SYSTEM PRIVATE ${HYBRIDLEARN_SIMAVR_INCLUDE})
  target_link_libraries(hybridlearn_firmware_sim PUBLIC hybridlearn_robot PRIVATE ${HYBRIDLEARN_SIMAVR_LIBRARY} hybridlearn_warnings)
  add_executable(hybridlearn_firmware_sim_cli firmware_sim/main.cpp)
  set_target_properties(hybridlearn_firmware_sim_cli PROPERTIES OUTPUT_NAME hybridlearn-firmware-sim
                        RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
  target_link_libraries(hybridlearn_firmware_sim_cli PRIVATE hybridlearn_firmware_sim CLI11::CLI11 hybridlearn_warnings)
  target_compile_definitions(hybridlearn_firmware_sim_cli PRIVATE HYBRIDLEARN_FIRMWARE_ELF="${HYBRIDLEARN_FIRMWARE_ELF}")
  add_dependencies(hybridlearn_firmware_sim_cli firmware)
  set(HYBRIDLEARN_HAVE_FIRMWARE_SIM ON)
else()
  message(STATUS "hybridlearn: no firmware-in-the-loop harness or tests (needs the firmware build and libsimavr-dev, "
                 "or HYBRIDLEARN_FIRMWARE_SIM=OFF)")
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
get_target_property(HL_TYPE hybridlearn_base TYPE)
string(COMPARE EQUAL "${HL_TYPE}" STATIC_LIBRARY HYBRIDLEARN_STATIC)  # hybridlearnConfig.cmake.in
install(TARGETS hybridlearn ${HYBRIDLEARN_LAYERS} EXPORT hybridlearnTargets)
# $ORIGIN: an installed CLI finds a shared libhybridlearn (-DBUILD_SHARED_LIBS=ON) beside it.
set_target_properties(hybridlearn_cli PROPERTIES INSTALL_RPATH "$ORIGIN/../${CMAKE_INSTALL_LIBDIR}")
install(TARGETS hybridlearn_cli)
install(DIRECTORY base/include/ core/include/ kernels/include/ integrators/include/ drivers/include/ systems/include/
        sweep/include/ robot/include/
        TYPE INCLUDE)
install(EXPORT hybridlearnTargets NAMESPACE hybridlearn:: DESTINATION ${HL_CMAKE_DIR})
configure_package_config_file(core/cmake/hybridlearnConfig.cmake.in hybridlearnConfig.cmake
                              INSTALL_DESTINATION ${HL_CMAKE_DIR})
# Before 1.0 a minor release may break the API, so 0.1 accepts 0.1.x only.
write_basic_package_version_file(hybridlearnConfigVersion.cmake COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/hybridlearnConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/hybridlearnConfigVersion.cmake
        DESTINATION ${HL_CMAKE_DIR})
