#include "hybridlearn/systems/scooter.hpp"

#include <gtest/gtest.h>

#include "test_util.hpp"

#include <cmath>
#include <memory>
#include <numbers>
#include <string>
#include <vector>

#include "hybridlearn/core/batch.hpp"
#include "hybridlearn/base/error.hpp"
#include "hybridlearn/core/learner.hpp"
#include "hybridlearn/base/rng.hpp"
#include "hybridlearn/integrators/cvode_integrator.hpp"
#include "hybridlearn/integrators/dopri.hpp"
#include "hybridlearn/systems/brockett.hpp"

namespace hybridlearn {
namespace {

using testing::culprit_of;

constexpr double kW = kScooterDefaultServoRate;


// Friction that does not care about the sliding direction: mu_+ = mu_-, no digging.
ScooterParams symmetric_friction() {
  ScooterParams p;
  p.mu_forward = {0.4, 0.4};
  p.mu_backward = {0.4, 0.4};
  p.dig = {0.0, 0.0};
  return p;
}

TEST(Scooter, Dimensions) {
  const ScooterSystem s;
  EXPECT_EQ(s.name(), "scooter");
  EXPECT_EQ(s.n_internal(), 2);
  EXPECT_EQ(s.n_external(), 1);
  EXPECT_EQ(s.n_input(), 2);
  EXPECT_EQ(s.n_ode(), 4);
  EXPECT_EQ(s.n_params(), 0);
  EXPECT_TRUE(s.internal_rate_is_input());
  EXPECT_EQ(s.direction(), 1);
  EXPECT_EQ(ScooterSystem({}, -1).direction(), -1);
  EXPECT_EQ(s.lower()[0], s.params().theta_min[0]);
  EXPECT_EQ(s.lower()[1], s.params().theta_min[1]);
  EXPECT_EQ(s.upper()[0], s.params().theta_max[0]);
  EXPECT_EQ(s.upper()[1], s.params().theta_max[1]);
  EXPECT_EQ(culprit_of([] { ScooterSystem bad({}, 0); }), "direction");
  EXPECT_EQ(culprit_of([] {
              ScooterParams p;
              p.mass = -1;
              ScooterSystem bad(p);
            }),
            "scooter.mass");
  EXPECT_EQ(culprit_of([] {
              ScooterParams p;
              p.dig[1] = 1.0;
              ScooterSystem bad(p);
            }),
            "scooter.dig[1]");
  // The front hinge just ahead of the centre of mass and a long front appendage that turns far
  // back: leaning back, its tip ends up behind the centre of mass and the body tips over.
  EXPECT_EQ(culprit_of([] {
              ScooterParams p;
              p.front_mount = 0.02;
              p.front_length = 0.1;
              p.theta_max[0] = 2.8;
              validate_scooter_params(p);
            }),
            "scooter geometry");
}

// The contact model's own equations hold at random states: tips on the ground (pitch equation),
// loads summing to m g, the friction forces balancing, friction power <= 0.
TEST(Scooter, ContactModelBalancesAndDissipates) {
  const ScooterParams p;
  Rng r(5, RngStream::instance);
  const double mg = p.mass * p.gravity;
  int slipping = 0;
  for (int n = 0; n < 2000; ++n) {
    const double tf = r.uniform(p.theta_min[0], p.theta_max[0]), tb = r.uniform(p.theta_min[1], p.theta_max[1]);
    const double uf = r.uniform(-p.max_rate, p.max_rate), ub = r.uniform(-p.max_rate, p.max_rate);
    const ScooterContact c = scooter_contact(p, tf, tb, uf, ub);
    // Both tips at the same height relative to the centre of mass (the ground).
    const double zf = p.front_mount * std::sin(c.phi) - p.mount_depth * std::cos(c.phi) - p.front_length * std::sin(tf - c.phi);
    const double zb = -p.back_mount * std::sin(c.phi) - p.mount_depth * std::cos(c.phi) - p.back_length * std::sin(tb + c.phi);
    ASSERT_NEAR(zf, zb, 1e-14);
    EXPECT_NEAR(c.normal[0] + c.normal[1], mg, 1e-12);
    EXPECT_GT(c.normal[0], 0.0);
    EXPECT_GT(c.normal[1], 0.0);
    EXPECT_NEAR(c.friction[0] + c.friction[1], 0.0, 1e-9 * mg) << "n " << n;
    EXPECT_LE(c.friction_power, 0.0);
    for (int i = 0; i < 2; ++i) EXPECT_NEAR(c.tip_velocity[i], c.body_velocity + c.relative_velocity[i], 1e-15);
    // When the tips move relative to each other at least one slides: strictly dissipative.
    if (std::abs(c.relative_velocity[0] - c.relative_velocity[1]) > 1e-3) {
      EXPECT_LT(c.friction_power, 0.0);
      ++slipping;
    }
  }
  EXPECT_GT(slipping, 1000);
}

// Pitch rate: phi_dot is the time derivative of phi(theta(t)) (central difference, independent path).
TEST(Scooter, PitchRateIsTheDerivative) {
  const ScooterParams p;
  const double tf = 0.7, tb = 1.1, uf = 0.8, ub = -0.5, h = 1e-6;
  const ScooterContact c = scooter_contact(p, tf, tb, uf, ub);
  const double a = scooter_contact(p, tf + uf * h, tb + ub * h, 0, 0).phi,
               b = scooter_contact(p, tf - uf * h, tb - ub * h, 0, 0).phi;
  EXPECT_NEAR(c.phi_dot, (a - b) / (2 * h), 1e-8);
  const double xa = scooter_contact(p, tf + uf * h, tb + ub * h, 0, 0).tip_x[1],
               xb = scooter_contact(p, tf - uf * h, tb - ub * h, 0, 0).tip_x[1];
  EXPECT_NEAR(c.relative_velocity[1], (xa - xb) / (2 * h), 1e-9);
}

// No appendage motion, no body motion: with u = 0 both tips are at rest relative to the body, so
// xdot = 0 is the root of the force balance (exactly: the bracket is [0, 0]).
TEST(Scooter, NoMotionWithoutAppendageMotion) {
  const ScooterSystem s;
  Rng r(3, RngStream::instance);
  const int lanes = 11, S = 16;
  std::vector<double> x(4 * S), u(2 * S, 0.0), dx(4 * S, 1.0);
  for (int l = 0; l < lanes; ++l) {
    x[static_cast<std::size_t>(l)] = r.uniform(s.params().theta_min[0], s.params().theta_max[0]);
    x[static_cast<std::size_t>(S + l)] = r.uniform(s.params().theta_min[1], s.params().theta_max[1]);
    x[static_cast<std::size_t>(2 * S + l)] = r.uniform(-1, 1);
  }
  s.flow(lanes, S, x.data(), u.data(), nullptr, dx.data());
  for (int l = 0; l < lanes; ++l)
    for (int row = 0; row < 4; ++row) EXPECT_EQ(dx[static_cast<std::size_t>(row * S + l)], 0.0) << row;
}

// A lane's flow does not depend on the other lanes or its position (bit-identical batches).
TEST(Scooter, FlowIsPerLane) {
  const ScooterSystem s({}, -1);
  Rng r(4, RngStream::instance);
  const int lanes = 13, S = 16;
  std::vector<double> x(4 * S), u(2 * S), dx(4 * S);
  for (int l = 0; l < lanes; ++l) {
    x[static_cast<std::size_t>(l)] = r.uniform(0.3, 1.3);
    x[static_cast<std::size_t>(S + l)] = r.uniform(0.3, 1.3);
    u[static_cast<std::size_t>(l)] = r.uniform(-1, 1);
    u[static_cast<std::size_t>(S + l)] = r.uniform(-1, 1);
  }
  s.flow(lanes, S, x.data(), u.data(), nullptr, dx.data());
  for (int l = 0; l < lanes; ++l) {
    const double x1[4] = {x[static_cast<std::size_t>(l)], x[static_cast<std::size_t>(S + l)], 0, 0};
    const double u1[2] = {u[static_cast<std::size_t>(l)], u[static_cast<std::size_t>(S + l)]};
    double d1[4];
    s.flow(1, 1, x1, u1, nullptr, d1);
    for (int row = 0; row < 4; ++row) EXPECT_EQ(d1[row], dx[static_cast<std::size_t>(row * S + l)]);
    EXPECT_EQ(d1[3], -d1[2]);  // R = direction * xdot
  }
}

// Quasi-static: both friction forces scale with m g, so the speed does not depend on mass or g.
TEST(Scooter, SpeedIndependentOfMassAndGravity) {
  ScooterParams heavy;
  heavy.mass = 3.0;
  heavy.gravity = 1.62;
  const ScooterParams p;
  for (double tf : {0.3, 0.9, 1.3}) {
    const double a = scooter_contact(p, tf, 0.8, 0.7, -0.9).body_velocity,
                 b = scooter_contact(heavy, tf, 0.8, 0.7, -0.9).body_velocity;
    EXPECT_NEAR(a, b, 1e-15 + 1e-12 * std::abs(a));
  }
}

struct Seg {
  double tf, tb, uf, ub, T;
};
double displacement(const ScooterParams& p, const std::vector<Seg>& gait) {
  double dx = 0.0;
  for (const Seg& s : gait) dx += scooter_segment_displacement(p, s.tf, s.tb, s.uf, s.ub, s.T, 128);
  return dx;
}
// The same path in time reverse: segments in the opposite order, each from its end, input negated.
std::vector<Seg> reversed(const std::vector<Seg>& gait) {
  std::vector<Seg> r;
  for (auto it = gait.rbegin(); it != gait.rend(); ++it)
    r.push_back({it->tf + it->uf * it->T, it->tb + it->ub * it->T, -it->uf, -it->ub, it->T});
  return r;
}

// The servo box and the diamond through the midpoints of the smaller square, centred in it.
struct Box {
  double lf, hf, lb, hb, Cf, Cb, W;
};
Box box_of(const ScooterParams& p) {
  const double lf = p.theta_min[0], hf = p.theta_max[0], lb = p.theta_min[1], hb = p.theta_max[1];
  return {lf, hf, lb, hb, 0.5 * (lf + hf), 0.5 * (lb + hb), 0.5 * std::min(hf - lf, hb - lb)};
}
std::vector<Seg> diamond_of(const Box& b) {
  const double T = b.W / kW;
  return {{b.Cf + b.W, b.Cb, -kW, kW, T},
          {b.Cf, b.Cb + b.W, -kW, -kW, T},
          {b.Cf - b.W, b.Cb, kW, -kW, T},
          {b.Cf, b.Cb - b.W, kW, kW, T}};
}
// The front held at tf, the back swept over [lo, hi] and back.
std::vector<Seg> back_sweep(double tf, double lo, double hi) {
  const double T = (hi - lo) / kW;
  return {{tf, lo, 0, kW, T}, {tf, hi, 0, -kW, T}};
}

// Reversing a gait reverses the motion. What is exact, and asserted: with direction-independent
// friction (mu_+ = mu_-, dig = 0) the force balance is odd, G(-v; -w) = -G(v; w), so the body
// velocity at the same theta with the opposite input is exactly opposite, and the time-reversed
// controller sequence gives exactly the opposite displacement (here: the face-midpoint diamond,
// a loop that moves the body by centimetres). With the default (anisotropic, lean-dependent)
// friction this is not an identity, and the model is built so that it fails: what holds is the
// mirror one, reversing the gait *and* swapping mu_+ <-> mu_- and dig -> -dig reverses the
// displacement (the law is odd under that swap whatever the lean). A one-appendage sweep is its
// own time reverse and still moves (a ratchet), so for it "reversing reverses" cannot hold; its
// direction is set by the front's angle instead (FrontAngleSetsTheDirectionOfABackSweep).
TEST(Scooter, ReversingAGaitReversesTheMotion) {
  const ScooterParams sym = symmetric_friction();
  const std::vector<Seg> diamond = diamond_of(box_of(sym));
  const double fwd = displacement(sym, diamond), back = displacement(sym, reversed(diamond));
  EXPECT_GT(std::abs(fwd), 5e-3);  // > 5 mm per cycle: a real loop gait
  EXPECT_NEAR(back, -fwd, 1e-9 * std::abs(fwd));

  const ScooterParams p;
  const Box bx = box_of(p);
  ScooterParams mirror = p;
  mirror.mu_forward = p.mu_backward;
  mirror.mu_backward = p.mu_forward;
  mirror.dig = {-p.dig[0], -p.dig[1]};
  for (const auto& gait : {diamond_of(bx), back_sweep(bx.hf, bx.lb, bx.hb), back_sweep(bx.lf, bx.lb, bx.hb)}) {
    const double a = displacement(p, gait), b = displacement(mirror, reversed(gait));
    EXPECT_GT(std::abs(a), 1e-3);
    EXPECT_NEAR(b, -a, 1e-9 * std::abs(a));
  }
  // The back sweep: the same displacement both ways round (it is its own reverse).
  for (double tf : {bx.lf, bx.hf}) {
    const std::vector<Seg> sweep = back_sweep(tf, bx.lb, bx.hb);
    EXPECT_GT(displacement(p, sweep) * displacement(p, reversed(sweep)), 0.0);
  }
}

// The paper's two gaits: with the front appendage at a large angle (here past vertical, leaning
// back) a back-and-forth sweep of the back appendage moves the body forward; with the front laid
// flat the same sweep moves it backward.
//
// Closed form (rate-independent limit eps -> 0). During a stroke the body velocity lies between
// -w_f and -w_b, and the tip with the larger friction capacity N_i mu_i (mu_i for the way it would
// slide) sticks. Forward ratchet: on the power stroke (theta_b falling, the tips part) the back
// sticks, N_b mu_b^- > N_f mu_f^+; on the return (theta_b rising) the front sticks, N_f mu_f^- >
// N_b mu_b^+. Then the cycle's displacement is -int_power w_b - int_return w_f = the change of the
// tip separation S = X_f - X_b over the power stroke, S(lo) - S(hi) > 0 (int w_f over a cycle is 0
// as X_f depends on theta only). Backward ratchet: the inequalities reversed, displacement
// S(hi) - S(lo) < 0. Asserted: at the front's two extremes the matching inequalities hold all along
// the sweep, and the quadrature displacement equals the closed form to 1 % (the regularised law
// creeps below eps; the stick-slip switches are smoothed over ~eps).
TEST(Scooter, FrontAngleSetsTheDirectionOfABackSweep) {
  const ScooterParams p;
  const Box bx = box_of(p);
  for (const double tf : {bx.hf, bx.lf}) {
    const bool forward = tf == bx.hf;
    // The front leans back (tip behind its hinge) when up, forward when flat.
    const ScooterContact mid = scooter_contact(p, tf, bx.Cb, 0, 0);
    EXPECT_EQ(mid.tip_x[0] < p.front_mount, forward);
    for (int k = 0; k <= 40; ++k) {
      const double tb = bx.lb + (bx.hb - bx.lb) * k / 40.0;
      // The coefficient in effect at a tip during a stroke at servo rate ub (from the solver).
      auto mu_at = [&](double ub, int tip) { return scooter_contact(p, tf, tb, 0.0, ub).mu[static_cast<std::size_t>(tip)]; };
      const ScooterContact c = scooter_contact(p, tf, tb, 0, 0);
      const double Nf = c.normal[0], Nb = c.normal[1];
      // The power stroke (u_b < 0): the front slides forward, the back backward, if they slide.
      const double mf_plus = p.mu_forward[0] * (1.0 + p.dig[0] * std::cos(tf - c.phi));
      const double mf_minus = p.mu_backward[0] * (1.0 - p.dig[0] * std::cos(tf - c.phi));
      const double mb_minus = p.mu_backward[1] * (1.0 + p.dig[1] * std::cos(tb + c.phi));
      const double mb_plus = p.mu_forward[1] * (1.0 - p.dig[1] * std::cos(tb + c.phi));
      // Cross-check with the solver: the tip that should slip does, with these coefficients.
      if (forward) {
        EXPECT_NEAR(mu_at(-kW, 0), mf_plus, 1e-12) << tb;
        EXPECT_NEAR(mu_at(kW, 1), mb_plus, 1e-12) << tb;
      } else {
        EXPECT_NEAR(mu_at(-kW, 1), mb_minus, 1e-12) << tb;
        EXPECT_NEAR(mu_at(kW, 0), mf_minus, 1e-12) << tb;
      }
      if (forward) {
        EXPECT_GT(Nb * mb_minus, Nf * mf_plus) << tb;
        EXPECT_GT(Nf * mf_minus, Nb * mb_plus) << tb;
      } else {
        EXPECT_GT(Nf * mf_plus, Nb * mb_minus) << tb;
        EXPECT_GT(Nb * mb_plus, Nf * mf_minus) << tb;
      }
    }
    auto separation = [&](double tb) {
      const ScooterContact c = scooter_contact(p, tf, tb, 0, 0);
      return c.tip_x[0] - c.tip_x[1];
    };
    const double closed = (forward ? 1.0 : -1.0) * (separation(bx.lb) - separation(bx.hb));
    const double d = displacement(p, back_sweep(tf, bx.lb, bx.hb));
    EXPECT_EQ(d > 0.0, forward) << tf;
    EXPECT_GT(std::abs(closed), 0.02);  // > 2 cm per cycle
    EXPECT_NEAR(d, closed, 0.01 * std::abs(closed)) << tf;
  }
}

// Replays a fixed controller sequence (indices into the problem's controllers) from the problem's
// initial state, recording x_E at every boundary hit.
class Replay final : public HitHandler {
 public:
  explicit Replay(std::vector<int> seq) : seq_(std::move(seq)) {}
  void start(LearnerBatch& b) { begin(b); }
  void on_hits(LearnerBatch& b, std::span<const int>) override {
    xs.push_back(b.x[b.at(2, 0)]);
    ts.push_back(b.t[0]);
    hits.push_back(b.hit[0]);
    if (++seg_ >= static_cast<int>(seq_.size())) {
      b.phase[0] = LanePhase::done;
      return;
    }
    begin(b);
  }
  std::vector<double> xs, ts;
  std::vector<int> hits;

