#include "hybridlearn/drivers/trainer.hpp"

#include <gtest/gtest.h>

#include "hybridlearn/base/error.hpp"
#include "hybridlearn/integrators/analytic.hpp"
#include "hybridlearn/integrators/dopri.hpp"
#include "hybridlearn/systems/serpent.hpp"
#include "test_util.hpp"

namespace hybridlearn {
namespace {

ParallelOptions opts(int threads, int lanes) {
  ParallelOptions o;
  o.threads = threads;
  o.chunk_lanes = lanes;
  return o;
}

LearnerSource brockett_source(int n, LearnerParams p = {}) {
  BrockettSetup setup;
  LearnerSource s;
  s.count = n;
  s.seed = [](int i) { return derive_seed(3, static_cast<std::uint64_t>(i)); };
  s.problem = [setup, seed = s.seed](int i) { return make_brockett_problem(setup, seed(i), testing::brockett()); };
  s.params = [p](int) { return p; };
  return s;
}

LearnerSource serpent_source(int n, int links) {
  auto sys = std::make_shared<const SerpentSystem>(links);
  SerpentSetup setup;
  setup.links = links;
  setup.controllers = 21 * links;
  LearnerParams p;
  p.reward = RewardKind::segment_integral;
  p.max_hits = 3000;
  p.post_convergence_hits = 500;
  p.eval_hits = 300;
  LearnerSource s;
  s.count = n;
  s.seed = [](int i) { return derive_seed(5, static_cast<std::uint64_t>(i)); };
  s.problem = [setup, sys, seed = s.seed](int i) { return make_serpent_problem(setup, seed(i), sys); };
  s.params = [p](int) { return p; };
  return s;
}

void expect_same(const std::vector<LaneResult>& a, const std::vector<LaneResult>& b) {
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].seed, b[i].seed);
    EXPECT_EQ(a[i].failed(), b[i].failed());
    EXPECT_EQ(a[i].periodic_iterations, b[i].periodic_iterations) << i;
    EXPECT_EQ(a[i].learning_hits, b[i].learning_hits) << i;
    EXPECT_EQ(a[i].greedy_rate, b[i].greedy_rate) << i;  // bit-identical
    EXPECT_EQ(a[i].sim_time, b[i].sim_time) << i;
    EXPECT_EQ(a[i].rhs_evals, b[i].rhs_evals) << i;
  }
}

}  // namespace

TEST(TrainParallel, SameResultsForAnyThreadCountAndChunking) {
  const LearnerSource src = brockett_source(37);
  const IntegratorFactory f = [] { return std::make_unique<AnalyticIntegrator>(); };
  ParallelOptions one, two, tiny;
  one.threads = 1, one.chunk_lanes = 64;
  two.threads = 2, two.chunk_lanes = 7;
  tiny.threads = 2, tiny.chunk_lanes = 1;
  const auto r1 = train_parallel(src, f, one), r2 = train_parallel(src, f, two), r3 = train_parallel(src, f, tiny);
  expect_same(r1, r2);
  expect_same(r1, r3);
  for (const auto& r : r1) EXPECT_TRUE(r.periodic);
}

TEST(TrainParallel, SerpentOnBatchedDopriIsDeterministic) {
  const LearnerSource src = serpent_source(9, 3);
  const IntegratorFactory f = [] { return std::make_unique<BatchedDopriIntegrator>(); };
  const auto r1 = train_parallel(src, f, opts(1, 9));
  const auto r2 = train_parallel(src, f, opts(2, 4));
  const auto r3 = train_parallel(src, f, opts(2, 1));
  expect_same(r1, r2);
  expect_same(r1, r3);
  for (const auto& r : r1) EXPECT_FALSE(r.failed()) << r.failure;
}

TEST(TrainParallel, SerpentWithAlphaDecayIsDeterministic) {
  LearnerSource src = serpent_source(7, 3);
  const LearnerParams base = src.params(0);
  LearnerParams p = base;
  p.alpha_decay = 3.0;
  src.params = [p](int) { return p; };
  const IntegratorFactory f = [] { return std::make_unique<BatchedDopriIntegrator>(); };
  const auto r1 = train_parallel(src, f, opts(1, 7));
  const auto r2 = train_parallel(src, f, opts(2, 3));
  expect_same(r1, r2);
  // The option changes the learning (else this test would not see it).
  src.params = [base](int) { return base; };
  const auto r0 = train_parallel(src, f, opts(2, 3));
  bool differs = false;
  for (std::size_t i = 0; i < r0.size(); ++i) differs = differs || r0[i].greedy_rate != r1[i].greedy_rate;
  EXPECT_TRUE(differs);
}

