// Faults in one lane: an integration failure, a non-finite state, no boundary hit within the time
// cap, a zero-duration segment. Each is injected into one lane of a batch, on every integrator it
// applies to; that lane alone ends failed with a reason naming the fault, and every other lane's
// result is exactly what it is in a batch without the fault.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <memory>
#include <string>

#include "hybridlearn/drivers/trainer.hpp"
#include "hybridlearn/integrators/analytic.hpp"
#include "hybridlearn/integrators/cvode_integrator.hpp"
#include "hybridlearn/integrators/dopri.hpp"
#include "test_util.hpp"

namespace hybridlearn {
namespace {

enum Fault { kNone = 0, kNanRate = 1, kBlowUp = 2 };

// Brockett's system with one per-lane parameter that breaks the x_E rate of that lane:
// kNanRate makes it NaN, kBlowUp makes it 1e8 x_E^2 + 1, which leaves any floating-point range in
// finite time (an integrator failure). Fault 0 is Brockett exactly.
class FaultyBrockett final : public HybridSystem {
 public:
  FaultyBrockett() : HybridSystem(2, 1, 2, Eigen::Vector2d(-1, -1), Eigen::Vector2d(1, 1)) {}
  std::string_view name() const override { return "faulty-brockett"; }
  int n_params() const override { return 1; }
  bool internal_rate_is_input() const override { return true; }
  void flow(int lanes, int stride, const double* x, const double* u, const double* p, double* dx) const override {
    inner_.flow(lanes, stride, x, u, nullptr, dx);
    for (int l = 0; l < lanes; ++l) {
      const int fault = static_cast<int>(p[l]);
      if (fault == kNanRate) dx[2 * stride + l] = std::numeric_limits<double>::quiet_NaN();
      if (fault == kBlowUp) dx[2 * stride + l] = 1e8 * x[2 * stride + l] * x[2 * stride + l] + 1.0;
      dx[3 * stride + l] = dx[2 * stride + l];  // R = dx_E/dt
    }
  }

 private:
  BrockettSystem inner_;
};

constexpr int kLanes = 8;
constexpr int kFaultyLane = 5;

LearnerParams short_params() {
  LearnerParams p;
  p.max_hits = 3000;
  p.post_convergence_hits = 300;
  p.eval_hits = 300;
  return p;
}

LearnerSource source(Fault fault, double max_segment_time = 1e6) {
  static const auto sys = std::make_shared<const FaultyBrockett>();
  LearnerSource s;
  s.count = kLanes;
  s.seed = [](int i) { return derive_seed(21, static_cast<std::uint64_t>(i)); };
  s.problem = [fault, seed = s.seed](int i) {
    LearningProblem p = make_brockett_problem(BrockettSetup{}, seed(i), testing::brockett());
    p.system = sys;
    p.params = Eigen::VectorXd::Constant(1, i == kFaultyLane ? fault : kNone);
    return p;
  };
  s.params = [max_segment_time](int i) {
    LearnerParams p = short_params();
    if (i == kFaultyLane) p.max_segment_time = max_segment_time;
    return p;
  };
  return s;
}

// Wraps an integrator and, on lane `lane`'s `nth` hit, reports the crossing at the time the
// segment started (a zero-duration segment, as a broken event locator would).
class ZeroDurationInjector final : public SegmentIntegrator, private HitHandler {
 public:
  ZeroDurationInjector(std::unique_ptr<SegmentIntegrator> inner, int lane, int nth)
      : inner_(std::move(inner)), lane_(lane), nth_(nth) {}
  std::string_view name() const override { return "zero-duration injector"; }
  void run(LearnerBatch& b, HitHandler& h) override {
    outer_ = &h;
    inner_->run(b, *this);
  }

