#pragma once
// The per-target copies of the serpent's fast kernel (serpent_blocks.inc), one namespace each.
#include "hybridlearn/kernels/serpent.hpp"

#define HYBRIDLEARN_DECLARE_SERPENT_TARGET(ns)                                                              \
  namespace hybridlearn::kernels::ns {                                                                       \
  void serpent_flow_fast(int links, SerpentDrag drag, int lanes, int stride, const double* x, const double* u, \
                         const double* params, double* dx);                                                  \
  }
HYBRIDLEARN_DECLARE_SERPENT_TARGET(simd_baseline)
#if HYBRIDLEARN_X86_TARGETS
HYBRIDLEARN_DECLARE_SERPENT_TARGET(simd_x86_64_v3)
HYBRIDLEARN_DECLARE_SERPENT_TARGET(simd_x86_64_v4)
#endif
#undef HYBRIDLEARN_DECLARE_SERPENT_TARGET
