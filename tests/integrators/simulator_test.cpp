// Every integrator through the same tests (Drake's typed integrator tests), under the one segment
// loop (core/simulator): closed-form segments of Brockett's system; a system whose internal rate
// is not the input (x_I' = -x_I + u, crossing times in closed form) on the integrators that step;
// and the lane failures, each worded once and naming the lane and its controller.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "hybridlearn/base/error.hpp"
#include "hybridlearn/core/simulator.hpp"
#include "hybridlearn/integrators/analytic.hpp"
#include "hybridlearn/integrators/cvode_integrator.hpp"
#include "hybridlearn/integrators/dopri.hpp"
#include "test_util.hpp"

namespace hybridlearn {
namespace {

// x_I' = -x_I + u (x_I relaxes towards u), x_E' = x_I1, reward rate = x_E'. Not f_I = u, so the
// crossing must be found by root finding; in closed form x_I(t) = u + (x0 - u) e^-t.
class RelaxingSystem final : public HybridSystem {
 public:
  RelaxingSystem() : HybridSystem(2, 1, 2, Eigen::Vector2d(-1, -1), Eigen::Vector2d(1, 1)) {}
  std::string_view name() const override { return "relaxing"; }
  void flow(int lanes, int S, const double* x, const double* u, const double*, double* dx) const override {
    for (int l = 0; l < lanes; ++l) {
      dx[l] = -x[l] + u[l];
      dx[S + l] = -x[S + l] + u[S + l];
      dx[2 * S + l] = x[l];
      dx[3 * S + l] = x[l];
    }
  }
};

using Control = std::array<double, 2>;

// Replays fixed controls, one per segment and lane, and records every crossing.
struct Replay final : HitHandler {
  struct Hit {
    double t;
    std::vector<double> x;  // the ODE state at the crossing
    int boundary;
  };
  std::vector<std::vector<Control>> controls;  // per lane
  std::vector<std::vector<Hit>> hits;          // per lane
  std::vector<std::size_t> seg;
  void begin(LearnerBatch& b) {
    hits.assign(controls.size(), {});
    seg.assign(controls.size(), 0);
    for (int l = 0; l < b.lanes(); ++l) set(b, l);
  }
  void set(LearnerBatch& b, int l) {
    const Control& u = controls[static_cast<std::size_t>(l)][seg[static_cast<std::size_t>(l)]];
    for (int j = 0; j < 2; ++j) b.u[b.at(j, l)] = u[static_cast<std::size_t>(j)];
    b.xi[static_cast<std::size_t>(l)] = static_cast<int>(seg[static_cast<std::size_t>(l)]) + 2;  // "controller 3, 4, ..."
    b.seg_t0[static_cast<std::size_t>(l)] = b.t[static_cast<std::size_t>(l)];
  }
  void on_hits(LearnerBatch& b, std::span<const int> lanes) override {
    for (int l : lanes) {
      const auto L = static_cast<std::size_t>(l);
      Hit h{b.t[L], {}, b.hit[L]};
      for (int r = 0; r < b.shape().n_ode(); ++r) h.x.push_back(b.x[b.at(r, l)]);
      hits[L].push_back(h);
      if (++seg[L] >= controls[L].size()) b.phase[L] = LanePhase::done;
      else set(b, l);
    }
  }
};

// The square |x_j| <= h (4 faces) around the origin, for either system.
LearningProblem square(std::shared_ptr<const HybridSystem> sys, double h = 0.5) {
  LearningProblem p = testing::square_problem(h);
  p.system = std::move(sys);
  p.controllers.inputs *= 2.0;  // fast enough to cross |x_j| = h under x' = -x + u too
  return p;
}

struct Ran {
  std::unique_ptr<LearnerBatch> batch;
  Replay replay;
};

// One lane per control list, lane l with params[l], all from the origin.
Ran run(SegmentIntegrator& integ, const LearningProblem& p, std::vector<std::vector<Control>> controls,
        const std::vector<LearnerParams>& params) {
  std::vector<std::uint64_t> seeds;
  for (std::size_t i = 0; i < controls.size(); ++i) seeds.push_back(i + 1);
  Ran r{std::make_unique<LearnerBatch>(std::vector<LearningProblem>(controls.size(), p), params, seeds), {}};
  r.replay.controls = std::move(controls);
  r.replay.begin(*r.batch);
  integ.run(*r.batch, r.replay);
  return r;
}

// Closed-form segment: the first face crossed from inside to outside, the earliest of the faces'
// own closed-form crossing times time_to_face(d_i, h_i) (infinite where it never crosses).
struct Expected {
  double tau;
  int face;
};
template <class TimeToFace>
Expected first_face(const LearningProblem& p, TimeToFace time_to_face) {
  Expected e{INFINITY, -1};
  for (int i = 0; i < p.boundaries.size(); ++i) {
    const double t = time_to_face(p.boundaries.normals.row(i).transpose(), p.boundaries.offsets(i));
    if (t > 0 && t < e.tau) e = {t, i};
  }
  return e;
}

template <class T>
struct Traits;
template <>
struct Traits<AnalyticIntegrator> {
  static constexpr bool general_flows = false;
  static constexpr double brockett_tol = 1e-12;
  static std::unique_ptr<SegmentIntegrator> make() { return std::make_unique<AnalyticIntegrator>(); }
};
template <>
struct Traits<BatchedDopriIntegrator> {
  static constexpr bool general_flows = true;
  static constexpr double brockett_tol = 1e-12;  // polynomial segments: Dormand-Prince is exact
  static std::unique_ptr<SegmentIntegrator> make() { return std::make_unique<BatchedDopriIntegrator>(); }
};
template <>
struct Traits<CvodeIntegrator> {
  static constexpr bool general_flows = true;
  static constexpr double brockett_tol = 1e-7;  // root finding at rtol 1e-8
  static std::unique_ptr<SegmentIntegrator> make() { return std::make_unique<CvodeIntegrator>(); }
};

template <class T>
class EveryIntegrator : public ::testing::Test {};
using Integrators = ::testing::Types<AnalyticIntegrator, BatchedDopriIntegrator, CvodeIntegrator>;
TYPED_TEST_SUITE(EveryIntegrator, Integrators);

// Six segments over four different faces, never through a corner.
const std::vector<Control> kTour = {{2, 0}, {-1, 2}, {-2, -1}, {1, -2}, {2, 1}, {-1, 2}};

TYPED_TEST(EveryIntegrator, BrockettSegmentsAreClosedForm) {
  const auto integ = Traits<TypeParam>::make();
  const LearningProblem p = square(testing::brockett());
  const Replay r = run(*integ, p, {kTour}, {LearnerParams{}}).replay;
  ASSERT_EQ(r.hits[0].size(), kTour.size());
  // Brockett: x_I moves linearly, x_E' = x1 u2 - x2 u1 is constant along a segment.
  Eigen::Vector2d x(0, 0);
  double t = 0, xe = 0;
  const double tol = Traits<TypeParam>::brockett_tol;
  for (std::size_t s = 0; s < kTour.size(); ++s) {
    const Eigen::Vector2d u(kTour[s][0], kTour[s][1]);
    const Expected e = first_face(p, [&](const Eigen::Vector2d& d, double h) {
      return d.dot(u) > 0 ? (h - d.dot(x)) / d.dot(u) : INFINITY;
    });
    const Replay::Hit& got = r.hits[0][s];
    EXPECT_EQ(got.boundary, e.face) << "segment " << s;
    xe += (x(0) * u(1) - x(1) * u(0)) * e.tau;
    x += u * e.tau;
    t += e.tau;
    EXPECT_NEAR(got.t, t, tol) << "segment " << s;
    EXPECT_NEAR(got.x[0], x(0), tol) << "segment " << s;
    EXPECT_NEAR(got.x[1], x(1), tol) << "segment " << s;
    EXPECT_NEAR(got.x[2], xe, tol) << "segment " << s;
    EXPECT_NEAR(got.x[3], xe, tol) << "segment " << s;  // reward accumulator: R = x_E'
    x = Eigen::Vector2d(got.x[0], got.x[1]);  // go on from where the integrator is
    xe = got.x[2];
    t = got.t;
  }
}

// The crossing times of x' = -x + u in closed form: t = ln(d.(x0 - u) / (h - d.u)).
std::vector<Replay::Hit> relaxing_closed_form(const LearningProblem& p, const std::vector<Control>& controls,
                                              const std::vector<Replay::Hit>& from) {
  std::vector<Replay::Hit> want;
  Eigen::Vector2d x(0, 0);
  double t = 0, xe = 0;
  for (std::size_t s = 0; s < controls.size(); ++s) {
    const Eigen::Vector2d u(controls[s][0], controls[s][1]);
    const Expected e = first_face(p, [&](const Eigen::Vector2d& d, double h) {
      const double ratio = d.dot(x - u) / (h - d.dot(u));
      return d.dot(u - x) > 0 && ratio > 1.0 ? std::log(ratio) : INFINITY;  // moving out, and gets there
    });
    const double decay = std::exp(-e.tau);
    const Eigen::Vector2d x1 = u + (x - u) * decay;
    xe += u(0) * e.tau + (x(0) - u(0)) * (1.0 - decay);
    want.push_back({t + e.tau, {x1(0), x1(1), xe, xe}, e.face});
    if (s < from.size()) {  // go on from where the integrator is, so errors do not accumulate
      t = from[s].t;
      x = Eigen::Vector2d(from[s].x[0], from[s].x[1]);
      xe = from[s].x[2];
    }
  }
  return want;
}

TYPED_TEST(EveryIntegrator, InternalRateNotTheInputCrossesWhereTheClosedFormDoes) {
  const auto integ = Traits<TypeParam>::make();
  const LearningProblem p = square(std::make_shared<const RelaxingSystem>());
  if (!Traits<TypeParam>::general_flows) {
    EXPECT_THROW(run(*integ, p, {kTour}, {LearnerParams{}}), ValidationError);
    return;
  }
  const Ran ran = run(*integ, p, {kTour}, {LearnerParams{}});
  const Replay& r = ran.replay;
  ASSERT_FALSE(ran.batch->results[0].failed()) << ran.batch->results[0].failure;
  ASSERT_EQ(r.hits[0].size(), kTour.size());
  const std::vector<Replay::Hit> want = relaxing_closed_form(p, kTour, r.hits[0]);
  // Stated tolerance of the default settings (dopri rtol 1e-6, CVODE rtol 1e-8): 1e-6 in time and state.
  for (std::size_t s = 0; s < kTour.size(); ++s) {
    const Replay::Hit& got = r.hits[0][s];
    EXPECT_EQ(got.boundary, want[s].boundary) << "segment " << s;
    EXPECT_NEAR(got.t, want[s].t, 1e-6) << "segment " << s;
    for (std::size_t j = 0; j < 4; ++j) EXPECT_NEAR(got.x[j], want[s].x[j], 1e-6) << "segment " << s << " x" << j;
    // On the face it reports (from outside or on it: only inside-to-outside crossings count).
    const Eigen::Vector2d d = p.boundaries.normals.row(got.boundary).transpose();
    EXPECT_NEAR(d.dot(Eigen::Vector2d(got.x[0], got.x[1])), p.boundaries.offsets(got.boundary), 1e-9);
  }
}

TEST(GeneralFlows, DopriAndCvodeAgree) {
  const LearningProblem p = square(std::make_shared<const RelaxingSystem>());
  BatchedDopriIntegrator dopri;
  CvodeIntegrator cvode;
  const Replay rd = run(dopri, p, {kTour}, {LearnerParams{}}).replay, rc = run(cvode, p, {kTour}, {LearnerParams{}}).replay;
  ASSERT_EQ(rd.hits[0].size(), rc.hits[0].size());
  for (std::size_t s = 0; s < rd.hits[0].size(); ++s) {
    EXPECT_EQ(rd.hits[0][s].boundary, rc.hits[0][s].boundary) << "segment " << s;
    EXPECT_NEAR(rd.hits[0][s].t, rc.hits[0][s].t, 2e-6) << "segment " << s;
    EXPECT_NEAR(rd.hits[0][s].x[2], rc.hits[0][s].x[2], 2e-6) << "segment " << s;
  }
}

TEST(GeneralFlows, TighterDopriToleranceConvergesOnTheClosedForm) {
  const LearningProblem p = square(std::make_shared<const RelaxingSystem>());
  DopriOptions tight;
  tight.rtol = 1e-10;
  tight.atol = 1e-12;
  BatchedDopriIntegrator loose, fine(tight);
  const Replay rl = run(loose, p, {kTour}, {LearnerParams{}}).replay, rf = run(fine, p, {kTour}, {LearnerParams{}}).replay;
  const auto wl = relaxing_closed_form(p, kTour, rl.hits[0]), wf = relaxing_closed_form(p, kTour, rf.hits[0]);
  double el = 0, ef = 0;
  for (std::size_t s = 0; s < kTour.size(); ++s) {
    el = std::max(el, std::abs(rl.hits[0][s].t - wl[s].t));
    ef = std::max(ef, std::abs(rf.hits[0][s].t - wf[s].t));
  }
  EXPECT_LT(ef, 1e-9);
  EXPECT_LT(ef, el);  // the crossing error is the integrator's, not the root finder's
}

int occurrences(const std::string& text, const std::string& what) {
  int n = 0;
  for (auto at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
  return n;
}

// Lane 0 runs one good segment; lane 1 gets `bad` as its first controller ("controller 3").
void expect_lane_one_fails(SegmentIntegrator& integ, const LearningProblem& p, Control bad, LearnerParams lane1,
                           const std::string& why) {
  const Ran ran = run(integ, p, {{{2, 0}}, {bad}}, {LearnerParams{}, lane1});
  const Replay& r = ran.replay;
  const LearnerBatch* b = ran.batch.get();
  EXPECT_FALSE(b->results[0].failed()) << b->results[0].failure;
  EXPECT_EQ(r.hits[0].size(), 1u);
  ASSERT_TRUE(b->results[1].failed());
  const std::string& msg = b->results[1].failure;
  EXPECT_EQ(occurrences(msg, why), 1) << msg;
  EXPECT_EQ(occurrences(msg, "controller 3: "), 1) << msg;
  EXPECT_EQ(occurrences(msg, "lane"), 0) << msg;  // a row must not depend on its lane in the batch
  EXPECT_TRUE(r.hits[1].empty());
  // The same learner alone in its batch (lane 0) fails with the same words.
  const Ran alone = run(integ, p, {{bad}}, {lane1});
  EXPECT_EQ(alone.batch->results[0].failure, msg);
}

TYPED_TEST(EveryIntegrator, NoCrossingAheadFailsTheLaneOnce) {
  const auto integ = Traits<TypeParam>::make();
  expect_lane_one_fails(*integ, square(testing::brockett()), {0, 0}, LearnerParams{}, "no crossing ahead");
}

TYPED_TEST(EveryIntegrator, MaxSegmentTimeFailsTheLaneOnce) {
  const auto integ = Traits<TypeParam>::make();
  LearnerParams capped;
  capped.max_segment_time = 0.1;  // the crossing is 0.25 away
  expect_lane_one_fails(*integ, square(testing::brockett()), {2, 0}, capped,
                        "no boundary crossing within max_segment_time");
}

TYPED_TEST(EveryIntegrator, GeneralFlowThatNeverCrossesHitsMaxSegmentTime) {
  const auto integ = Traits<TypeParam>::make();
  LearnerParams capped;
  capped.max_segment_time = 5.0;
  const LearningProblem p = square(std::make_shared<const RelaxingSystem>());
  if (!Traits<TypeParam>::general_flows) {  // an integrator without stepping refuses such a flow outright
    EXPECT_THROW(run(*integ, p, std::vector<std::vector<Control>>{{Control{0.3, 0}}}, {capped}), ValidationError);
    return;
  }
  // x1 relaxes towards 0.3, inside the face at 0.5: no crossing, ever.
  expect_lane_one_fails(*integ, p, {0.3, 0}, capped, "no boundary crossing within max_segment_time");
}

TEST(Guards, IllinoisFindsABracketedRootFromTheOutsideSide) {
  int evals = 0;
  const auto f = [&](double x) {
    ++evals;
    return std::exp(x) - 2.0;
  };
  const double root = illinois_root(f, 0.0, f(0.0), 1.0, f(1.0), 1e-14);
  EXPECT_NEAR(root, std::log(2.0), 1e-13);
  EXPECT_GE(f(root), 0.0);
  EXPECT_LT(evals, 20);  // superlinear, not bisection's ~47
}

// Faces of the square |x_j| <= 1 in the general form: +x1, +x2, -x1, -x2.
struct UnitSquare {
  std::vector<double> normals{1, 0, 0, 1, -1, 0, 0, -1}, centre{0, 0}, offsets{1, 1, 1, 1};
  LaneBoundaries faces{2, 4, normals.data(), centre.data(), offsets.data(), 1};
};

StepCrossing cross_line(const UnitSquare& sq, Eigen::Vector2d from, Eigen::Vector2d to) {
  std::vector<double> g0(4), g1(4), x(2);
  guard_values(sq.faces, from.data(), 1, g0.data());
  guard_values(sq.faces, to.data(), 1, g1.data());
  const auto line = [&](double theta, double* out) {
    for (int j = 0; j < 2; ++j) out[j] = from(j) + theta * (to(j) - from(j));
  };
  return crossing_in_step(sq.faces, g0.data(), g1.data(), line, x.data(), 1e-14);
}

TEST(Guards, TheEarliestOfTwoCrossingsInAStepWins) {
  const UnitSquare sq;
  // From the origin to (2, 3): out through x2 = 1 at theta 1/3 before x1 = 1 at theta 1/2.
  const StepCrossing c = cross_line(sq, {0, 0}, {2, 3});
  EXPECT_EQ(c.boundary, 1);
  EXPECT_NEAR(c.theta, 1.0 / 3, 1e-13);
}

TEST(Guards, OnlyInsideToOutsideCrossingsCount) {
  const UnitSquare sq;
  // From outside -x1 (x1 = -3) in through it and out through +x1 at x1 = 1 (theta 2/3).
  const StepCrossing through = cross_line(sq, {-3, 0}, {3, 0});
  EXPECT_EQ(through.boundary, 0);
  EXPECT_NEAR(through.theta, 2.0 / 3, 1e-13);
  // Coming back in from outside is no crossing.
  EXPECT_EQ(cross_line(sq, {-3, 0}, {0, 0}).boundary, -1);
  EXPECT_EQ(cross_line(sq, {0.2, 0}, {0.9, 0.5}).boundary, -1);  // inside all along
}

TEST(Guards, AxisShortcutAndGeneralFormAgree) {
  UnitSquare sq;
  LaneBoundaries axis = sq.faces;
  const int index[4] = {0, 1, 0, 1};
  const double sign[4] = {1, 1, -1, -1};
  axis.axis_index = index;
  axis.axis_sign = sign;
  const double x[2] = {0.3, -1.7};
  double g_general[4], g_axis[4];
  guard_values(sq.faces, x, 1, g_general);
  guard_values(axis, x, 1, g_axis);
  for (int i = 0; i < 4; ++i) EXPECT_EQ(g_general[i], g_axis[i]) << "face " << i;
  EXPECT_EQ(first_face_outside(g_axis, 4), 3);  // x2 = -1.7 is outside -x2 only
  const double v[2] = {2.0, -1.0};
  EXPECT_EQ(guard_rate(axis, 3, v, 1), 1.0);  // moving further out of -x2
}

// A stepper that only steps (fixed-step Euler over the whole batch, linear dense output): the
// simulator plans, detects, locates, counts and hands over. Counts its own calls.
struct EulerStepper final : BatchStepper {
  double h = 1e-3;
  int calls = 0;
  int n = 0, S = 0;
  std::vector<double> x0, x1, dx;
  std::string_view name() const override { return "euler"; }
  void begin(const LearnerBatch& b) override {
    n = b.shape().n_ode();
    S = b.stride();
    for (auto* v : {&x0, &x1, &dx}) v->assign(static_cast<std::size_t>(n * S), 0.0);
  }
  void start_segments(LearnerBatch&, const SegmentPlan&, std::span<const int>, StepReport&) override {}
  void step(LearnerBatch& b, const SegmentPlan& plan, std::span<const int> lanes, StepReport& r) override {
    ++calls;
    b.system().flow(S, S, b.x.data(), b.u.data(), nullptr, dx.data());
    for (int l : lanes) {
      const auto L = static_cast<std::size_t>(l);
      const double hh = std::min(h, plan.t_end[L] - b.t[L]);
      for (int row = 0; row < n; ++row) {
        const std::size_t i = b.at(row, l);
        x0[i] = b.x[i];
        b.x[i] = x1[i] = x0[i] + hh * dx[i];
      }
      b.t[L] += hh;
      ++r.steps[L];
      ++r.rhs_evals[L];
      r.end[L] = b.t[L] == plan.t_end[L] ? StepEnd::reached_end : StepEnd::moved;
    }
  }
  void dense_state(int l, double theta, double* x) const override {
    for (int row = 0; row < n; ++row) {
      const std::size_t i = static_cast<std::size_t>(row * S + l);
      x[row] = x0[i] + theta * (x1[i] - x0[i]);
    }
  }
};

struct CountingHandler final : HitHandler {
  Replay replay;
  std::vector<std::size_t> batch_sizes;
  void on_hits(LearnerBatch& b, std::span<const int> lanes) override {
    batch_sizes.push_back(lanes.size());
    replay.on_hits(b, lanes);
  }
};

TEST(Simulator, AStepperThatOnlyStepsGetsCrossingsCountsAndOneCallPerBatchStep) {
  const LearningProblem p = square(std::make_shared<const RelaxingSystem>());
  LearnerBatch b({p, p}, {LearnerParams{}, LearnerParams{}}, {1, 2});
  CountingHandler handler;
  handler.replay.controls = {{{2, 0}}, {{2, 0}}};  // the same segment on both lanes
  handler.replay.begin(b);
  EulerStepper euler;
  Simulator sim;
  sim.run(b, euler, handler);
  // Both lanes cross in the same step: one hand-over with both, after one step call per step.
  ASSERT_EQ(handler.batch_sizes, std::vector<std::size_t>{2});
  EXPECT_EQ(euler.calls, b.steps[0]);
  EXPECT_EQ(b.steps[0], b.steps[1]);
  EXPECT_EQ(b.rhs_evals[0], b.steps[0]);
  EXPECT_EQ(sim.stats().steps, 2 * b.steps[0]);
  EXPECT_EQ(sim.stats().segments, 2);
  EXPECT_EQ(sim.lane_segments(), (std::vector<long>{1, 1}));
  // x1 = 2 - 2 e^-t reaches 0.5 at t = ln(4/3); Euler at h = 1e-3 is first order.
  EXPECT_NEAR(b.t[0], std::log(4.0 / 3.0), 2e-3);
  EXPECT_NEAR(b.x[b.at(0, 0)], 0.5, 1e-12);  // located on the face, not at a step end
  EXPECT_EQ(b.hit[0], handler.replay.hits[0][0].boundary);
}

}  // namespace
}  // namespace hybridlearn
