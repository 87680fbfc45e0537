#pragma once
// Flight times in an axis-aligned box, for the corner rule's fallback (corner_rule.cpp
// keep_long_flights): for f_I = u the state moves in a straight line, so a controller's time to
// the next face is exact, min over axes j of room_j / |u_j| (room ahead in u_j's direction).
// Computing that for ~k/2 controllers at every fallback was the default serpent's hot spot
// (docs/performance.md); these estimates replace the divisions by products with cached
// reciprocals, vectorised over controllers, and the caller makes the result exact (see below).
namespace hybridlearn {

// Relative error bound of an accepted estimate (kFlightEstimateMin <= t <= kFlightEstimateMax)
// against the exact flight first_crossing computes: three float roundings (the reciprocal, the
// room, the product), < 1.8e-7; 1e-6 leaves a wide margin.
inline constexpr double kFlightEstimateTolerance = 1e-6;
inline constexpr float kFlightEstimateMin = 1e-30f, kFlightEstimateMax = 1e30f;

// Float rooms for axis_flight_estimates: room in [1e-30, 1e30] as float; smaller (the state on or
// behind the face, or too close for a float) 0, larger +inf.
float flight_room(double room);

// For controllers a in [0, k), in float: t[a] = max(0, min over j in [0, axes) of
//   room_up[j] * r[j*k + a]    where r > 0 (u_a(j) > 0, r = 1/u_a(j) as float),
//   room_down[j] * -r[j*k + a] where r < 0;
// axes with r = NaN (u_a(j) = 0, or no float reciprocal) do not count; +inf when none counts. An estimate in [kFlightEstimateMin,
// kFlightEstimateMax] is within kFlightEstimateTolerance (relative) of the exact flight when every
// counted r came from 1e-30 <= |u| <= 1e30 and the rooms from flight_room; the caller computes
// the others exactly. Dispatched to the SIMD target (simd_target.hpp); every target gives the
// same bits (no fusion).
void axis_flight_estimates(int axes, int k, const float* recip, const float* room_up, const float* room_down,
                           float* t);

}  // namespace hybridlearn
