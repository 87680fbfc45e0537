// Runtime SIMD dispatch (base/simd_target.hpp): every target this CPU runs is forced in turn.
// The FMA targets (avx2, avx512) must give bit-identical numbers, in each dispatched kernel and
// in whole learners; the baseline stays within rounding of them; bad target names are errors.
#include "hybridlearn/base/simd_target.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <vector>

#include "hybridlearn/core/flights.hpp"
#include "hybridlearn/base/rng.hpp"
#include "hybridlearn/drivers/trainer.hpp"
#include "hybridlearn/integrators/dopri.hpp"
#include "hybridlearn/kernels/serpent.hpp"
#include "hybridlearn/systems/serpent.hpp"

namespace hybridlearn {
namespace {

// Restores the target the process started with.
struct TargetGuard {
  SimdTarget saved = active_simd_target();
  ~TargetGuard() { set_simd_target(saved); }
};

std::vector<SimdTarget> fma_targets() {
  std::vector<SimdTarget> out;
  for (SimdTarget t : supported_simd_targets())
    if (t != SimdTarget::baseline) out.push_back(t);
  return out;
}

std::vector<double> serpent_rhs(SimdTarget t, int links, int lanes) {
  set_simd_target(t);
  const int S = lanes + 3;  // a stride that is not a multiple of the block
  Rng r(7, RngStream::instance);
  std::vector<double> x((links + 5) * S), u(links * S), p(3 * links * S), dx((links + 5) * S, 0.0);
  for (auto& v : x) v = r.uniform(-3, 3);
  for (auto& v : u) v = r.uniform(-1, 1);
  for (auto& v : p) v = r.uniform(0.5, 1.5);
  kernels::serpent_flow(links, kernels::SerpentDrag::componentwise, lanes, S, x.data(), u.data(), p.data(), dx.data());
  return dx;
}

TEST(SimdTarget, BaselineIsAlwaysSupportedAndBestIsLast) {
  const auto all = supported_simd_targets();
  ASSERT_FALSE(all.empty());
  EXPECT_EQ(all.front(), SimdTarget::baseline);
  EXPECT_EQ(parse_simd_target("avx512"), SimdTarget::avx512);
  EXPECT_THROW(parse_simd_target("sse9"), std::invalid_argument);
}

TEST(SimdTarget, UnsupportedTargetIsAnErrorNotAFallback) {
  TargetGuard g;
  const auto all = supported_simd_targets();
  for (SimdTarget t : {SimdTarget::avx2, SimdTarget::avx512})
    if (std::find(all.begin(), all.end(), t) == all.end()) {
      EXPECT_THROW(set_simd_target(t), std::invalid_argument);
    }
  EXPECT_NO_THROW(set_simd_target(SimdTarget::baseline));
  EXPECT_EQ(active_simd_target(), SimdTarget::baseline);
}

// Every lane of every FMA target equals the first FMA target's bit for bit; the baseline agrees
// to rounding (it rounds products and sums separately).
TEST(SimdTarget, SerpentKernelIdenticalAcrossFmaTargets) {
  TargetGuard g;
  const auto fma = fma_targets();
  if (fma.empty()) GTEST_SKIP() << "this CPU runs no FMA target";
  for (int links : {5, 15, 60}) {
    const auto ref = serpent_rhs(fma.front(), links, 21);
    for (SimdTarget t : fma) {
      const auto got = serpent_rhs(t, links, 21);
      for (std::size_t i = 0; i < ref.size(); ++i)
        ASSERT_EQ(std::bit_cast<std::uint64_t>(got[i]), std::bit_cast<std::uint64_t>(ref[i])) << to_string(t) << " i=" << i;
    }
    const auto base = serpent_rhs(SimdTarget::baseline, links, 21);
    for (std::size_t i = 0; i < ref.size(); ++i) EXPECT_NEAR(base[i], ref[i], 1e-12 * (1.0 + std::abs(ref[i])));
  }
}

// Accepted estimates are within kFlightEstimateTolerance of the exact flights room / |u| (the
// division first_crossing does), on every target, bit-identical across targets; estimates that
// cannot be bounded (a room closer than a float holds, all components zero) fall outside the
// accepted range.
TEST(SimdTarget, FlightEstimatesBoundTheExactFlights) {
  TargetGuard g;
  const int axes = 7, k = 45;
  Rng r(11, RngStream::instance);
  std::vector<double> up(axes), down(axes), u(static_cast<std::size_t>(axes) * k);
  std::vector<float> recip(u.size()), up_f(axes), down_f(axes);
  for (int j = 0; j < axes; ++j) {
    up[j] = r.uniform(0.0, 3.0);
    down[j] = j == 2 ? -1e-9 : j == 4 ? 1e-35 : r.uniform(0.0, 3.0);  // behind a face; closer than a float holds
    up_f[j] = flight_room(up[j]);
    down_f[j] = flight_room(down[j]);
  }
  for (std::size_t i = 0; i < u.size(); ++i) {
    const double v = r.uniform(-1, 1);
    u[i] = i % 13 == 0 ? 0.0 : i % 17 == 0 ? v * 1e-20 : v;  // zeros and tiny components
    recip[i] = u[i] == 0.0 ? std::numeric_limits<float>::quiet_NaN() : static_cast<float>(1.0 / u[i]);
  }
  std::vector<float> first;
  int accepted = 0, refused = 0;
  for (SimdTarget t : supported_simd_targets()) {
    set_simd_target(t);
    std::vector<float> est(k);
    axis_flight_estimates(axes, k, recip.data(), up_f.data(), down_f.data(), est.data());
    for (int a = 0; a < k; ++a) {
      double exact = std::numeric_limits<double>::infinity();
      for (int j = 0; j < axes; ++j) {
        const double v = u[static_cast<std::size_t>(j) * k + a];
        if (v > 0.0) exact = std::min(exact, std::max(0.0, up[j] / v));
        if (v < 0.0) exact = std::min(exact, std::max(0.0, down[j] / -v));
      }
      if (est[a] >= kFlightEstimateMin && est[a] <= kFlightEstimateMax) {
        ++accepted;
        EXPECT_LE(std::abs(est[a] - exact), 2e-7 * exact) << a;
      } else {
        ++refused;  // the caller computes these exactly
      }
    }
    if (first.empty()) first = est;
    for (int a = 0; a < k; ++a) EXPECT_EQ(std::bit_cast<std::uint32_t>(est[a]), std::bit_cast<std::uint32_t>(first[a]));
  }
  EXPECT_GT(accepted, 0);
  EXPECT_GT(refused, 0);
  EXPECT_EQ(flight_room(-1.0), 0.0f);
  EXPECT_EQ(flight_room(1e-31), 0.0f);
  EXPECT_TRUE(std::isinf(flight_room(1e31)));
}

// Whole serpent learners (corner rule at 0.1 included) give identical results on every FMA target.
TEST(SimdTarget, SerpentLearnersIdenticalAcrossFmaTargets) {
  TargetGuard g;
  const auto fma = fma_targets();
  if (fma.size() < 2) GTEST_SKIP() << "this CPU runs fewer than two FMA targets";
  auto sys = std::make_shared<const SerpentSystem>(5);
  SerpentSetup setup;
  setup.links = 5;
  setup.controllers = 105;
  const LearnerParams p = [] {
    LearnerParams q = serpent_learner_params({});
    q.max_hits = 2000;
    q.post_convergence_hits = 0;
    q.eval_hits = 50;
    return q;
  }();
  LearnerSource s;
  s.count = 6;
  s.seed = [](int i) { return derive_seed(9, static_cast<std::uint64_t>(i)); };
  s.problem = [setup, sys, seed = s.seed](int i) { return make_serpent_problem(setup, seed(i), sys); };
  s.params = [p](int) { return p; };
  auto run = [&](SimdTarget t) {
    set_simd_target(t);
    ParallelOptions o;
    o.threads = 1;
    return train_parallel(s, [] { return std::make_unique<BatchedDopriIntegrator>(); }, o);
  };
  const auto a = run(fma.front()), b = run(fma.back());
  ASSERT_EQ(a.size(), b.size());
  long fallbacks = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].learning_hits, b[i].learning_hits) << i;
    EXPECT_EQ(std::bit_cast<std::uint64_t>(a[i].greedy_rate), std::bit_cast<std::uint64_t>(b[i].greedy_rate)) << i;
    EXPECT_EQ(std::bit_cast<std::uint64_t>(a[i].sim_time), std::bit_cast<std::uint64_t>(b[i].sim_time)) << i;
    EXPECT_EQ(a[i].rhs_evals, b[i].rhs_evals) << i;
    EXPECT_EQ(a[i].corner_fallbacks, b[i].corner_fallbacks) << i;
    fallbacks += a[i].corner_fallbacks;
  }
  EXPECT_GT(fallbacks, 0) << "the corner fallback (estimated flights) was not exercised";
}

}  // namespace
}  // namespace hybridlearn
