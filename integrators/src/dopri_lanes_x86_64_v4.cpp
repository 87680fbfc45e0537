// The Dormand-Prince lane loops compiled for x86-64-v4 (CMakeLists.txt gives this file -march=x86-64-v4).
#define HYBRIDLEARN_SIMD_NS simd_x86_64_v4
#include "dopri_lanes.inc"
