// The Dormand-Prince lane loops compiled for x86-64-v3 (CMakeLists.txt gives this file -march=x86-64-v3).
#define HYBRIDLEARN_SIMD_NS simd_x86_64_v3
#include "dopri_lanes.inc"
