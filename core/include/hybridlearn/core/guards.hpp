#pragma once
// The one guard module: everything that evaluates the boundaries g_i(x) = d_i.(x_I - centre) - h_i
// (g_i < 0 inside D-bar) or locates where a flow crosses one. The learner, the simulator, the CVODE
// root callback and the robot plant all call these, so there is one definition of "inside".
// Only crossings from inside to outside count (g_i goes from < 0 to >= 0).
#include <cstddef>
#include <functional>

#include "hybridlearn/core/batch.hpp"

namespace hybridlearn {

// One lane's boundaries wherever they are stored: element i of a row sits at [i * stride] (the
// batch's lane columns, or a lane gathered contiguous with stride 1).
struct LaneBoundaries {
  int n_internal = 0, eta = 0;
  const double* normals = nullptr;  // (eta*n_I) [i*n_I + j] = d_i(j)
  const double* centre = nullptr;   // (n_I)
  const double* offsets = nullptr;  // (eta) h_i
  std::size_t stride = 1;
  const int* axis_index = nullptr;   // faces d_i = axis_sign[i] e_{axis_index[i]}: O(eta) guards; null
  const double* axis_sign = nullptr; // when the faces are general
};

// Lane `lane` of a batch, with its axis-aligned shortcut where the batch has one.
LaneBoundaries lane_faces(const LearnerBatch& b, int lane);

// g_i for all eta faces: x holds x_I with rows x_stride apart.
void guard_values(const LaneBoundaries& d, const double* x, std::size_t x_stride, double* g);

// d_i . v (v with rows v_stride apart): how fast g_i grows under dx_I/dt = v.
double guard_rate(const LaneBoundaries& d, int i, const double* v, std::size_t v_stride);

// Guard values g_i = d_i.(x_I - centre) - h_i of one lane (eta values into g).
void lane_guards(const LearnerBatch& b, int lane, const double* x_lane_rows, std::size_t row_stride, double* g);

// The first face with g_i >= 0 (the state is on or outside it), or -1 when inside all of them.
int first_face_outside(const double* g, int eta);

// First boundary crossing of lane `lane` from its current x under the constant input u (rows
// u[j * u_stride]), for f_I = u, where x_I moves linearly: time to it and the boundary (0-based),
// or boundary -1 when none lies ahead.
struct Crossing {
  double tau;
  int boundary;
};
Crossing first_crossing(const LearnerBatch& b, int lane, const double* u, std::size_t u_stride);

// Bracketed root of a continuous f on [a, b] with f(a) < 0 <= f(b) (Illinois false position):
// returns a point at or just past the root (f >= 0 there) within `tol` of it.
double illinois_root(const std::function<double(double)>& f, double a, double fa, double b, double fb, double tol);

// The first inside-to-outside crossing within one step of a general flow, located on the step's
// dense output: state_at(theta, x) writes the state at fraction theta in [0, 1] of the step (x_I in
// its first n_I entries). g0 / g1 are the guards at the step's ends. theta_tol is the accuracy
// wanted in theta. Returns boundary -1 when no guard went from < 0 to >= 0 over the step.
struct StepCrossing {
  double theta;
  int boundary;
};
StepCrossing crossing_in_step(const LaneBoundaries& d, const double* g0, const double* g1,
                              const std::function<void(double, double*)>& state_at, double* x_scratch,
                              double theta_tol);

}  // namespace hybridlearn
