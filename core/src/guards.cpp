#include <algorithm>
#include <cstddef>
#include <limits>

#include "hybridlearn/core/integrator.hpp"

namespace hybridlearn {

void lane_guards(const LearnerBatch& b, int lane, const double* x_lane_rows, std::size_t row_stride, double* g) {
  const int nI = b.shape().n_internal, eta = b.shape().eta;
  if (!b.axis_index().empty()) {
    for (int i = 0; i < eta; ++i) {
      const int j = b.axis_index()[static_cast<std::size_t>(i)];
      g[i] = b.axis_sign()[static_cast<std::size_t>(i)] * (x_lane_rows[j * row_stride] - b.centre[b.at(j, lane)]) -
             b.offsets[b.at(i, lane)];
    }
    return;
  }
  for (int i = 0; i < eta; ++i) {
    double s = 0.0;
    for (int j = 0; j < nI; ++j)
      s += b.normals[b.at(i * nI + j, lane)] * (x_lane_rows[j * row_stride] - b.centre[b.at(j, lane)]);
    g[i] = s - b.offsets[b.at(i, lane)];
  }
}

Crossing first_crossing(const LearnerBatch& b, int l, const double* u, std::size_t u_stride) {
  const int nI = b.shape().n_internal, eta = b.shape().eta;
  double best = std::numeric_limits<double>::infinity();
  int which = -1;
  if (!b.axis_index().empty()) {  // d_i = +-e_j: O(eta)
    for (int i = 0; i < eta; ++i) {
      const int j = b.axis_index()[static_cast<std::size_t>(i)];
      const double sg = b.axis_sign()[static_cast<std::size_t>(i)];
      const double rate = sg * u[static_cast<std::size_t>(j) * u_stride];
      if (rate <= 0.0) continue;
      const double g = sg * (b.x[b.at(j, l)] - b.centre[b.at(j, l)]) - b.offsets[b.at(i, l)];
      const double ti = std::max(0.0, -g / rate);
      if (ti < best) {
        best = ti;
        which = i;
      }
    }
    return {best, which};
  }
  for (int i = 0; i < eta; ++i) {
    double rate = 0.0, g = 0.0;
    for (int j = 0; j < nI; ++j) {
      const double d = b.normals[b.at(i * nI + j, l)];
      rate += d * u[static_cast<std::size_t>(j) * u_stride];
      g += d * (b.x[b.at(j, l)] - b.centre[b.at(j, l)]);
    }
    if (rate <= 0.0) continue;
    const double ti = std::max(0.0, -(g - b.offsets[b.at(i, l)]) / rate);
    if (ti < best) {
      best = ti;
      which = i;
    }
  }
  return {best, which};
}

}  // namespace hybridlearn
