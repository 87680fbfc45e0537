#pragma once
// The two-appendage scooting robot of Section IV-D of the paper, as a simulated planar model.
//
// A rigid body (the cardboard box with the electronics) stands on two servo-driven appendages, a
// front one and a back one, whose tips always touch the ground; it can only move along x, and only
// through the friction at the two tips. Model (docs/systems.md, "The scooting robot"):
//
//   * body frame: origin at the centre of mass, +x forward; the front hinge sits at
//     (front_mount, -mount_depth), the back hinge at (-back_mount, -mount_depth); the body pitches
//     by phi (nose up > 0);
//   * appendage angles theta_f, theta_b [rad] are measured from the body's axis, each turning
//     downward: 0 = lying flat, pointing outward (forward for the front, backward for the back),
//     pi/2 = straight down. The front tip is at hinge_f + l_f (cos theta_f, -sin theta_f) in the body
//     frame, the back tip at hinge_b + l_b (-cos theta_b, -sin theta_b);
//   * both tips on the ground fix the pitch phi(theta) (one scalar equation, Newton) and the
//     height; only the body's x is free;
//   * quasi-static: the body's inertia is neglected against friction (m a / (mu m g) ~ 1e-2 at
//     these speeds), so at every instant the two tip friction forces balance,
//       F_f + F_b = 0,  F_i = -N_i mu_i(sign v_i) v_i / sqrt(v_i^2 + eps^2),
//     with v_i = xdot + w_i the tip's ground velocity (w_i its velocity relative to the centre of
//     mass, from theta, u and phi_dot) and mu_i the coefficient for sliding forward (v_i > 0) or
//     backward, raised when the tip slides the way its appendage leans (ScooterParams::dig). The normal loads N_i follow from the vertical force and moment balance (the
//     friction moments cancel because both tips are on the ground): the lever rule
//     N_f = m g (-X_b) / (X_f - X_b), N_b = m g X_f / (X_f - X_b), X_i the tips' x relative to the
//     centre of mass. The left side is strictly increasing in xdot, so xdot is unique; it is found
//     by a safeguarded Newton iteration in the bracket [-max w_i, -min w_i].
//
// State rows: x_I = (theta_f, theta_b) [rad], x_E = (x) [m], r; u = (theta_f_dot, theta_b_dot)
// [rad/s] = f_I (servo rate control); reward rate R = direction * xdot [m/s].
#include <array>
#include <cstdint>
#include <memory>
#include <string_view>
#include <vector>

#include "hybridlearn/core/hybrid_system.hpp"
#include "hybridlearn/core/learner_params.hpp"
#include "hybridlearn/core/problem.hpp"

namespace hybridlearn {

struct ScooterParams {
  double mass = 0.3;           // body mass m [kg] (box, Arduino, servos, batteries)
  double gravity = 9.81;       // g [m/s^2]
  double front_mount = 0.12;   // front hinge ahead of the centre of mass [m]
  double back_mount = 0.10;    // back hinge behind the centre of mass [m] (a 22 cm box)
  double mount_depth = 0.02;   // both hinges this far below the centre of mass [m]
  double front_length = 0.04;  // l_f, hinge to tip [m]
  double back_length = 0.05;   // l_b [m]
  // Servo ranges, index 0 = front, 1 = back [rad]. The front servo turns past straight down
  // (pi/2) to 2.0 rad = 115 deg, so its appendage can lean back under the body; the back one stays
  // between nearly flat (0.2 rad = 11 deg) and nearly straight down (1.4 rad = 80 deg).
  std::array<double, 2> theta_min{0.2, 0.2};
  std::array<double, 2> theta_max{2.0, 1.4};
  double max_rate = 6.0;       // servo angular rate limit [rad/s]; controllers must not exceed it
  // Tip friction, index 0 = front tip, 1 = back tip. Coefficient when the tip slides forward
  // (v_i > 0) or backward, times (1 + dig_i sign(v_i) e_i), e_i the horizontal component of the
  // unit vector hinge -> tip (front: cos(theta_f - phi), back: -cos(theta_b + phi)): a tip that
  // slides away from its hinge, the way its appendage leans, digs its cardboard edge in (more
  // friction); sliding toward the hinge it trails (less). A vertical appendage (e_i ~ 0) is
  // direction-neutral, a flat one the most anisotropic, and the sign follows the lean: the front
  // laid flat grips forward sliding, turned past vertical it grips backward sliding. That makes a
  // back sweep move the body forward with the front up and backward with it flat (docs/systems.md).
  // dig_f > dig_b so the flat front's pawl beats the back's. Cardboard on wood: mu ~ 0.4.
  std::array<double, 2> mu_forward{0.4, 0.4};
  std::array<double, 2> mu_backward{0.4, 0.4};
  std::array<double, 2> dig{0.8, 0.3};  // |dig_i| < 1
  double slip_velocity = 1e-4;  // eps of the regularised Coulomb law [m/s] (creep below it)
};

// Everything the contact model computes at one state (for tests, plots and an emulator).
struct ScooterContact {
  double phi = 0.0, phi_dot = 0.0;  // body pitch [rad] and its rate [rad/s]
  std::array<double, 2> tip_x{};    // tips' x relative to the centre of mass [m] (front > 0 > back)
  std::array<double, 2> hinge_z{};  // hinges' heights above the ground [m] (> 0: the body is clear of it)
  std::array<double, 2> normal{};   // normal loads N_f, N_b [N], sum m g
  std::array<double, 2> relative_velocity{};  // w_i: tip velocity relative to the centre of mass [m/s]
  double body_velocity = 0.0;       // xdot [m/s]
  std::array<double, 2> tip_velocity{};  // v_i = xdot + w_i, over the ground [m/s]
  std::array<double, 2> mu{};            // the friction coefficient in effect at each tip
  std::array<double, 2> friction{};      // F_i [N] (sum 0 to the solver's accuracy)
  double friction_power = 0.0;           // sum F_i v_i [W], <= 0: friction only dissipates
};

// The contact model at one state; throws nothing (the parameters are validated by the system).
ScooterContact scooter_contact(const ScooterParams& p, double theta_f, double theta_b, double u_f, double u_b);

// Throws ValidationError("scooter." + field, ...) for a non-finite or non-positive value, a servo
// range outside (0, pi) or empty, or a geometry in which, somewhere in the servo box, the body
// would tip over (centre of mass not between the tips) or touch the ground.
void validate_scooter_params(const ScooterParams& p);

class ScooterSystem final : public HybridSystem {
 public:
  // n_I = 2, n_E = 1, m = 2; bounds [theta_min[0], theta_max[0]] x [theta_min[1], theta_max[1]].
  // direction: +1 (reward +xdot) or -1 (reward -xdot); anything else throws
  // ValidationError("--direction", ...).
  explicit ScooterSystem(ScooterParams p = {}, int direction = +1);
  std::string_view name() const override { return "scooter"; }
  bool internal_rate_is_input() const override { return true; }
  const ScooterParams& params() const noexcept { return p_; }
  int direction() const noexcept { return direction_; }
  void flow(int lanes, int stride, const double* x, const double* u, const double* params, double* dx) const override;
  // One reference: the best (in this direction) of a few hand-designed gaits at the default servo
  // rate, each a periodic loop over the whole servo box (scooter_hand_gaits).
  std::vector<ReferenceRate> references() const override;

