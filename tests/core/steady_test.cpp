// The steady criterion (core/learner.hpp observe_steady, docs/algorithm.md "Steady") on crafted
// traces: hit n at time t_n with reward accumulator r_n and e_n explorations so far.
#include <gtest/gtest.h>

#include <functional>

#include "hybridlearn/core/learner.hpp"

namespace hybridlearn {
namespace {

// Feeds hits 1..hits: time advances 1 per hit, reward by rate(n), explorations where explores(n).
long first_steady(long hits, long window, const std::function<double(long)>& rate,
                  const std::function<bool(long)>& explores = [](long) { return false; }) {
  SteadyWindow w;
  double r = 0.0;
  long e = 0;
  for (long n = 1; n <= hits; ++n) {
    r += rate(n);
    if (explores(n)) ++e;
    observe_steady(w, n, static_cast<double>(n), r, e, window);
  }
  return w.steady_at;
}

TEST(Steady, ConstantRateWithoutExplorationIsSteadyFromTheFirstWindow) {
  EXPECT_EQ(first_steady(1000, 200, [](long) { return 0.3; }), 0);
  // Not before two whole windows have been seen.
  EXPECT_EQ(first_steady(399, 200, [](long) { return 0.3; }), -1);
}

TEST(Steady, ExplorationAboveOnePercentOfAWindowKeepsItUnsteady) {
  // 2 explorations per window of 200 are allowed (1 %), 3 are not.
  EXPECT_EQ(first_steady(1000, 200, [](long) { return 1.0; }, [](long n) { return n % 100 == 7; }), 0);
  EXPECT_EQ(first_steady(1000, 200, [](long) { return 1.0; }, [](long n) { return n % 67 == 7; }), -1);
  // Exploration that stops: steady from the first quiet pair of windows (hits 400..799).
  EXPECT_EQ(first_steady(2000, 200, [](long) { return 1.0; }, [](long n) { return n < 400 && n % 10 == 0; }), 400);
}

TEST(Steady, RatesOfConsecutiveWindowsMustAgreeWithinFivePercent) {
  // The rate alternates between windows: by 4 % (steady) or by 6 % (never).
  EXPECT_EQ(first_steady(2000, 100, [](long n) { return ((n - 1) / 100) % 2 ? 1.04 : 1.0; }), 0);
  EXPECT_EQ(first_steady(2000, 100, [](long n) { return ((n - 1) / 100) % 2 ? 1.06 : 1.0; }), -1);
  // A rate that settles: 1 + 1/w in window w = 1, 2, ...; windows 4 and 5 (hits 301..500) are the
  // first pair within 5 % (1.25 against 1.2).
  EXPECT_EQ(first_steady(5000, 100, [](long n) { return 1.0 + 1.0 / static_cast<double>((n - 1) / 100 + 1); }), 300);
}

TEST(Steady, AStandstillOrABackwardRateIsNeverSteady) {
  EXPECT_EQ(first_steady(2000, 100, [](long) { return 0.0; }), -1);
  EXPECT_EQ(first_steady(2000, 100, [](long) { return -0.5; }), -1);
}

TEST(Steady, OnceSteadyStaysSteadyAtTheFirstHit) {
  // Steady over hits 0..399, then the rate jumps: the first steady hit is kept.
  EXPECT_EQ(first_steady(3000, 200, [](long n) { return n <= 400 ? 1.0 : 3.0 + (n % 2); }), 0);
}

}  // namespace
}  // namespace hybridlearn
