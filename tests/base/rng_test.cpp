#include "hybridlearn/base/rng.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <set>

namespace hybridlearn {

TEST(Rng, SameSeedSameStream) {
  Rng a(42, RngStream::learner), b(42, RngStream::learner);
  for (int i = 0; i < 100; ++i) EXPECT_EQ(a.uniform(), b.uniform());
}

TEST(Rng, StreamsAndSeedsDiffer) {
  Rng a(42, RngStream::learner), b(42, RngStream::instance), c(43, RngStream::learner);
  const double x = a.uniform(), y = b.uniform(), z = c.uniform();
  EXPECT_NE(x, y);
  EXPECT_NE(x, z);
}

TEST(Rng, UniformInUnitIntervalWithRightMean) {
  Rng r(7, RngStream::learner);
  double sum = 0;
  const int n = 200000;
  for (int i = 0; i < n; ++i) {
    const double u = r.uniform();
    ASSERT_GE(u, 0.0);
    ASSERT_LT(u, 1.0);
    sum += u;
  }
  // mean 1/2, standard error sqrt(1/12/n) ~ 6.5e-4: 5 sigma bound
  EXPECT_NEAR(sum / n, 0.5, 5 * 6.5e-4);
}

TEST(Rng, IndexCoversRangeUniformly) {
  Rng r(9, RngStream::learner);
  std::vector<int> hist(7, 0);
  const int n = 70000;
  for (int i = 0; i < n; ++i) {
    const auto k = r.index(7);
    ASSERT_LT(k, 7u);
    ++hist[k];
  }
  for (int c : hist) EXPECT_NEAR(c, n / 7.0, 5 * std::sqrt(n / 7.0));
}

TEST(Rng, DerivedSeedsAreDistinct) {
  std::set<std::uint64_t> s;
  for (std::uint64_t i = 0; i < 10000; ++i) s.insert(derive_seed(1, i));
  EXPECT_EQ(s.size(), 10000u);
  EXPECT_NE(derive_seed(1, 0), derive_seed(2, 0));
}

}  // namespace hybridlearn
