#include "hybridlearn/integrators/cvode_session.hpp"

#include <cvode/cvode.h>  // CV_* flag constants for the error assertions
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>
#include <utility>

namespace hybridlearn {
namespace {

constexpr double kPi = std::numbers::pi;

CvodeOptions tight_options() {
  CvodeOptions opt;
  opt.rtol = 1e-10;
  opt.atol = 1e-12;
  return opt;
}

// ---- callbacks ---------------------------------------------------------------------------------

// y' = -k y, with k read from user data (defaults to 1 when user is null).
int decay_rhs(double, const double* y, double* ydot, void* user) {
  const double k = user ? *static_cast<const double*>(user) : 1.0;
  ydot[0] = -k * y[0];
  return 0;
}

int unit_slope_rhs(double, const double*, double* ydot, void*) {
  ydot[0] = 1.0;
  return 0;
}

int rising_root(double, const double* y, double* g, void*) {  // increases as y grows
  g[0] = y[0] - 0.5;
  return 0;
}

int falling_root(double, const double* y, double* g, void*) {  // decreases as y grows
  g[0] = 0.5 - y[0];
  return 0;
}

// x'' = -x as (x, v).
int oscillator_rhs(double, const double* y, double* ydot, void*) {
  ydot[0] = y[1];
  ydot[1] = -y[0];
  return 0;
}

// Bouncing ball: h' = v, v' = -g; event at h = 0 while falling.
constexpr double kGravity = 9.81;
int ball_rhs(double, const double* y, double* ydot, void*) {
  ydot[0] = y[1];
  ydot[1] = -kGravity;
  return 0;
}
int ball_root(double, const double* y, double* g, void*) {
  g[0] = y[0];
  return 0;
}

// Fails fatally once t passes *fail_after (never when user is null).
int failing_rhs(double t, const double* y, double* ydot, void* user) {
  const double* fail_after = static_cast<const double*>(user);
  if (fail_after && t > *fail_after) return -1;
  ydot[0] = -y[0];
  return 0;
}

int always_failing_rhs(double, const double*, double*, void*) { return -1; }
int always_recoverable_rhs(double, const double*, double*, void*) { return 1; }

int failing_root(double t, const double*, double* g, void*) {
  if (t > 0.25) return -1;
  g[0] = 1.0;
  return 0;
}

int throwing_rhs(double t, const double* y, double* ydot, void*) {
  if (t > 0.1) throw std::domain_error("rhs outside its domain");
  ydot[0] = -y[0];
  return 0;
}

// ---- accuracy ----------------------------------------------------------------------------------

TEST(CvodeSession, ExponentialDecayMatchesClosedForm) {
  CvodeSession s(1, 0, decay_rhs, nullptr, nullptr, tight_options());
  EXPECT_EQ(s.size(), 1);
  EXPECT_EQ(s.num_roots(), 0);
  EXPECT_TRUE(s.root_info().empty());

  const double y0[1] = {1.0};
  s.reinit(0.0, y0);
  double y[1] = {0.0};
  const CvodeAdvance r = s.advance(1.0, y);

  EXPECT_EQ(r.reason, CvodeStop::reached_tout);
  EXPECT_DOUBLE_EQ(r.t, 1.0);
  const double exact = std::exp(-1.0);
  EXPECT_LT(std::abs(y[0] - exact) / exact, 1e-8);

  const CvodeStats st = s.stats();
  EXPECT_GT(st.steps, 0);
  EXPECT_GE(st.rhs_evals, st.steps);
  EXPECT_EQ(st.root_evals, 0);
}

TEST(CvodeSession, AndersonAccelerationGivesSameAnswer) {
  CvodeOptions opt = tight_options();
  opt.anderson_depth = 3;
  CvodeSession s(1, 0, decay_rhs, nullptr, nullptr, opt);
  const double y0[1] = {2.0};
  s.reinit(0.0, y0);
  double y[1];
  s.advance(3.0, y);
  const double exact = 2.0 * std::exp(-3.0);
  EXPECT_LT(std::abs(y[0] - exact) / exact, 1e-8);
}

TEST(CvodeSession, HarmonicOscillatorReturnsAfterOnePeriod) {
  CvodeSession s(2, 0, oscillator_rhs, nullptr, nullptr, tight_options());
  const double y0[2] = {1.0, 0.0};
  s.reinit(0.0, y0);
  double y[2];
  const CvodeAdvance r = s.advance(2.0 * kPi, y);
  EXPECT_EQ(r.reason, CvodeStop::reached_tout);
  EXPECT_NEAR(y[0], 1.0, 1e-7);
  EXPECT_NEAR(y[1], 0.0, 1e-7);
}

TEST(CvodeSession, MaxStepBoundsTheStepSize) {
  CvodeOptions opt;
  opt.max_step = 0.01;
  CvodeSession s(1, 0, decay_rhs, nullptr, nullptr, opt);
  const double y0[1] = {1.0};
  s.reinit(0.0, y0);
  double y[1];
  s.advance(1.0, y);
  EXPECT_GE(s.stats().steps, 100);  // 1.0 / 0.01; unbounded Adams needs far fewer
}

// ---- roots -------------------------------------------------------------------------------------

TEST(CvodeSession, StopsAtUpwardRoot) {
  CvodeSession s(1, 1, unit_slope_rhs, rising_root, nullptr, tight_options());
  const int dirs[1] = {+1};
  s.set_root_directions(dirs);
  const double y0[1] = {0.0};
  s.reinit(0.0, y0);

  double y[1];
  const CvodeAdvance r = s.advance(2.0, y);
  ASSERT_EQ(r.reason, CvodeStop::root);
  EXPECT_NEAR(r.t, 0.5, 1e-9);
  EXPECT_NEAR(y[0], 0.5, 1e-9);
  ASSERT_EQ(s.root_info().size(), 1u);
  EXPECT_EQ(s.root_info()[0], 1);
  EXPECT_GT(s.stats().root_evals, 0);

  // Continuing does not re-report the same root and clears the flags at tout.
  const CvodeAdvance r2 = s.advance(2.0, y);
  EXPECT_EQ(r2.reason, CvodeStop::reached_tout);
  EXPECT_DOUBLE_EQ(r2.t, 2.0);
  EXPECT_NEAR(y[0], 2.0, 1e-9);
  EXPECT_EQ(s.root_info()[0], 0);
}

TEST(CvodeSession, RootDirectionFiltersDecreasingCrossing) {
  CvodeSession s(1, 1, unit_slope_rhs, falling_root, nullptr, tight_options());
  const int up[1] = {+1};
  s.set_root_directions(up);
  const double y0[1] = {0.0};
  s.reinit(0.0, y0);
  double y[1];
  const CvodeAdvance r = s.advance(2.0, y);
  EXPECT_EQ(r.reason, CvodeStop::reached_tout);
  EXPECT_DOUBLE_EQ(r.t, 2.0);
  EXPECT_NEAR(y[0], 2.0, 1e-9);
  EXPECT_EQ(s.root_info()[0], 0);

  // Control: the same crossing is found, as decreasing, once the filter accepts it.
  const int down[1] = {-1};
  s.set_root_directions(down);
  s.reinit(0.0, y0);
  const CvodeAdvance r2 = s.advance(2.0, y);
  ASSERT_EQ(r2.reason, CvodeStop::root);
  EXPECT_NEAR(r2.t, 0.5, 1e-9);
  EXPECT_EQ(s.root_info()[0], -1);
}

TEST(CvodeSession, BouncingBallSegmentsMatchClosedForm) {
  // Hybrid use: stop at each impact, reset velocity, restart exactly on the event surface.
  CvodeSession s(2, 1, ball_rhs, ball_root, nullptr, tight_options());
  const int down[1] = {-1};
  s.set_root_directions(down);

  const double restitution = 0.8;
  const double h0 = 1.0;
  double y[2] = {h0, 0.0};
  s.reinit(0.0, y);

  double t_expected = std::sqrt(2.0 * h0 / kGravity);
  double v_impact = std::sqrt(2.0 * kGravity * h0);
  for (int bounce = 0; bounce < 5; ++bounce) {
    const CvodeAdvance r = s.advance(100.0, y);
    ASSERT_EQ(r.reason, CvodeStop::root) << "bounce " << bounce;
    EXPECT_NEAR(r.t, t_expected, 1e-8) << "bounce " << bounce;
    EXPECT_NEAR(y[1], -v_impact, 1e-7) << "bounce " << bounce;
    EXPECT_EQ(s.root_info()[0], -1);

    const double restart[2] = {0.0, -restitution * y[1]};
    s.reinit(r.t, restart);
    v_impact *= restitution;
    t_expected += 2.0 * v_impact / kGravity;
  }
}

// ---- reuse across segments ---------------------------------------------------------------------

TEST(CvodeSession, ReinitReuseAcrossManySegments) {
  double k = 1.0;
  CvodeSession s(1, 0, decay_rhs, nullptr, &k, tight_options());
  long previous_steps = s.stats().steps;
  EXPECT_EQ(previous_steps, 0);

  for (int i = 0; i < 100; ++i) {
    k = 0.5 + 0.02 * i;  // same pointer, new value
    const double t0 = 0.01 * i;
    const double y0[1] = {1.0 + 0.1 * i};
    s.reinit(t0, y0);
    double y[1];
    const CvodeAdvance r = s.advance(t0 + 0.5, y);
    ASSERT_EQ(r.reason, CvodeStop::reached_tout);
    const double exact = y0[0] * std::exp(-k * 0.5);
    ASSERT_LT(std::abs(y[0] - exact) / exact, 1e-8) << "segment " << i;

    const long steps = s.stats().steps;  // cumulative even though CVodeReInit zeroes CVODE's own counter
    ASSERT_GT(steps, previous_steps) << "segment " << i;
    previous_steps = steps;
  }

  // set_user_data swaps the forwarded pointer.
  double k2 = 3.0;
  s.set_user_data(&k2);
  const double y0[1] = {1.0};
  s.reinit(0.0, y0);
  double y[1];
  s.advance(1.0, y);
  EXPECT_LT(std::abs(y[0] - std::exp(-3.0)) / std::exp(-3.0), 1e-8);
}

TEST(CvodeSession, SetTolerancesChangesAccuracy) {
  CvodeOptions loose;
  loose.rtol = 1e-3;
  loose.atol = 1e-6;
  CvodeSession s(2, 0, oscillator_rhs, nullptr, nullptr, loose);
  const double y0[2] = {1.0, 0.0};
  double y[2];
  s.reinit(0.0, y0);
  s.advance(10.0 * kPi, y);
  const double loose_err = std::abs(y[0] - 1.0);
  const long loose_steps = s.stats().steps;

  s.set_tolerances(1e-11, 1e-13);
  s.reinit(0.0, y0);
  s.advance(10.0 * kPi, y);
  const double tight_err = std::abs(y[0] - 1.0);
  EXPECT_LT(tight_err, 1e-7);
  EXPECT_LT(tight_err, loose_err);
  EXPECT_GT(s.stats().steps - loose_steps, loose_steps);
}

// ---- errors ------------------------------------------------------------------------------------

TEST(CvodeSession, FailingRhsThrowsCvodeError) {
  double fail_after = 0.25;
  CvodeSession s(1, 0, failing_rhs, nullptr, &fail_after, CvodeOptions{});
  const double y0[1] = {1.0};
  s.reinit(0.0, y0);
  double y[1];
  try {
    s.advance(1.0, y);
    FAIL() << "expected CvodeError";
  } catch (const CvodeError& e) {
    const std::string what = e.what();
    EXPECT_EQ(e.function(), "CVode");
    EXPECT_EQ(e.flag(), CV_RHSFUNC_FAIL);
    EXPECT_NE(what.find("CVode"), std::string::npos) << what;
    EXPECT_NE(what.find("CV_RHSFUNC_FAIL"), std::string::npos) << what;
    EXPECT_NE(what.find("right-hand side returned -1"), std::string::npos) << what;
  }
  // Gives up promptly instead of creeping towards t = 0.25 until max_steps (100000).
  EXPECT_LT(s.stats().steps, 1000);

  // The session stays usable: reinit and run a segment the RHS accepts.
  fail_after = 10.0;
  s.reinit(0.0, y0);
  s.advance(1.0, y);
  EXPECT_NEAR(y[0], std::exp(-1.0), 1e-6);
}

TEST(CvodeSession, RhsFailingOnFirstCall) {
  {
    CvodeSession s(1, 0, always_failing_rhs, nullptr, nullptr, CvodeOptions{});
    const double y0[1] = {1.0};
    s.reinit(0.0, y0);
    double y[1];
    try {
      s.advance(1.0, y);
      FAIL() << "expected CvodeError";
    } catch (const CvodeError& e) {
      EXPECT_EQ(e.flag(), CV_RHSFUNC_FAIL);
      EXPECT_NE(std::string(e.what()).find("CV_RHSFUNC_FAIL"), std::string::npos) << e.what();
    }
  }
  {
    // A recoverable (> 0) failure on the very first evaluation cannot be recovered from.
    CvodeSession s(1, 0, always_recoverable_rhs, nullptr, nullptr, CvodeOptions{});
    const double y0[1] = {1.0};
    s.reinit(0.0, y0);
    double y[1];
    try {
      s.advance(1.0, y);
      FAIL() << "expected CvodeError";
    } catch (const CvodeError& e) {
      EXPECT_EQ(e.flag(), CV_FIRST_RHSFUNC_ERR);
      EXPECT_NE(std::string(e.what()).find("CV_FIRST_RHSFUNC_ERR"), std::string::npos) << e.what();
    }
  }
}

TEST(CvodeSession, FailingRootFunctionThrows) {
  CvodeSession s(1, 1, unit_slope_rhs, failing_root, nullptr, CvodeOptions{});
  const double y0[1] = {0.0};
  s.reinit(0.0, y0);
  double y[1];
  try {
    s.advance(1.0, y);
    FAIL() << "expected CvodeError";
  } catch (const CvodeError& e) {
    EXPECT_EQ(e.flag(), CV_RTFUNC_FAIL);
    EXPECT_NE(std::string(e.what()).find("CV_RTFUNC_FAIL"), std::string::npos) << e.what();
  }
}

TEST(CvodeSession, TooFewMaxStepsThrowsTooMuchWork) {
  CvodeOptions opt = tight_options();
  opt.max_steps = 5;
  CvodeSession s(2, 0, oscillator_rhs, nullptr, nullptr, opt);
  const double y0[2] = {1.0, 0.0};
  s.reinit(0.0, y0);
  double y[2];

  testing::internal::CaptureStderr();
  try {
    s.advance(100.0, y);
    ADD_FAILURE() << "expected CvodeError";
  } catch (const CvodeError& e) {
    const std::string what = e.what();
    EXPECT_EQ(e.flag(), CV_TOO_MUCH_WORK);
    EXPECT_NE(what.find("CVode failed: CV_TOO_MUCH_WORK (flag -1) at t="), std::string::npos) << what;
    // The error handler captured CVODE's own message instead of printing it.
    EXPECT_NE(e.detail().find("mxstep"), std::string::npos) << e.detail();
  }
  EXPECT_EQ(testing::internal::GetCapturedStderr(), "");
}

TEST(CvodeSession, ExceptionFromCallbackPropagates) {
  CvodeSession s(1, 0, throwing_rhs, nullptr, nullptr, CvodeOptions{});
  const double y0[1] = {1.0};
  s.reinit(0.0, y0);
  double y[1];
  EXPECT_THROW(s.advance(1.0, y), std::domain_error);
  EXPECT_LT(s.stats().steps, 1000);
}

TEST(CvodeSession, InvalidUseThrows) {
  EXPECT_THROW(CvodeSession(0, 0, decay_rhs, nullptr, nullptr, CvodeOptions{}), CvodeError);
  EXPECT_THROW(CvodeSession(1, 1, decay_rhs, nullptr, nullptr, CvodeOptions{}), CvodeError);
  EXPECT_THROW(CvodeSession(1, 0, nullptr, nullptr, nullptr, CvodeOptions{}), CvodeError);

  CvodeSession s(1, 0, decay_rhs, nullptr, nullptr, CvodeOptions{});
  double y[1];
  EXPECT_THROW(s.advance(1.0, y), CvodeError);  // no reinit yet

  try {
    s.set_tolerances(-1.0, 1e-10);
    FAIL() << "expected CvodeError";
  } catch (const CvodeError& e) {
    EXPECT_EQ(e.function(), "CVodeSStolerances");
    EXPECT_EQ(e.flag(), CV_ILL_INPUT);
    EXPECT_FALSE(e.detail().empty());
  }

  s.set_root_directions(nullptr);  // no roots: a harmless no-op
}

// ---- moves -------------------------------------------------------------------------------------

TEST(CvodeSession, MoveConstructorLeavesUsableSession) {
  CvodeSession a(1, 1, unit_slope_rhs, rising_root, nullptr, tight_options());
  const int dirs[1] = {+1};
  a.set_root_directions(dirs);
  const double y0[1] = {0.0};
  a.reinit(0.0, y0);
  double y[1];
  a.advance(0.25, y);  // mid-segment state must survive the move
  const long steps_before = a.stats().steps;

  CvodeSession b(std::move(a));
  EXPECT_EQ(b.size(), 1);
  EXPECT_EQ(b.num_roots(), 1);
  EXPECT_EQ(b.stats().steps, steps_before);
  const CvodeAdvance r = b.advance(2.0, y);
  ASSERT_EQ(r.reason, CvodeStop::root);
  EXPECT_NEAR(r.t, 0.5, 1e-9);
  EXPECT_EQ(b.root_info()[0], 1);

  // The moved-from object is inert but safe.
  EXPECT_EQ(a.size(), 0);  // NOLINT(bugprone-use-after-move)
  EXPECT_TRUE(a.root_info().empty());
  try {
    a.advance(1.0, y);
    FAIL() << "expected CvodeError";
  } catch (const CvodeError& e) {
    EXPECT_EQ(e.flag(), CV_MEM_NULL);
  }

  // Move assignment replaces (and frees) the target's own CVODE memory.
  CvodeSession c(2, 0, oscillator_rhs, nullptr, nullptr, tight_options());
  c = std::move(b);
  EXPECT_EQ(c.size(), 1);
  const CvodeAdvance r2 = c.advance(2.0, y);
  EXPECT_EQ(r2.reason, CvodeStop::reached_tout);
  EXPECT_NEAR(y[0], 2.0, 1e-9);
}

}  // namespace
}  // namespace hybridlearn
