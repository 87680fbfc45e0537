#include "hybridlearn/systems/scooter.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <numbers>
#include <string>

#include "hybridlearn/base/error.hpp"
#include "hybridlearn/base/rng.hpp"
#include "hybridlearn/systems/registry.hpp"
#include "hybridlearn/systems/brockett.hpp"

namespace hybridlearn {
namespace {

// Pitch phi with both tips on the ground: E(phi) = L sin phi - l_f sin(theta_f - phi)
// + l_b sin(theta_b + phi) = 0 (the hinges' common depth cancels). E' > 0 over the validated box,
// so Newton from the linearised root converges in a few steps; returns E'(phi) too.
double solve_pitch(const ScooterParams& p, double tf, double tb, double& dE) {
  const double L = p.front_mount + p.back_mount, lf = p.front_length, lb = p.back_length;
  double phi = (lf * std::sin(tf) - lb * std::sin(tb)) / (L + lf * std::cos(tf) + lb * std::cos(tb));
  dE = 1.0;
  for (int it = 0; it < 30; ++it) {
    const double E = L * std::sin(phi) - lf * std::sin(tf - phi) + lb * std::sin(tb + phi);
    dE = L * std::cos(phi) + lf * std::cos(tf - phi) + lb * std::cos(tb + phi);
    const double step = E / dE;
    phi -= step;
    if (std::abs(step) <= 1e-15) break;
  }
  dE = L * std::cos(phi) + p.front_length * std::cos(tf - phi) + p.back_length * std::cos(tb + phi);
  return phi;
}

// Sum of the friction magnitudes' signed parts, G(v) = sum_i N_i mu_i s(v + w_i), and G'(v):
// increasing in v, so the force balance G(v) = 0 has one root.
struct Balance {
  double N[2], w[2], muf[2], mub[2], eps;  // muf, mub: with the digging factor folded in
  double s(double vi) const { return vi / std::sqrt(vi * vi + eps * eps); }
  double mu(int i, double vi) const { return vi > 0.0 ? muf[i] : mub[i]; }
  void eval(double v, double& g, double& dg) const {
    g = dg = 0.0;
    for (int i = 0; i < 2; ++i) {
      const double vi = v + w[i], q = vi * vi + eps * eps;
      g += N[i] * mu(i, vi) * s(vi);
      dg += N[i] * mu(i, vi) * eps * eps / (q * std::sqrt(q));
    }
  }
};

// Safeguarded Newton in the bracket [-max w, -min w] (G <= 0 at its left end, >= 0 at its right).
double solve_velocity(const Balance& b) {
  double lo = -std::max(b.w[0], b.w[1]), hi = -std::min(b.w[0], b.w[1]);
  if (!(hi > lo)) return lo;  // both tips move alike relative to the body (u = 0 included)
  const double tol = 1e-15 * std::max(std::abs(lo), std::abs(hi));
  // Start at the load-weighted mean: exact in the viscous limit eps -> infinity.
  double v = -(b.N[0] * b.w[0] + b.N[1] * b.w[1]) / (b.N[0] + b.N[1]);
  for (int it = 0; it < 200; ++it) {
    double g, dg;
    b.eval(v, g, dg);
    if (g == 0.0) return v;
    (g > 0.0 ? hi : lo) = v;
    double next = v - g / dg;
    if (!(next > lo && next < hi)) next = 0.5 * (lo + hi);
    if (std::abs(next - v) <= tol || hi - lo <= tol) return next;
    v = next;
  }
  return v;
}

void check_positive(double v, const char* field) {
  if (!(std::isfinite(v) && v > 0.0))
    throw ValidationError(std::string("scooter.") + field, "must be finite and > 0, got " + std::to_string(v));
}

int checked_direction(int d) {
  if (d != 1 && d != -1)
    throw ValidationError("direction", "must be +1 (forward) or -1 (backward), got " + std::to_string(d));
  return d;
}

const ScooterParams& checked(const ScooterParams& p) {
  validate_scooter_params(p);
  return p;
}

}  // namespace

ScooterContact scooter_contact(const ScooterParams& p, double tf, double tb, double uf, double ub) {
  ScooterContact c;
  double dE = 1.0;
  const double phi = solve_pitch(p, tf, tb, dE);
  const double lf = p.front_length, lb = p.back_length, af = p.front_mount, ab = p.back_mount, h = p.mount_depth;
  const double sp = std::sin(phi), cp = std::cos(phi);
  const double sf = std::sin(tf - phi), cf = std::cos(tf - phi), sb = std::sin(tb + phi), cb = std::cos(tb + phi);
  // d/dt E = 0: E' phi_dot - l_f cos(theta_f - phi) u_f + l_b cos(theta_b + phi) u_b = 0.
  const double phid = (lf * cf * uf - lb * cb * ub) / dE;
  c.phi = phi;
  c.phi_dot = phid;
  c.tip_x = {af * cp + h * sp + lf * cf, -ab * cp + h * sp - lb * cb};
  c.hinge_z = {lf * sf, lb * sb};
  c.relative_velocity = {(-af * sp + h * cp) * phid - lf * sf * (uf - phid),
                         (ab * sp + h * cp) * phid + lb * sb * (ub + phid)};
  // Lever rule (vertical force and moment balance about the centre of mass).
  const double span = c.tip_x[0] - c.tip_x[1], mg = p.mass * p.gravity;
  c.normal = {mg * -c.tip_x[1] / span, mg * c.tip_x[0] / span};
  const double ef = cf, eb = -cb;  // horizontal components of the unit vectors hinge -> tip
  Balance b{{c.normal[0], c.normal[1]},
            {c.relative_velocity[0], c.relative_velocity[1]},
            {p.mu_forward[0] * (1.0 + p.dig[0] * ef), p.mu_forward[1] * (1.0 + p.dig[1] * eb)},
            {p.mu_backward[0] * (1.0 - p.dig[0] * ef), p.mu_backward[1] * (1.0 - p.dig[1] * eb)},
            p.slip_velocity};
  const double v = solve_velocity(b);
  c.body_velocity = v;
  c.friction_power = 0.0;
  for (int i = 0; i < 2; ++i) {
    const double vi = v + b.w[i];
    c.tip_velocity[static_cast<std::size_t>(i)] = vi;
    c.mu[static_cast<std::size_t>(i)] = b.mu(i, vi);
    c.friction[static_cast<std::size_t>(i)] = -b.N[i] * b.mu(i, vi) * b.s(vi);
    c.friction_power += c.friction[static_cast<std::size_t>(i)] * vi;
  }
  return c;
}

void validate_scooter_params(const ScooterParams& p) {
  check_positive(p.mass, "mass");
  check_positive(p.gravity, "gravity");
  check_positive(p.front_mount, "front_mount");
  check_positive(p.back_mount, "back_mount");
  if (!(std::isfinite(p.mount_depth) && p.mount_depth >= 0.0))
    throw ValidationError("scooter.mount_depth", "must be finite and >= 0, got " + std::to_string(p.mount_depth));
  check_positive(p.front_length, "front_length");
  check_positive(p.back_length, "back_length");
  check_positive(p.max_rate, "max_rate");
  check_positive(p.slip_velocity, "slip_velocity");
  for (int i = 0; i < 2; ++i) {
    check_positive(p.mu_forward[static_cast<std::size_t>(i)], i == 0 ? "mu_forward[0]" : "mu_forward[1]");
    check_positive(p.mu_backward[static_cast<std::size_t>(i)], i == 0 ? "mu_backward[0]" : "mu_backward[1]");
  }
  for (int i = 0; i < 2; ++i)
    if (!(std::isfinite(p.dig[static_cast<std::size_t>(i)]) && std::abs(p.dig[static_cast<std::size_t>(i)]) < 1.0))
      throw ValidationError(i == 0 ? "scooter.dig[0]" : "scooter.dig[1]",
                            "must be in (-1, 1), got " + std::to_string(p.dig[static_cast<std::size_t>(i)]));
  for (int i = 0; i < 2; ++i) {
    const auto I = static_cast<std::size_t>(i);
    const std::string which = i == 0 ? "[0]" : "[1]";
    if (!(std::isfinite(p.theta_min[I]) && p.theta_min[I] > 0.0))
      throw ValidationError("scooter.theta_min" + which, "must be in (0, theta_max), got " + std::to_string(p.theta_min[I]));
    if (!(std::isfinite(p.theta_max[I]) && p.theta_max[I] > p.theta_min[I] && p.theta_max[I] < std::numbers::pi))
      throw ValidationError("scooter.theta_max" + which, "must be in (theta_min, pi), got " + std::to_string(p.theta_max[I]));
  }
  // The geometry must hold everywhere in the servo box: checked on a 41 x 41 grid (the quantities
  // are smooth in theta, and the margins asked for are far above what the grid could miss).
  constexpr int n = 41;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      const double tf = p.theta_min[0] + (p.theta_max[0] - p.theta_min[0]) * i / (n - 1);
      const double tb = p.theta_min[1] + (p.theta_max[1] - p.theta_min[1]) * j / (n - 1);
      double dE = 0.0;
      const double phi = solve_pitch(p, tf, tb, dE);
      const std::string at = " at theta = (" + std::to_string(tf) + ", " + std::to_string(tb) + ")";
      const double L = p.front_mount + p.back_mount;
      const double E = L * std::sin(phi) - p.front_length * std::sin(tf - phi) + p.back_length * std::sin(tb + phi);
      if (!(dE > 0.0) || !(std::abs(E) < 1e-12) || !(std::abs(phi) < 0.5 * std::numbers::pi))
        throw ValidationError("scooter geometry", "both tips cannot stand on the ground" + at);
      const ScooterContact c = scooter_contact(p, tf, tb, 0.0, 0.0);
      if (!(c.tip_x[0] > 0.0 && c.tip_x[1] < 0.0))
        throw ValidationError("scooter geometry", "the centre of mass is not between the tips (the body tips over)" + at);
      if (!(c.hinge_z[0] > 0.0 && c.hinge_z[1] > 0.0))
        throw ValidationError("scooter geometry", "a hinge touches the ground" + at);
    }
}

