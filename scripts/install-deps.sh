#!/usr/bin/env bash
# The single list of what hybridlearn needs on Debian 12, installed with apt-get. Idempotent:
# when everything is already installed it does nothing (and needs no network).
set -euo pipefail
PACKAGES=(
  cmake ninja-build g++ pkg-config
  libeigen3-dev            # Eigen3::Eigen
  libtbb-dev               # TBB::tbb
  libsundials-dev          # SUNDIALS::cvode (6.4; pulls in Open MPI and PETSc)
  libgtest-dev             # GTest::gtest_main
  libbenchmark-dev         # benchmark::benchmark
  libbenchmark-tools       # compare.py for scripts/bench-compare
  libcli11-dev             # CLI11::CLI11
  libtomlplusplus-dev      # tomlplusplus::tomlplusplus
  nlohmann-json3-dev       # nlohmann_json::nlohmann_json
  python3-matplotlib       # plots (scripts call /usr/bin/python3)
  python3-pil              # GIF animations (scripts/animate, python/animate.py)
  chromium                 # the sweep report page loaded headless in its test (tests/report)
  pybind11-dev python3-pybind11 python3-numpy   # import hybridlearn (python/module.cpp)
  python3-pytest python3-pandas                 # its tests (tests/python) and DataFrames
  libopenmpi-dev openmpi-bin   # mpirun -np R hybridlearn sweep (HYBRIDLEARN_MPI; CI runs 2 ranks)
  clang libclang-rt-14-dev     # libFuzzer targets over the config parser and results reader (tests/fuzz)
  gcc-avr                  # avr-g++ for the scooter's firmware (scripts/build-firmware)
  binutils-avr             # avr-size, avr-objcopy (its flash and RAM check, the .hex for avrdude)
  avr-libc                 # the C library and headers for the ATmega328P
  arduino-core-avr         # the Arduino core the sketch is built on (/usr/share/arduino/hardware/arduino/avr)
  libsimavr-dev            # libsimavr: the firmware-in-the-loop harness (firmware_sim/)
)
missing=()
for p in "${PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#PACKAGES[@]} packages already installed"
  exit 0
fi
SUDO=""
[ "$(id -u)" -eq 0 ] || SUDO="sudo"
echo "install-deps: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -q
$SUDO apt-get install -y -q --no-install-recommends "${missing[@]}"
