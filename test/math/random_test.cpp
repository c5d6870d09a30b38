#include "gannet/math/random.hpp"

#include <cmath>

#include <gtest/gtest.h>

namespace gannet::math {
namespace {

TEST(Rng, SameSeedAndStreamReproduce) {
  Rng a(42, 3);
  Rng b(42, 3);
  for (int i = 0; i < 100; ++i) ASSERT_EQ(a.next_u64(), b.next_u64());
}

TEST(Rng, StreamsDiffer) {
  Rng a(42, 1);
  Rng b(42, 2);
  int equal = 0;
  for (int i = 0; i < 100; ++i) equal += a.next_u64() == b.next_u64() ? 1 : 0;
  EXPECT_EQ(equal, 0);
}

TEST(Rng, NormalHasUnitMomentsWithinSamplingError) {
  // n = 200000: the standard error of the mean is 1/√n ≈ 0.0022 and of the variance
  // √(2/n) ≈ 0.0032; bounds are 4 standard errors, so a correct generator fails ~1e-4 of seeds.
  Rng rng(1);
  const int n = 200000;
  double sum = 0.0;
  double sum2 = 0.0;
  for (int i = 0; i < n; ++i) {
    const double x = rng.normal();
    sum += x;
    sum2 += x * x;
  }
  const double mean = sum / n;
  const double var = sum2 / n - mean * mean;
  EXPECT_NEAR(mean, 0.0, 4.0 / std::sqrt(n));
  EXPECT_NEAR(var, 1.0, 4.0 * std::sqrt(2.0 / n));
}

TEST(Rng, UniformStaysInRange) {
  Rng rng(9);
  for (int i = 0; i < 100000; ++i) {
    const double u = rng.uniform();
    ASSERT_GE(u, 0.0);
    ASSERT_LT(u, 1.0);
  }
}

}  // namespace
}  // namespace gannet::math