ScooterSystem::ScooterSystem(ScooterParams p, int direction)
    : HybridSystem(2, 1, 2, Eigen::Vector2d(checked(p).theta_min[0], p.theta_min[1]),
                   Eigen::Vector2d(p.theta_max[0], p.theta_max[1])),
      p_(p),
      direction_(checked_direction(direction)) {}

void ScooterSystem::flow(int lanes, int stride, const double* x, const double* u, const double*, double* dx) const {
  // A plain scalar loop (the root solve branches per lane): a lane's numbers never depend on its
  // neighbours or its position, so batches of any size give the same bits.
  const auto S = static_cast<std::size_t>(stride);
  const double dir = direction_;
  for (int l = 0; l < lanes; ++l) {
    const auto L = static_cast<std::size_t>(l);
    const double uf = u[L], ub = u[S + L];
    const ScooterContact c = scooter_contact(p_, x[L], x[S + L], uf, ub);
    dx[L] = uf;
    dx[S + L] = ub;
    dx[2 * S + L] = c.body_velocity;
    dx[3 * S + L] = dir * c.body_velocity;
  }
}

double scooter_segment_displacement(const ScooterParams& p, double tf, double tb, double uf, double ub, double T,
                                    int panels) {
  // 8-point Gauss-Legendre nodes and weights on [-1, 1].
  static constexpr double xg[4] = {0.1834346424956498, 0.5255324099163290, 0.7966664774136267, 0.9602898564975363};
  static constexpr double wg[4] = {0.3626837833783620, 0.3137066458778873, 0.2223810344533745, 0.1012285362903763};
  const double hpanel = T / panels;
  double sum = 0.0;
  for (int k = 0; k < panels; ++k) {
    const double mid = (k + 0.5) * hpanel, half = 0.5 * hpanel;
    for (int q = 0; q < 4; ++q)
      for (double sgn : {-1.0, 1.0}) {
        const double t = mid + sgn * half * xg[q];
        sum += half * wg[q] * scooter_contact(p, tf + uf * t, tb + ub * t, uf, ub).body_velocity;
      }
  }
  return sum;
}

