#pragma once
// The per-target copies of the serpent's fast kernel (serpent_blocks.inc), one namespace each.
#include "hybridlearn/base/simd_target.hpp"
#include "hybridlearn/kernels/serpent.hpp"

#define HYBRIDLEARN_DECLARE_SERPENT_TARGET(ns)                                                              \
  namespace hybridlearn::kernels::ns {                                                                       \
  void serpent_flow_fast(int links, SerpentDrag drag, int lanes, int stride, const double* x, const double* u, \
                         const double* params, double* dx);                                                  \
  }
HYBRIDLEARN_FOR_EACH_SIMD_NS(HYBRIDLEARN_DECLARE_SERPENT_TARGET)
#undef HYBRIDLEARN_DECLARE_SERPENT_TARGET
