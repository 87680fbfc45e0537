// Deterministic cost counters, pinned (issue 23): integrator steps, right-hand sides and corner
// fallbacks per update of fixed-seed runs of the defaults users run. They are exact functions of
// the code and the seed (any thread count or batch), so an algorithmic regression - a kernel that
// takes more steps, a corner rule that falls back more often - fails here and not only in a
// benchmark. A change that moves them on purpose updates kPins and says why (docs/performance.md,
// "Cost counters").
#include <gtest/gtest.h>

#include <cstdio>
#include <string>
#include <vector>

#include "hybridlearn/base/simd_target.hpp"
#include "hybridlearn/sweep/config.hpp"
#include "hybridlearn/sweep/runner.hpp"

namespace hybridlearn {
namespace {

struct Costs {
  double steps = 0, rhs = 0, fallbacks = 0;  // per update (learning hits and greedy hits)
};

// Runs `trials` learners of one train-like point and divides the summed counters by the updates.
Costs measure(Settings s, int trials) {
  const SweepConfig c = single_point_sweep(std::move(s), 1, trials, SeedScheme::per_trial, 8);
  const LearnerParams& p = c.points.front().params;
  std::vector<int> all;
  for (int i = 0; i < trials; ++i) all.push_back(i);
  double updates = 0, steps = 0, rhs = 0, fallbacks = 0;
  run_learners(c, all, RunOptions{}, [&](int, const std::string&, const LaneResult& r) {
    ASSERT_FALSE(r.failed()) << r.failure;
    updates += static_cast<double>(r.learning_hits + p.eval_burn_in_hits + p.eval_hits);
    steps += static_cast<double>(r.integrator_steps);
    rhs += static_cast<double>(r.rhs_evals);
    fallbacks += static_cast<double>(r.corner_fallbacks);
  });
  return {steps / updates, rhs / updates, fallbacks / updates};
}

Settings serpent_defaults() {  // train --system serpent --trials 8 --max-hits 4000 --post-hits 0 --eval-hits 200
  Settings s;
  s["system.name"] = Setting{std::string("serpent"), 0};
  s["learner.max_hits"] = Setting{std::int64_t{4000}, 0};
  s["learner.post_convergence_hits"] = Setting{std::int64_t{0}, 0};
  s["learner.eval_hits"] = Setting{std::int64_t{200}, 0};
  return s;
}

Settings brockett_defaults() {  // train --trials 8: the analytic flow, one step per segment
  Settings s;
  s["system.name"] = Setting{std::string("brockett"), 0};
  return s;
}

Settings brockett_dopri() {  // train --trials 8 --integrator dopri
  Settings s = brockett_defaults();
  s["integrator.name"] = Setting{std::string("dopri"), 0};
  return s;
}

// The pins. The serpent's right-hand side fuses multiply-adds on the FMA targets (avx2, avx512:
// bit-identical to each other) and not on baseline, whose rounding makes other rows, so it has a
// pin per arithmetic; Brockett's kernels have no fused operation.
struct Pin {
  const char* name;
  Settings (*settings)();
  bool fma;  // the pin of the FMA targets (else of baseline)
  Costs want;
};
const Pin kPins[] = {
    {"serpent, baseline", serpent_defaults, false, {14.42406, 87.54438, 0.9842898}},
    {"serpent, fma", serpent_defaults, true, {14.34571, 87.07426, 0.9837216}},
    {"brockett, baseline", brockett_defaults, false, {1.0, 0.0, 0.0}},
    {"brockett, fma", brockett_defaults, true, {1.0, 0.0, 0.0}},
    {"brockett dopri, baseline", brockett_dopri, false, {1.000236, 7.001416, 0.0}},
    {"brockett dopri, fma", brockett_dopri, true, {1.000236, 7.001416, 0.0}},
};

// Relative tolerance: the counters are exact, so only a change of code moves them; 1e-5 covers
// the pins' 7 printed digits.
constexpr double kTolerance = 1e-5;

void expect_near_pin(double got, double want, const char* what, const char* name) {
  EXPECT_NEAR(got, want, kTolerance * want + 1e-12) << name << ": " << what << " per update moved (update kPins if meant)";
}

}  // namespace

TEST(CostCounters, PerUpdateCountsOfTheDefaultsArePinned) {
  const SimdTarget before = active_simd_target();
  int checked = 0;
  // Baseline, and the best FMA target this CPU has (avx2 and avx512 are bit-identical:
  // tests/base/simd_target_test.cpp), so the serpent runs twice, not three times.
  std::vector<SimdTarget> targets{SimdTarget::baseline};
  if (supported_simd_targets().back() != SimdTarget::baseline) targets.push_back(supported_simd_targets().back());
  for (SimdTarget t : targets) {
    set_simd_target(t);
    const bool fma = t != SimdTarget::baseline;
    for (const Pin& pin : kPins) {
      if (pin.fma != fma) continue;
      const Costs got = measure(pin.settings(), 8);
      std::printf("%s on %s: %.7g steps, %.7g rhs, %.7g corner fallbacks per update\n", pin.name,
                  std::string(to_string(t)).c_str(), got.steps, got.rhs, got.fallbacks);
      expect_near_pin(got.steps, pin.want.steps, "integrator steps", pin.name);
      expect_near_pin(got.rhs, pin.want.rhs, "right-hand sides", pin.name);
      expect_near_pin(got.fallbacks, pin.want.fallbacks, "corner fallbacks", pin.name);
      ++checked;
    }
  }
  set_simd_target(before);
  EXPECT_GE(checked, 2);  // baseline runs everywhere
}

// The counters are the run's, not the schedule's: the same for any thread count and batch.
TEST(CostCounters, AreTheSameForAnyThreadCountAndBatch) {
  Settings s = serpent_defaults();
  s["learner.max_hits"] = Setting{std::int64_t{1000}, 0};
  auto totals = [&](int threads, int batch) {
    const SweepConfig c = single_point_sweep(s, 1, 10, SeedScheme::per_trial, batch);
    std::vector<int> all;
    for (int i = 0; i < 10; ++i) all.push_back(i);
    RunOptions ro;
    ro.threads = threads;
    std::vector<long> out(30, 0);
    run_learners(c, all, ro, [&](int i, const std::string&, const LaneResult& r) {
      out[static_cast<std::size_t>(3 * i)] = r.integrator_steps;
      out[static_cast<std::size_t>(3 * i + 1)] = r.rhs_evals;
      out[static_cast<std::size_t>(3 * i + 2)] = r.corner_fallbacks;
    });
    return out;
  };
  const std::vector<long> one = totals(1, 8);
  EXPECT_EQ(one, totals(2, 8));
  EXPECT_EQ(one, totals(1, 3));
}

}  // namespace hybridlearn