std::vector<ReferenceRate> scooter_hand_gaits(const ScooterParams& p, double w) {
  const double lf = p.theta_min[0], hf = p.theta_max[0], lb = p.theta_min[1], hb = p.theta_max[1];
  const double Ff = (hf - lf) / w, Fb = (hb - lb) / w;  // full sweep times
  // The diamond and the both-together strokes move both servos at once, so they span the smaller
  // range, centred in the box.
  const double Cf = 0.5 * (lf + hf), Cb = 0.5 * (lb + hb), W = 0.5 * std::min(hf - lf, hb - lb), half = W / w;
  struct Seg {
    double tf, tb, uf, ub, T;
  };
  auto rate = [&](std::initializer_list<Seg> segs) {
    double dx = 0.0, t = 0.0;
    for (const Seg& s : segs) {
      dx += scooter_segment_displacement(p, s.tf, s.tb, s.uf, s.ub, s.T);
      t += s.T;
    }
    return dx / t;
  };
  const double Cd = 0.5 * std::numbers::pi;  // the front straight down
  return {
      {"front up, back swept", rate({{hf, lb, 0, w, Fb}, {hf, hb, 0, -w, Fb}})},
      {"front straight down, back swept", rate({{Cd, lb, 0, w, Fb}, {Cd, hb, 0, -w, Fb}})},
      {"front flat, back swept", rate({{lf, lb, 0, w, Fb}, {lf, hb, 0, -w, Fb}})},
      {"back up, front swept", rate({{lf, hb, w, 0, Ff}, {hf, hb, -w, 0, Ff}})},
      {"back flat, front swept", rate({{lf, lb, w, 0, Ff}, {hf, lb, -w, 0, Ff}})},
      {"both together", rate({{Cf - W, Cb - W, w, w, 2 * half}, {Cf + W, Cb + W, -w, -w, 2 * half}})},
      {"both opposed", rate({{Cf - W, Cb + W, w, -w, 2 * half}, {Cf + W, Cb - W, -w, w, 2 * half}})},
      {"diamond, counter-clockwise",
       rate({{Cf + W, Cb, -w, w, half}, {Cf, Cb + W, -w, -w, half}, {Cf - W, Cb, w, -w, half}, {Cf, Cb - W, w, w, half}})},
      {"diamond, clockwise",
       rate({{Cf + W, Cb, -w, -w, half}, {Cf, Cb - W, -w, w, half}, {Cf - W, Cb, w, w, half}, {Cf, Cb + W, w, -w, half}})},
      {"box, counter-clockwise", rate({{lf, lb, w, 0, Ff}, {hf, lb, 0, w, Fb}, {hf, hb, -w, 0, Ff}, {lf, hb, 0, -w, Fb}})},
      {"box, clockwise", rate({{lf, lb, 0, w, Fb}, {lf, hb, w, 0, Ff}, {hf, hb, 0, -w, Fb}, {hf, lb, -w, 0, Ff}})},
  };
}