 private:
  void begin(LearnerBatch& b) {
    const int a = seq_[static_cast<std::size_t>(seg_)];
    for (int j = 0; j < 2; ++j) b.u[b.at(j, 0)] = b.controllers[b.ctrl_at(a, j, 0)];
    b.seg_t0[0] = b.t[0];
    b.seg_r0[0] = b.x[b.at(3, 0)];
  }
  std::vector<int> seq_;
  int seg_ = 0;
};

Replay replay(SegmentIntegrator& integ, const LearningProblem& prob, const std::vector<int>& seq) {
  LearnerParams lp;
  lp.corner_eps = 0.0;
  LearnerBatch b({prob}, {lp}, {0});
  Replay r(seq);
  r.start(b);
  integ.run(b, r);
  EXPECT_NE(b.phase[0], LanePhase::failed) << b.results[0].failure;
  return r;
}

// CVODE (Adams, root finding) and the batched Dormand-Prince (exact crossing times) replay the
// same gait: a diamond-like loop through the learner's own boundaries, 24 segments. Asserted: the
// same boundary sequence, hit times within 1e-9 s (both exact in theta), and x within 1e-7 m
// (dopri at rtol 1e-9) of each other; and within 2e-5 m of Gauss-Legendre quadrature of the
// segments (an independent path, coarser at the stick-slip switches).
TEST(Scooter, CvodeAndDopriAgreeOnAReplayedGait) {
  const auto sys = std::make_shared<const ScooterSystem>();
  ScooterSetup st;
  st.random_offsets = false;
  LearningProblem prob = make_scooter_problem(st, 1, sys);
  // All four faces as far from the centre as the back's (narrower) range allows: a square.
  prob.boundaries.offsets.setConstant(prob.boundaries.offset_max[1]);
  // Controllers in angle order: 1 = (w, w), 3 = (-w, w), 5 = (-w, -w), 7 = (w, -w); from the centre,
  // (w, 0) to the theta_f face, then the diamond through the square's face midpoints, repeated.
  std::vector<int> seq = {0};
  for (int k = 0; k < 6; ++k)
    for (int a : {3, 5, 7, 1}) seq.push_back(a);
  CvodeOptions co;
  co.rtol = 1e-11;
  co.atol = 1e-13;
  CvodeIntegrator cv(co);
  DopriOptions dop;
  dop.rtol = 1e-9;
  dop.atol = 1e-12;
  BatchedDopriIntegrator dp(dop);
  const Replay a = replay(cv, prob, seq), b = replay(dp, prob, seq);
  ASSERT_EQ(a.xs.size(), seq.size());
  ASSERT_EQ(b.xs.size(), seq.size());
  double xq = 0.0, tf = prob.initial_state[0], tb = prob.initial_state[1];
  for (std::size_t i = 0; i < seq.size(); ++i) {
    EXPECT_EQ(a.hits[i], b.hits[i]) << i;
    EXPECT_NEAR(a.ts[i], b.ts[i], 1e-9) << i;
    EXPECT_NEAR(a.xs[i], b.xs[i], 1e-7) << i;
    const double uf = prob.controllers.inputs(seq[i], 0), ub = prob.controllers.inputs(seq[i], 1);
    const double T = a.ts[i] - (i ? a.ts[i - 1] : 0.0);
    xq += scooter_segment_displacement(sys->params(), tf, tb, uf, ub, T, 256);
    tf += uf * T;
    tb += ub * T;
    // The quadrature is the coarser path: xdot(theta) turns sharply where a tip changes from
    // sticking to slipping (within eps = 1e-4 m/s), which fixed panels resolve to ~4e-6 m.
    EXPECT_NEAR(a.xs[i], xq, 2e-5) << i;
  }
  EXPECT_GT(std::abs(a.xs.back()), 0.05);  // the gait goes somewhere (> 5 cm in 6 loops)
}

TEST(Scooter, ProblemShape) {
  const auto sys = std::make_shared<const ScooterSystem>();
  const LearningProblem p = make_scooter_problem(ScooterSetup{}, 7, sys);
  ASSERT_EQ(p.controllers.size(), 8);
  for (int a = 0; a < 8; ++a) {
    const double uf = p.controllers.inputs(a, 0), ub = p.controllers.inputs(a, 1);
    EXPECT_TRUE(uf == 0 || std::abs(uf) == kW);
    EXPECT_TRUE(ub == 0 || std::abs(ub) == kW);
    EXPECT_FALSE(uf == 0 && ub == 0);
    for (int b = 0; b < a; ++b) EXPECT_NE(p.controllers.inputs.row(a), p.controllers.inputs.row(b));
  }
  EXPECT_EQ(p.boundaries.size(), 4);
  const ScooterParams& sp = sys->params();
  const double Cf = 0.5 * (sp.theta_min[0] + sp.theta_max[0]), Cb = 0.5 * (sp.theta_min[1] + sp.theta_max[1]);
  EXPECT_EQ(p.boundaries.centre[0], Cf);
  EXPECT_EQ(p.boundaries.centre[1], Cb);
  EXPECT_EQ(p.initial_state, Eigen::Vector3d(Cf, Cb, 0));
  // eta = 4: the Brockett normals stay on the axes, exactly, and each face can reach its own side
  // of the rectangular servo box (the front's range is wider than the back's).
  const double hm = brockett_max_offset(4);
  for (int i = 0; i < 4; ++i) {
    EXPECT_EQ(std::abs(p.boundaries.normals(i, i % 2)), 1.0) << i;
    EXPECT_EQ(p.boundaries.normals(i, 1 - i % 2), 0.0) << i;
    EXPECT_DOUBLE_EQ(p.boundaries.offset_max[i], hm * 0.5 * (sp.theta_max[i % 2] - sp.theta_min[i % 2])) << i;
  }
  EXPECT_NO_THROW(validate_problem(p));
  for (int eta : {3, 4, 6, 8}) {
    ScooterSetup st;
    st.boundaries = eta;
    for (std::uint64_t seed = 0; seed < 10; ++seed) EXPECT_NO_THROW(validate_problem(make_scooter_problem(st, seed, sys)));
  }
  auto bad = [&](ScooterSetup st) { return culprit_of([&] { make_scooter_problem(st, 1, sys); }); };
  ScooterSetup st;
  st.direction = -1;
  EXPECT_EQ(bad(st), "direction");
  st = {};
  st.boundaries = 2;
  EXPECT_EQ(bad(st), "boundaries");
  st = {};
  st.servo_rate = 100.0;
  EXPECT_EQ(bad(st), "servo_rate");
  EXPECT_EQ(culprit_of([] { make_scooter_problem({}, 1, nullptr); }), "system");
}

// Learning converges on 4 seeds to a gait in the asked direction: every greedy speed (reward
// rate: +xdot forward, -xdot backward) positive and above 25 % of the best hand-designed gait for
// that direction (docs/systems.md measures 20 seeds; the learned gaits beat the hand gaits).
void expect_learns(int direction) {
  const auto sys = std::make_shared<const ScooterSystem>(ScooterParams{}, direction);
  const double hand = sys->references().at(0).rate;
  ASSERT_GT(hand, 0.01);  // > 1 cm/s either way
  ScooterSetup st;
  st.direction = direction;
  std::vector<LearningProblem> probs;
  std::vector<LearnerParams> params;
  std::vector<std::uint64_t> seeds;
  for (int i = 0; i < 4; ++i) {
    seeds.push_back(derive_seed(1, static_cast<std::uint64_t>(i)));
    probs.push_back(make_scooter_problem(st, seeds.back(), sys));
    params.push_back(scooter_learner_params(LearnerParams{}));
  }
  LearnerBatch b(probs, params, seeds);
  BatchedDopriIntegrator dp;
  train(b, dp);
  for (const LaneResult& r : b.results) {
    EXPECT_FALSE(r.failed()) << r.failure;
    EXPECT_TRUE(r.periodic) << r.seed;
    EXPECT_GT(r.greedy_rate, 0.25 * hand) << r.seed;
  }
}

TEST(Scooter, LearnsToScootForward) { expect_learns(+1); }
TEST(Scooter, LearnsToScootBackward) { expect_learns(-1); }

}  // namespace
}  // namespace hybridlearn
