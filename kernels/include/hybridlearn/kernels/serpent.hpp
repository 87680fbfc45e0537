#pragma once
// The N-link swimming serpent of Section IV-C, eq. (13), over lanes (structure-of-arrays).
//
// Conventions (fixed by the project):
//   - the head is at (x, y) and its frame never rotates (it always points along +x);
//   - link i = 1..N has absolute direction phi_i = pi + sum_{j<=i} theta_j, so at theta = 0 the
//     body trails behind the head along -x; e(a) = (cos a, sin a), e_perp(a) = (-sin a, cos a);
//   - joints J_0 = (x, y), J_i = J_{i-1} + l_i e(phi_i); mass m_i sits at the link centre
//     p_i = J_{i-1} + (l_i / 2) e(phi_i);
//   - the input is the joint rate, u = theta_dot, so phi_dot_i = sum_{j<=i} u_j and
//     pdot_i = (xdot, ydot) + sum_{j<i} l_j phi_dot_j e_perp(phi_j) + (l_i / 2) phi_dot_i e_perp(phi_i)
//     (the head's own velocity included);
//   - the serpent's acceleration is (xddot, yddot) = sum_i f_i / sum_i m_i, with the drag f_i on
//     mass i given by one of the readings of SerpentDrag below.
//
// ODE state rows of one lane (each row `stride` doubles, lanes contiguous), n_ode = N + 5:
//   rows 0..N-1 theta_1..theta_N (x_I, n_I = N), row N x, N+1 y, N+2 xdot, N+3 ydot (x_E, n_E = 4),
//   row N+4 r, the reward accumulator: dr/dt = R = xdot (forward speed).
// Input rows 0..N-1: u_j = theta_dot_j.  Parameter rows (3N): 0..N-1 l_i, N..2N-1 m_i, 2N..3N-1 c_i.
namespace hybridlearn::kernels {

enum class SerpentDrag {
  // f_i = -c_i pdot_i o |pdot_i| (each component times its own absolute value): eq. (13) with the
  // sign kept, the one-symbol fix of the printed formula. Not stiff; has a terminal velocity.
  componentwise,
  // f_i = -c_i |pdot_i| pdot_i (Euclidean norm): quadratic drag opposite the mass velocity.
  isotropic,
  // The prose: "proportional to c_i and the square of the angular velocity", directed against the
  // mass velocity: f_i = -c_i phi_dot_i^2 pdot_i / sqrt(|pdot_i|^2 + eps^2), eps = 1e-6. We use
  // phi_dot_i, the link's absolute angular rate (= theta_dot_i only for the first link); eps
  // smooths the direction where a mass stalls (the reading is stiff there).
  prose,
  // f_i = -c_i (pdot_xi^2, pdot_yi^2), exactly as eq. (13) is printed. Always <= 0, so the serpent
  // cannot swim forward (xdot runs off to -infinity); offered to show that.
  literal,
};

inline constexpr double kSerpentProseEps = 1e-6;

// Reference: plain scalar loops, one lane at a time, std::sin/std::cos. The test oracle.
void serpent_flow_reference(int links, SerpentDrag drag, int lanes, int stride, const double* x, const double* u,
                            const double* params, double* dx);

// Fast: lanes in blocks of 8, the per-lane running sums over the links in local arrays of 8
// (registers), '#pragma omp simd' over the 8 lanes, sincos_lane for the angles and explicit
// fmadd (sincos.hpp). A lane's result is bit-identical whatever its position in the batch and
// whatever `lanes` is (a final partial block is computed as a full block with the missing lanes
// copied from its first lane); it may differ from the reference by rounding (~1e-16 relative to
// the drag terms). Reads and writes only lanes [0, lanes) of each row.
// Both: dx must not overlap x, u or params.
void serpent_flow(int links, SerpentDrag drag, int lanes, int stride, const double* x, const double* u,
                  const double* params, double* dx);

}  // namespace hybridlearn::kernels
