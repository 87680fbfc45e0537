// CVODE (root finding on the guards) against the analytic flow (exact crossing times): the same
// learner must see the same boundary sequence, choose the same controllers and gather the same
// x_E, to within 1e-8 relative at rtol 1e-10.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "hybridlearn/core/learner.hpp"
#include "hybridlearn/integrators/analytic.hpp"
#include "hybridlearn/integrators/cvode_integrator.hpp"
#include "test_util.hpp"

namespace hybridlearn {
namespace {

struct Recorder final : TraceSink {
  struct Row {
    int beta, xi;
    double t, xe;
  };
  std::vector<Row> rows;
  bool wants(int lane) const override { return lane == 0; }
  void row(const TraceRow& r) override { rows.push_back({r.beta, r.xi, r.t, r.x[2]}); }
};

}  // namespace

class IntegratorAgreement : public ::testing::TestWithParam<int> {};

TEST_P(IntegratorAgreement, SameBoundarySequenceAndExternalState) {
  const int eta = GetParam();
  LearnerParams p;
  p.post_convergence_hits = 300;
  p.max_hits = 3000;
  p.eval_hits = 300;
  LearnerBatch a = testing::brockett_batch(1, eta, 8 * eta, p, 99), c = testing::brockett_batch(1, eta, 8 * eta, p, 99);
  Recorder ra, rc;
  AnalyticIntegrator ia;
  CvodeOptions o;
  o.rtol = 1e-10;
  o.atol = 1e-12;
  CvodeIntegrator ic(o);
  train(a, ia, &ra);
  train(c, ic, &rc);
  ASSERT_FALSE(c.results[0].failed()) << c.results[0].failure;
  ASSERT_EQ(ra.rows.size(), rc.rows.size());
  ASSERT_GT(ra.rows.size(), 500u);
  for (std::size_t i = 0; i < ra.rows.size(); ++i) {
    ASSERT_EQ(ra.rows[i].beta, rc.rows[i].beta) << "hit " << i;
    ASSERT_EQ(ra.rows[i].xi, rc.rows[i].xi) << "hit " << i;
    const double scale = std::max(1.0, std::abs(ra.rows[i].xe));
    ASSERT_NEAR(ra.rows[i].xe, rc.rows[i].xe, 1e-8 * scale) << "hit " << i;
    ASSERT_NEAR(ra.rows[i].t, rc.rows[i].t, 1e-8 * std::max(1.0, ra.rows[i].t)) << "hit " << i;
  }
  EXPECT_NEAR(a.results[0].greedy_rate, c.results[0].greedy_rate, 1e-8);
  EXPECT_GT(c.results[0].integrator_steps, c.results[0].learning_hits);  // CVODE really stepped
}

INSTANTIATE_TEST_SUITE_P(Brockett, IntegratorAgreement, ::testing::Values(4, 8));

}  // namespace hybridlearn