 private:
  ScooterParams p_;
  int direction_;
};

// Hand-designed periodic gaits at servo rate w, with their mean xdot [m/s] (not signed by a
// direction): the paper's "front held up, back swept" and "front flat, back swept" (one appendage
// still at theta_max / theta_min, the other swept over its range and back; also the front straight
// down), the full box in both senses, and, over the square of the smaller range centred in the
// box, both appendages together and in opposition and the face-midpoint diamond in both senses. Computed by quadrature: under a constant input theta is
// linear in t and xdot depends on theta and u only, so a segment's displacement is an integral.
std::vector<ReferenceRate> scooter_hand_gaits(const ScooterParams& p, double w);

// Displacement [m] over one constant-input segment from (theta_f, theta_b) for time T
// (composite 8-point Gauss-Legendre on `panels` panels).
double scooter_segment_displacement(const ScooterParams& p, double theta_f, double theta_b, double u_f, double u_b,
                                    double T, int panels = 64);

inline constexpr double kScooterDefaultServoRate = 1.0471975511965976;  // 60 deg/s [rad/s]

struct ScooterSetup {
  int boundaries = 4;                          // eta; normals at 2 pi i / eta (as Brockett) in the box scaled to a square
  int direction = +1;                          // must match the system's
  double servo_rate = kScooterDefaultServoRate;  // w [rad/s]: controllers {-w, 0, w}^2 \ {(0, 0)}
  // Offsets are measured from the box centre; they stay in [offset_min_fraction, 1] x h_max, h_max
  // the largest that keeps the (mapped) eta-gon inside the servo box (each face's half-width for eta = 4).
  double offset_min_fraction = 0.05;
  bool random_offsets = true;  // uniform in (0, h_max), raised to the minimum; false: all at h_max
};

// The paper's learner constants are for rates of order 1; the scooter's rates are in m/s and of
// order 0.01, so the scooter reads them in cm/s: sigma_th2 and sigma_inf2 times 1e-4 (variances),
// and the boundary step c times 1e2 (the step is c times a rate difference, in rad). Without the
// c rescaling the boundaries barely move (~1e-4 rad per hit), and on 4 of 20 forward seeds the
// post-convergence hits let the stroke drift into a near-zero wiggle. Everything else is left as given.
LearnerParams scooter_learner_params(LearnerParams p);

// One learner's problem (seed -> initial offsets, RngStream::instance). Controllers in the order
// of their angle: (w,0), (w,w), (0,w), (-w,w), (-w,0), (-w,-w), (0,-w), (w,-w). Initial state: both
// appendages at the box centre, x = 0. Throws ValidationError naming the option.
LearningProblem make_scooter_problem(const ScooterSetup& setup, std::uint64_t seed,
                                     std::shared_ptr<const ScooterSystem> system);

}  // namespace hybridlearn
