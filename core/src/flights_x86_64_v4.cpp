// axis_flight_estimates compiled for x86-64-v4 (CMakeLists.txt gives this file -march=x86-64-v4).
#define HYBRIDLEARN_SIMD_NS simd_x86_64_v4
#include "flights_blocks.inc"
