#include "hybridlearn/core/flights.hpp"

#include <limits>

#include "hybridlearn/base/simd_target.hpp"

#define HYBRIDLEARN_SIMD_NS simd_baseline
#include "flights_blocks.inc"
#undef HYBRIDLEARN_SIMD_NS

#define HYBRIDLEARN_DECLARE_FLIGHTS(ns)                                                                      \
  namespace hybridlearn::ns {                                                                                \
  void axis_flight_estimates(int axes, int k, const float* recip, const float* room_up, const float* room_down, \
                             float* t);                                                                     \
  }
HYBRIDLEARN_FOR_EACH_SIMD_NS(HYBRIDLEARN_DECLARE_FLIGHTS)
#undef HYBRIDLEARN_DECLARE_FLIGHTS

namespace hybridlearn {

float flight_room(double room) {
  if (!(room >= 1e-30)) return 0.0f;
  if (room > 1e30) return std::numeric_limits<float>::infinity();
  return static_cast<float>(room);
}

void axis_flight_estimates(int axes, int k, const float* recip, const float* room_up, const float* room_down,
                           float* t) {
  HYBRIDLEARN_SIMD_DISPATCH(axis_flight_estimates(axes, k, recip, room_up, room_down, t))
}

}  // namespace hybridlearn