std::vector<ReferenceRate> ScooterSystem::references() const {
  const std::vector<ReferenceRate> gaits = scooter_hand_gaits(p_, kScooterDefaultServoRate);
  ReferenceRate best{"", -1e300};
  for (const ReferenceRate& g : gaits)
    if (direction_ * g.rate > best.rate) best = {"best hand gait (" + g.name + ")", direction_ * g.rate};
  return {best};
}

LearnerParams scooter_learner_params(LearnerParams p) {
  p.sigma_th2 *= 1e-4;
  p.sigma_inf2 *= 1e-4;
  p.c *= 1e2;
  return p;
}

LearningProblem make_scooter_problem(const ScooterSetup& setup, std::uint64_t seed,
                                     std::shared_ptr<const ScooterSystem> system) {
  if (!system) throw ValidationError("system", "no scooter system given");
  checked_direction(setup.direction);
  if (setup.direction != system->direction())
    throw ValidationError("direction", "the set-up asks for " + std::to_string(setup.direction) +
                                             " but the system rewards " + std::to_string(system->direction()));
  if (setup.boundaries < 3)
    throw ValidationError("boundaries", "the scooter's x_I is 2-D, so eta must be at least n_I + 1 = 3, got " +
                                              std::to_string(setup.boundaries));
  const ScooterParams& sp = system->params();
  if (!(std::isfinite(setup.servo_rate) && setup.servo_rate > 0.0 && setup.servo_rate <= sp.max_rate))
    throw ValidationError("servo_rate", "must be in (0, max_rate = " + std::to_string(sp.max_rate) + "] rad/s, got " +
                                              std::to_string(setup.servo_rate));
  if (!(std::isfinite(setup.offset_min_fraction) && setup.offset_min_fraction > 0.0 && setup.offset_min_fraction < 1.0))
    throw ValidationError("offset_min_fraction", "must be in (0, 1), got " + std::to_string(setup.offset_min_fraction));
  // Brockett's polygon (normals at 2 pi i / eta) drawn in the servo box scaled to [-1, 1]^2 and
  // mapped back: d~ . ((theta - C) / W) <= h~ is the boundary with normal d = (d~ / W) / |d~ / W| and
  // offset h = h~ / |d~ / W|. For eta = 4 the normals stay on the axes and each face can reach its
  // side of the (rectangular) box.
  const Eigen::Vector2d W(0.5 * (sp.theta_max[0] - sp.theta_min[0]), 0.5 * (sp.theta_max[1] - sp.theta_min[1]));
  const Eigen::Vector2d C(0.5 * (sp.theta_max[0] + sp.theta_min[0]), 0.5 * (sp.theta_max[1] + sp.theta_min[1]));
  const double hmax = brockett_max_offset(setup.boundaries), hmin = setup.offset_min_fraction * hmax;
  LearningProblem p;
  p.system = system;
  const double w = setup.servo_rate;
  p.controllers.inputs.resize(8, 2);
  p.controllers.inputs << w, 0, w, w, 0, w, -w, w, -w, 0, -w, -w, 0, -w, w, -w;
  p.boundaries = BoundarySet::regular_polygon(setup.boundaries, C, hmin, hmax);
  Rng rng(seed, RngStream::instance);
  for (int i = 0; i < setup.boundaries; ++i) {
    const Eigen::Vector2d d = p.boundaries.normals.row(i).transpose().cwiseQuotient(W);
    const double scale = 1.0 / d.norm();
    // Divide (not multiply by scale): an axis normal then comes out exactly (+-1, 0), and zeros
    // stay exact, so a controller along a boundary stays tangential.
    p.boundaries.normals.row(i) = (d / d.norm()).transpose();
    p.boundaries.offset_min[i] = hmin * scale;
    p.boundaries.offset_max[i] = hmax * scale;
    p.boundaries.offsets[i] = scale * (setup.random_offsets ? std::max(hmin, rng.uniform(0.0, hmax)) : hmax);
  }
  p.initial_state = Eigen::Vector3d(C[0], C[1], 0.0);
  p.params.resize(0);
  return p;
}

