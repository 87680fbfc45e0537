#include "hybridlearn/kernels/serpent.hpp"

#include <cmath>
#include <cstddef>
#include <numbers>

#include "hybridlearn/base/simd_target.hpp"
#include "serpent_blocks.inc"  // the baseline target's serpent_flow_fast
#include "serpent_targets.hpp"

namespace hybridlearn::kernels {

// (at() comes from serpent_blocks.inc.)
void serpent_flow_reference(int links, SerpentDrag drag, int lanes, int stride, const double* x, const double* u,
                            const double* params, double* dx) {
  const int N = links, S = stride;
  for (int l = 0; l < lanes; ++l) {
    const double xd = x[at(N + 2, S, l)], yd = x[at(N + 3, S, l)];
    double phi = std::numbers::pi, phid = 0.0, vx = xd, vy = yd, fx = 0.0, fy = 0.0, ms = 0.0;
    for (int i = 0; i < N; ++i) {
      phi += x[at(i, S, l)];
      phid += u[at(i, S, l)];
      const double s = std::sin(phi), c = std::cos(phi);
      const double li = params[at(i, S, l)], mi = params[at(N + i, S, l)], ci = params[at(2 * N + i, S, l)];
      // Mass velocity: joint J_{i-1}'s velocity plus half the link's rotation about it.
      const double px = vx - (0.5 * (li * phid)) * s;
      const double py = vy + (0.5 * (li * phid)) * c;
      vx -= (li * phid) * s;
      vy += (li * phid) * c;
      switch (drag) {
        case SerpentDrag::componentwise:
          fx -= ci * (px * std::abs(px));
          fy -= ci * (py * std::abs(py));
          break;
        case SerpentDrag::isotropic: {
          const double sp = std::sqrt(px * px + py * py);
          fx -= (ci * sp) * px;
          fy -= (ci * sp) * py;
          break;
        }
        case SerpentDrag::prose: {
          const double g = (ci * (phid * phid)) / std::sqrt(px * px + py * py + kEps2);
          fx -= g * px;
          fy -= g * py;
          break;
        }
        case SerpentDrag::literal:
          fx -= ci * (px * px);
          fy -= ci * (py * py);
          break;
      }
      ms += mi;
    }
    for (int i = 0; i < N; ++i) dx[at(i, S, l)] = u[at(i, S, l)];
    dx[at(N, S, l)] = xd;
    dx[at(N + 1, S, l)] = yd;
    dx[at(N + 2, S, l)] = fx / ms;
    dx[at(N + 3, S, l)] = fy / ms;
    dx[at(N + 4, S, l)] = xd;
  }
}

void serpent_flow(int links, SerpentDrag drag, int lanes, int stride, const double* x, const double* u,
                  const double* params, double* dx) {
  HYBRIDLEARN_SIMD_DISPATCH(serpent_flow_fast(links, drag, lanes, stride, x, u, params, dx))
}

}  // namespace hybridlearn::kernels
