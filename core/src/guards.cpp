#include "hybridlearn/core/guards.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>

namespace hybridlearn {

namespace {

// d_i . v, summed in the order every caller has always used (bit-identical results).
double face_dot(const LaneBoundaries& d, int i, const double* v, std::size_t vs, const double* shift) {
  if (d.axis_index) {
    const int j = d.axis_index[i];
    const std::size_t J = static_cast<std::size_t>(j);
    return d.axis_sign[i] * (v[J * vs] - (shift ? shift[J * d.stride] : 0.0));
  }
  double s = 0.0;
  for (int j = 0; j < d.n_internal; ++j) {
    const std::size_t J = static_cast<std::size_t>(j);
    s += d.normals[static_cast<std::size_t>(i * d.n_internal + j) * d.stride] * (v[J * vs] - (shift ? shift[J * d.stride] : 0.0));
  }
  return s;
}

double guard_value(const LaneBoundaries& d, int i, const double* x, std::size_t xs) {
  return face_dot(d, i, x, xs, d.centre) - d.offsets[static_cast<std::size_t>(i) * d.stride];
}

}  // namespace

LaneBoundaries lane_faces(const LearnerBatch& b, int lane) {
  LaneBoundaries d;
  d.n_internal = b.shape().n_internal;
  d.eta = b.shape().eta;
  d.normals = &b.normals[b.at(0, lane)];
  d.centre = &b.centre[b.at(0, lane)];
  d.offsets = &b.offsets[b.at(0, lane)];
  d.stride = static_cast<std::size_t>(b.stride());
  if (!b.axis_index().empty()) {
    d.axis_index = b.axis_index().data();
    d.axis_sign = b.axis_sign().data();
  }
  return d;
}

void guard_values(const LaneBoundaries& d, const double* x, std::size_t x_stride, double* g) {
  for (int i = 0; i < d.eta; ++i) g[i] = guard_value(d, i, x, x_stride);
}

double guard_rate(const LaneBoundaries& d, int i, const double* v, std::size_t v_stride) {
  return face_dot(d, i, v, v_stride, nullptr);
}

void lane_guards(const LearnerBatch& b, int lane, const double* x_lane_rows, std::size_t row_stride, double* g) {
  guard_values(lane_faces(b, lane), x_lane_rows, row_stride, g);
}

int first_face_outside(const double* g, int eta) {
  for (int i = 0; i < eta; ++i)
    if (g[i] >= 0.0) return i;
  return -1;
}

Crossing first_crossing(const LearnerBatch& b, int l, const double* u, std::size_t u_stride) {
  const LaneBoundaries d = lane_faces(b, l);
  const double* x = &b.x[b.at(0, l)];
  const auto S = static_cast<std::size_t>(b.stride());
  double best = std::numeric_limits<double>::infinity();
  int which = -1;
  if (d.axis_index) {
    // d_i = +-e_j: the same arithmetic as face_dot's axis branch, without its per-face tests.
    // This loop is the corner rule's hot spot (a flight per allowed controller, docs/performance.md).
    for (int i = 0; i < d.eta; ++i) {
      const auto J = static_cast<std::size_t>(d.axis_index[i]);
      const double sg = d.axis_sign[i];
      const double rate = sg * u[J * u_stride];
      if (rate <= 0.0) continue;
      const double g = sg * (x[J * S] - d.centre[J * d.stride]) - d.offsets[static_cast<std::size_t>(i) * d.stride];
      const double ti = std::max(0.0, -g / rate);
      if (ti < best) {
        best = ti;
        which = i;
      }
    }
    return {best, which};
  }
  for (int i = 0; i < d.eta; ++i) {
    const double rate = guard_rate(d, i, u, u_stride);
    if (rate <= 0.0) continue;  // moving along or back in: never crosses face i
    const double ti = std::max(0.0, -guard_value(d, i, x, S) / rate);
    if (ti < best) {
      best = ti;
      which = i;
    }
  }
  return {best, which};
}

double illinois_root(const std::function<double(double)>& f, double a, double fa, double b, double fb, double tol) {
  int side = 0;  // which end stayed put last time: halve its value (Illinois) to avoid stalling
  for (int it = 0; it < 100 && b - a > tol; ++it) {
    double c = b - fb * (b - a) / (fb - fa);
    if (!(c > a && c < b)) c = 0.5 * (a + b);  // round-off at a flat end: bisect
    const double fc = f(c);
    if (fc >= 0.0) {
      b = c;
      fb = fc;
      if (side == 1) fa *= 0.5;
      side = 1;
    } else {
      a = c;
      fa = fc;
      if (side == -1) fb *= 0.5;
      side = -1;
    }
  }
  return b;
}

StepCrossing crossing_in_step(const LaneBoundaries& d, const double* g0, const double* g1,
                              const std::function<void(double, double*)>& state_at, double* x, double theta_tol) {
  StepCrossing best{1.0, -1};
  for (int i = 0; i < d.eta; ++i) {
    if (!(g0[i] < 0.0 && g1[i] >= 0.0)) continue;  // no inside-to-outside sign change of g_i
    auto g_i = [&](double theta) {
      state_at(theta, x);
      return guard_value(d, i, x, 1);
    };
    double hi = 1.0, g_hi = g1[i];
    if (best.boundary >= 0) {  // face i only matters if it is crossed before the best so far
      g_hi = g_i(best.theta);
      if (g_hi < 0.0) continue;
      hi = best.theta;
    }
    best = {illinois_root(g_i, 0.0, g0[i], hi, g_hi, theta_tol), i};
  }
  return best;
}

}  // namespace hybridlearn
