#pragma once
// Brockett's nonholonomic integrator, eq. (11), over lanes (structure-of-arrays, raw pointers + a
// lane count; the plain loop is the reference and the compiler vectorises it).
//   x rows (each `stride` doubles): 0 x_I1, 1 x_I2, 2 x_E, 3 r (reward accumulator)
//   u rows: 0 u_1, 1 u_2
//   dx_I = u, dx_E = x_I1 u_2 - x_I2 u_1, dr = dx_E (R = dx_E/dt)
namespace hybridlearn::kernels {

void brockett_flow(int lanes, int stride, const double* x, const double* u, double* dx);

// Exact flow under constant u for time tau[l]: x_I moves on a straight line and d/dt (x_I x u) =
// u x u = 0, so dx_E/dt stays x_I(0) x u along the segment.
void brockett_closed_form(int lanes, int stride, const double* x0, const double* u, const double* tau, double* x1);

}  // namespace hybridlearn::kernels