 private:
  void on_hits(LearnerBatch& b, std::span<const int> lanes) override {
    for (int l : lanes)
      if (l == lane_ && ++count_ == nth_) b.t[static_cast<std::size_t>(l)] = b.seg_t0[static_cast<std::size_t>(l)];
    outer_->on_hits(b, lanes);
  }
  std::unique_ptr<SegmentIntegrator> inner_;
  HitHandler* outer_ = nullptr;
  int lane_, nth_, count_ = 0;
};

IntegratorFactory factory(const std::string& name) {
  if (name == "cvode") return [] { return std::make_unique<CvodeIntegrator>(); };
  return [] { return std::make_unique<BatchedDopriIntegrator>(); };
}

ParallelOptions one_batch() {
  ParallelOptions o;
  o.threads = 1;
  o.chunk_lanes = kLanes;  // every lane in one batch: the fault is next to healthy lanes
  return o;
}

void expect_only_faulty_lane_failed(const std::vector<LaneResult>& got, const std::vector<LaneResult>& clean,
                                    const std::string& reason) {
  ASSERT_EQ(got.size(), clean.size());
  for (int i = 0; i < kLanes; ++i) {
    const LaneResult& g = got[static_cast<std::size_t>(i)];
    const LaneResult& c = clean[static_cast<std::size_t>(i)];
    if (i == kFaultyLane) {
      EXPECT_TRUE(g.failed());
      EXPECT_NE(g.failure.find(reason), std::string::npos) << "failure: '" << g.failure << "'";
      continue;
    }
    EXPECT_FALSE(g.failed()) << "lane " << i << ": " << g.failure;
    EXPECT_EQ(g.greedy_rate, c.greedy_rate) << "lane " << i;
    EXPECT_EQ(g.periodic_iterations, c.periodic_iterations) << "lane " << i;
    EXPECT_EQ(g.learning_hits, c.learning_hits) << "lane " << i;
    EXPECT_EQ(g.rhs_evals, c.rhs_evals) << "lane " << i;
  }
}

class LaneFaults : public ::testing::TestWithParam<std::string> {};

TEST_P(LaneFaults, NonFiniteRate) {
  const auto clean = train_parallel(source(kNone), factory(GetParam()), one_batch());
  for (const auto& r : clean) ASSERT_FALSE(r.failed()) << r.failure;
  const auto got = train_parallel(source(kNanRate), factory(GetParam()), one_batch());
  // dopri sees a NaN error norm; CVODE fails its error test repeatedly.
  expect_only_faulty_lane_failed(got, clean, GetParam() == "dopri" ? "non-finite state" : "CV_");
}

TEST_P(LaneFaults, IntegratorFailureOnBlowUp) {
  const auto clean = train_parallel(source(kNone), factory(GetParam()), one_batch());
  const auto got = train_parallel(source(kBlowUp), factory(GetParam()), one_batch());
  expect_only_faulty_lane_failed(got, clean, GetParam() == "dopri" ? "dopri" : "CV_");
}

TEST_P(LaneFaults, NoBoundaryWithinTheTimeCap) {
  const auto clean = train_parallel(source(kNone), factory(GetParam()), one_batch());
  const auto got = train_parallel(source(kNone, 1e-6), factory(GetParam()), one_batch());
  expect_only_faulty_lane_failed(got, clean, "no boundary crossing within max_segment_time");
}

TEST_P(LaneFaults, ZeroDurationSegment) {
  const auto clean = train_parallel(source(kNone), factory(GetParam()), one_batch());
  const IntegratorFactory inner = factory(GetParam());
  const auto got = train_parallel(source(kNone), [inner] {
    return std::make_unique<ZeroDurationInjector>(inner(), kFaultyLane, 17);
  }, one_batch());
  expect_only_faulty_lane_failed(got, clean, "zero-duration segment");
}

INSTANTIATE_TEST_SUITE_P(Integrators, LaneFaults, ::testing::Values("dopri", "cvode"));

TEST(LaneFaults, AnalyticTimeCapAndZeroDuration) {
  // The analytic integrator needs Brockett's closed form, so the rate faults do not apply to it.
  LearnerSource s;
  s.count = kLanes;
  s.seed = [](int i) { return derive_seed(21, static_cast<std::uint64_t>(i)); };
  s.problem = [seed = s.seed](int i) { return make_brockett_problem(BrockettSetup{}, seed(i), testing::brockett()); };
  s.params = [](int) { return short_params(); };
  const IntegratorFactory analytic = [] { return std::make_unique<AnalyticIntegrator>(); };
  const auto clean = train_parallel(s, analytic, one_batch());
  LearnerSource capped = s;
  capped.params = [](int i) {
    LearnerParams p = short_params();
    if (i == kFaultyLane) p.max_segment_time = 1e-6;
    return p;
  };
  expect_only_faulty_lane_failed(train_parallel(capped, analytic, one_batch()), clean,
                                 "no boundary crossing within max_segment_time");
  expect_only_faulty_lane_failed(
      train_parallel(s, [analytic] { return std::make_unique<ZeroDurationInjector>(analytic(), kFaultyLane, 3); },
                     one_batch()),
      clean, "zero-duration segment");
}

}  // namespace
}  // namespace hybridlearn