TEST(TrainParallel, ProgressReportsEveryLearner) {
  const LearnerSource src = brockett_source(10);
  int last = 0;
  ParallelOptions o = opts(2, 3);
  o.progress = [&](int done, int total, long) {
    EXPECT_EQ(total, 10);
    EXPECT_GT(done, last);
    last = done;
  };
  train_parallel(src, [] { return std::make_unique<AnalyticIntegrator>(); }, o);
  EXPECT_EQ(last, 10);
}

TEST(TrainParallel, BadLearnerIsNamedByItsGlobalIndex) {
  LearnerSource src = brockett_source(20);
  LearnerParams bad;
  bad.gamma = 1.5;
  src.params = [bad](int i) { return i == 13 ? bad : LearnerParams{}; };
  try {
    train_parallel(src, [] { return std::make_unique<AnalyticIntegrator>(); }, opts(2, 4));
    FAIL();
  } catch (const LearnerError& e) {  // structured: index and key, no text to parse
    EXPECT_EQ(e.culprit(), "learner 14: gamma");
    EXPECT_EQ(e.index(), 13);
    EXPECT_EQ(e.key(), "gamma");
  }
}

// Lanes that learn together (LearnerParams::lanes): the same numbers whatever the threads and
// batch size, one result per learner carrying the work of all its lanes, and the exchanges
// change what is learned (else this would not test them).
TEST(TrainParallel, CooperativeLanesAreDeterministicAndOneResultPerLearner) {
  LearnerSource src = serpent_source(5, 3);
  const LearnerParams alone = src.params(0);
  LearnerParams p = alone;
  p.lanes = 4;
  p.exchange_every = 250;
  p.replace_fraction = 0.5;
  p.evaluate_every = 1000;
  src.params = [p](int) { return p; };
  const IntegratorFactory f = [] { return std::make_unique<BatchedDopriIntegrator>(); };
  const auto r1 = train_parallel(src, f, opts(1, 64)), r2 = train_parallel(src, f, opts(2, 1)),
             r3 = train_parallel(src, f, opts(2, 6));
  expect_same(r1, r2);
  expect_same(r1, r3);
  src.params = [alone](int) { return alone; };
  const auto r0 = train_parallel(src, f, opts(2, 8));
  ASSERT_EQ(r1.size(), 5u);
  bool differs = false;
  for (std::size_t i = 0; i < r1.size(); ++i) {
    EXPECT_EQ(r1[i].seed, r0[i].seed);  // the learner's seed, not a lane's
    EXPECT_FALSE(r1[i].failed()) << r1[i].failure;
    EXPECT_EQ(r1[i].learning_hits, 4 * p.max_hits) << i;  // none converged in 3000 hits: 4 lanes' worth
    differs = differs || r1[i].greedy_rate != r0[i].greedy_rate;
    EXPECT_EQ(r1[i].evaluation_rates.size(), 2u);  // at hits 1000 and 2000 (3000 ends learning)
    EXPECT_EQ(r1[i].evaluation_rates, r2[i].evaluation_rates);
  }
  EXPECT_TRUE(differs);
}

// A learner's evaluations reach its result through train_parallel as train() records them.
TEST(TrainParallel, EvaluationsAreTheBatchsOwn) {
  LearnerParams p;
  p.evaluate_every = 1000;
  const LearnerSource src = brockett_source(3, p);
  const auto r = train_parallel(src, [] { return std::make_unique<AnalyticIntegrator>(); }, opts(2, 2));
  for (int i = 0; i < 3; ++i) {
    LearnerBatch b({src.problem(i)}, {p}, {src.seed(i)});
    AnalyticIntegrator integ;
    train(b, integ);
    ASSERT_FALSE(b.results[0].evaluation_rates.empty());
    EXPECT_EQ(r[static_cast<std::size_t>(i)].evaluation_rates, b.results[0].evaluation_rates) << i;
    EXPECT_EQ(r[static_cast<std::size_t>(i)].hits_to_target, b.results[0].hits_to_target) << i;
  }
}

}  // namespace hybridlearn