// ---- the registry entry -----------------------------------------------------------------------

namespace {
SystemBuild build_scooter(const SystemKeys& k, SystemCache& cache) {
  ScooterSetup setup;
  setup.boundaries = k.count("boundaries");
  const std::string& dir = k.choice("direction");
  setup.direction = dir == "forward" ? +1 : -1;
  setup.servo_rate = k.real("servo_rate");
  setup.offset_min_fraction = k.real("offset_min_fraction");
  setup.random_offsets = k.boolean("random_offsets");
  auto sys = cached_system<ScooterSystem>(cache, "scooter/" + dir, [&] {
    return std::make_shared<const ScooterSystem>(ScooterParams{}, setup.direction);
  });
  SystemBuild b;
  b.system = sys;
  b.make_problem = [setup, sys](std::uint64_t seed) { return make_scooter_problem(setup, seed, sys); };
  b.shape_key = "scooter/" + dir + "/" + std::to_string(setup.boundaries);
  b.summary = "direction=" + dir + " eta=" + std::to_string(setup.boundaries) + " k=8";
  // The scooter's rates are ~0.01 m/s: its thresholds are the paper's read in cm/s (docs/systems.md).
  b.learner_defaults = scooter_learner_params;
  b.rate_display = {"m/s", "cm/s", 100.0};  // speeds of ~1 cm/s
  b.default_integrator = "dopri";
  return b;
}
}  // namespace

HYBRIDLEARN_BUILT_IN_SYSTEM(scooter, 3) {
  static const SystemDescriptor d{
      "scooter",
      "the two-appendage scooting robot, simulated: servo angles x_I, reward +-xdot [m/s]",
      {key_integer("boundaries", ScooterSetup{}.boundaries, "decision boundaries eta (x_I is 2-D: at least n_I + 1)", 3),
       key_choice("direction", {"forward", "backward"}, "forward", "reward +xdot (forward) or -xdot (backward)"),
       key_real("servo_rate", ScooterSetup{}.servo_rate, "servo rate w [rad/s]: controllers {-w, 0, w}^2 minus (0, 0)", 0,
                ScooterParams{}.max_rate, true),
       key_real("offset_min_fraction", ScooterSetup{}.offset_min_fraction,
                "offsets stay in [fraction, 1] x h_max", 0, 1, true, true),
       key_bool("random_offsets", ScooterSetup{}.random_offsets, "initial offsets uniform in (0, h_max); false: at h_max")},
      build_scooter};
  return d;
}

}  // namespace hybridlearn
