// The serpent's libraries of primitive controllers (docs/systems.md, "Controller libraries").
// Every library makes controllers 2j and 2j+1 inward at faces -e_j and +e_j (component j > 0 and
// < 0), so condition (3) holds by construction; the rest of each library is left as drawn.
#include <array>
#include <cmath>
#include <numbers>
#include <string>

#include "hybridlearn/base/error.hpp"
#include "hybridlearn/systems/serpent.hpp"

namespace hybridlearn {
namespace {

constexpr std::array<SerpentLibrary, 4> kLibraries = {SerpentLibrary::random, SerpentLibrary::pairs,
                                                      SerpentLibrary::wave, SerpentLibrary::sparse};

double draw_speed(Rng& rng) { return 1.0 - rng.uniform(); }  // (0, 1]: never a still joint
double draw_sign(Rng& rng) { return rng.uniform() < 0.5 ? -1.0 : 1.0; }

// Controllers 2j and 2j+1 carry joint j with sign + and -; the others are free.
bool is_forced(int a, int links) { return a < 2 * links; }
int forced_joint(int a) { return a / 2; }
double forced_sign(int a) { return a % 2 == 0 ? 1.0 : -1.0; }

// The paper's: components uniform in [-1, 1], row by row; then only the forced signs change,
// so the magnitudes stay uniform, and an exact 0 (not inward) becomes +-1.
void draw_random(Eigen::MatrixXd& u, Rng& rng) {
  const int k = static_cast<int>(u.rows()), N = static_cast<int>(u.cols());
  for (int a = 0; a < k; ++a)
    for (int j = 0; j < N; ++j) u(a, j) = rng.uniform(-1.0, 1.0);
  for (int j = 0; j < N; ++j) {
    double& pos = u(2 * j, j);
    double& neg = u(2 * j + 1, j);
    pos = pos == 0.0 ? 1.0 : std::abs(pos);
    neg = neg == 0.0 ? -1.0 : -std::abs(neg);
  }
}

// Per controller: joint j, sign s, speed v (forced controllers overwrite j and s after the draw,
// so every controller uses the same draws).
void draw_sparse(Eigen::MatrixXd& u, Rng& rng) {
  const int N = static_cast<int>(u.cols());
  for (int a = 0; a < u.rows(); ++a) {
    int j = static_cast<int>(rng.index(static_cast<std::uint32_t>(N)));
    double s = draw_sign(rng);
    const double v = draw_speed(rng);
    if (is_forced(a, N)) {
      j = forced_joint(a);
      s = forced_sign(a);
    }
    u(a, j) = s * v;
  }
}

// Per controller: joint j, the partner's offset among the other N-1, signs s and s', speed v.
void draw_pairs(Eigen::MatrixXd& u, Rng& rng) {
  const int N = static_cast<int>(u.cols());
  for (int a = 0; a < u.rows(); ++a) {
    int j = static_cast<int>(rng.index(static_cast<std::uint32_t>(N)));
    const int offset = static_cast<int>(rng.index(static_cast<std::uint32_t>(N - 1)));
    double s = draw_sign(rng);
    const double s2 = draw_sign(rng), v = draw_speed(rng);
    if (is_forced(a, N)) {
      j = forced_joint(a);
      s = forced_sign(a);
    }
    u(a, j) = s * v;
    u(a, (j + 1 + offset) % N) = s2 * v;
  }
}

// Per controller: amplitude A in (0, 1], phase phi in [0, 2 pi), wavelength lambda in [2, 2N);
// u_i = A sin(2 pi i / lambda + phi) for joints i = 1..N. A forced controller with component j of
// the wrong sign is negated (phi + pi). No component is exactly 0: the argument is >= pi / N > 0
// and no nonzero double is a multiple of pi.
void draw_wave(Eigen::MatrixXd& u, Rng& rng) {
  const int N = static_cast<int>(u.cols());
  for (int a = 0; a < u.rows(); ++a) {
    const double A = draw_speed(rng), phi = rng.uniform(0.0, 2.0 * std::numbers::pi),
                 lambda = rng.uniform(2.0, 2.0 * N);
    for (int j = 0; j < N; ++j) u(a, j) = A * std::sin(2.0 * std::numbers::pi * (j + 1) / lambda + phi);
    if (is_forced(a, N) && u(a, forced_joint(a)) * forced_sign(a) < 0.0) u.row(a) *= -1.0;
  }
}

}  // namespace

SerpentLibrary parse_serpent_library(std::string_view name) {
  for (SerpentLibrary l : kLibraries)
    if (name == to_string(l)) return l;
  throw ValidationError("library", "unknown controller library '" + std::string(name) +
                                       "' (expected random, pairs, wave or sparse)");
}

std::string_view to_string(SerpentLibrary library) {
  switch (library) {
    case SerpentLibrary::random: return "random";
    case SerpentLibrary::pairs: return "pairs";
    case SerpentLibrary::wave: return "wave";
    case SerpentLibrary::sparse: return "sparse";
  }
  return "unknown";
}

Eigen::MatrixXd draw_serpent_controllers(SerpentLibrary library, int links, int k, Rng& rng) {
  if (links < 1 || k < 2 * links)
    throw ValidationError("controllers", "k must be at least 2 N = " + std::to_string(2 * links) + ", got " +
                                             std::to_string(k));
  if (library == SerpentLibrary::pairs && links < 2)
    throw ValidationError("library", "pairs needs at least 2 links, got " + std::to_string(links));
  Eigen::MatrixXd u = Eigen::MatrixXd::Zero(k, links);
  switch (library) {
    case SerpentLibrary::random: draw_random(u, rng); break;
    case SerpentLibrary::pairs: draw_pairs(u, rng); break;
    case SerpentLibrary::wave: draw_wave(u, rng); break;
    case SerpentLibrary::sparse: draw_sparse(u, rng); break;
  }
  return u;
}

}  // namespace hybridlearn
