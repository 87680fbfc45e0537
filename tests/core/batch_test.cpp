#include "hybridlearn/core/batch.hpp"

#include <gtest/gtest.h>

#include "hybridlearn/core/error.hpp"
#include "hybridlearn/core/learner.hpp"
#include "hybridlearn/integrators/analytic.hpp"
#include "hybridlearn/integrators/cvode_integrator.hpp"
#include "test_util.hpp"

namespace hybridlearn {

TEST(LearnerBatch, BuffersAreAlignedAndPadded) {
  LearnerBatch b = testing::brockett_batch(5, 4, 32);
  EXPECT_EQ(b.lanes(), 5);
  EXPECT_EQ(b.stride(), 8);
  EXPECT_EQ(reinterpret_cast<std::uintptr_t>(b.x.data()) % kAlignment, 0u);
  EXPECT_EQ(reinterpret_cast<std::uintptr_t>(b.q.data()) % kAlignment, 0u);
  EXPECT_EQ(b.q.size(), static_cast<std::size_t>(5 * 32 * 8));
  EXPECT_EQ(b.active_count(), 5);  // padding lanes are not active
}

TEST(LearnerBatch, BadLearnerIsNamedWithItsIndex) {
  std::vector<LearningProblem> probs{testing::square_problem(), testing::square_problem()};
  probs[1].controllers.inputs(0, 0) = std::nan("");
  try {
    LearnerBatch b(probs, {LearnerParams{}, LearnerParams{}}, {1, 2});
    FAIL();
  } catch (const ValidationError& e) {
    EXPECT_EQ(e.culprit(), "learner 2: controller 1");
  }
  LearnerParams bad;
  bad.alpha = std::nan("");
  try {
    LearnerBatch b({testing::square_problem()}, {bad}, {1});
    FAIL();
  } catch (const ValidationError& e) {
    EXPECT_EQ(e.culprit(), "learner 1: alpha");
  }
}

// A lane's numbers depend only on its seed: not on the batch size or its position in the batch.
template <class Integrator>
void expect_batch_independent() {
  LearnerParams p;
  p.post_convergence_hits = 500;
  LearnerBatch b1 = testing::brockett_batch(1, 4, 32, p), b7 = testing::brockett_batch(7, 4, 32, p),
               b64 = testing::brockett_batch(64, 4, 32, p);
  Integrator i1, i7, i64;
  train(b1, i1);
  train(b7, i7);
  train(b64, i64);
  for (int l = 0; l < 7; ++l) {
    const LaneResult &r7 = b7.results[static_cast<std::size_t>(l)], &r64 = b64.results[static_cast<std::size_t>(l)];
    EXPECT_EQ(r7.seed, r64.seed);
    EXPECT_EQ(r7.iterations, r64.iterations);
    EXPECT_EQ(r7.learning_hits, r64.learning_hits);
    EXPECT_EQ(r7.greedy_rate, r64.greedy_rate);  // bit-identical
    EXPECT_EQ(r7.sim_time, r64.sim_time);
  }
  EXPECT_EQ(b1.results[0].greedy_rate, b64.results[0].greedy_rate);
  EXPECT_EQ(b1.results[0].iterations, b64.results[0].iterations);
}

TEST(LearnerBatch, ResultsIndependentOfBatchSizeAnalytic) { expect_batch_independent<AnalyticIntegrator>(); }
TEST(LearnerBatch, ResultsIndependentOfBatchSizeCvode) { expect_batch_independent<CvodeIntegrator>(); }

}  // namespace hybridlearn
