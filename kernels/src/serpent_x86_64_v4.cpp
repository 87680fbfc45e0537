// The serpent kernel compiled for x86-64-v4 (CMakeLists.txt adds -march=x86-64-v4 to this file
// only); serpent_flow calls it when active_simd_target() says so.
#define HYBRIDLEARN_SIMD_NS simd_x86_64_v4
#include "serpent_blocks.inc"
