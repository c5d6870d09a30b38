#include "gannet/math/statistics.hpp"

#include <cmath>

#include <gtest/gtest.h>

namespace gannet::math {
namespace {

// Reference quantiles from standard χ² tables (e.g. NIST/SEMATECH e-Handbook, table 1.3.6.7.4),
// given there to 3 decimals: the tolerance 1e-3 is the table's own rounding.
TEST(ChiSquare, QuantilesMatchTables) {
  EXPECT_NEAR(chi_square_quantile(0.95, 1.0), 3.841, 1e-3);
  EXPECT_NEAR(chi_square_quantile(0.99, 2.0), 9.210, 1e-3);
  EXPECT_NEAR(chi_square_quantile(0.999, 2.0), 13.816, 1e-3);
  EXPECT_NEAR(chi_square_quantile(0.975, 6.0), 14.449, 1e-3);
  EXPECT_NEAR(chi_square_quantile(0.025, 6.0), 1.237, 1e-3);
  EXPECT_NEAR(chi_square_quantile(0.975, 100.0), 129.561, 1e-3);
  EXPECT_NEAR(chi_square_quantile(0.025, 100.0), 74.222, 1e-3);
}

TEST(ChiSquare, CdfAndQuantileAreInverse) {
  for (double dof : {1.0, 2.0, 4.0, 6.0, 30.0, 300.0}) {
    for (double p : {1e-4, 0.025, 0.5, 0.975, 0.9999}) {
      EXPECT_NEAR(chi_square_cdf(chi_square_quantile(p, dof), dof), p, 1e-9) << dof << " " << p;
    }
  }
}

TEST(ChiSquare, TwoDofHasClosedForm) {
  // For 2 dof the CDF is 1 − exp(−x/2).
  for (double x : {0.1, 1.0, 5.0, 20.0}) EXPECT_NEAR(chi_square_cdf(x, 2.0), 1.0 - std::exp(-x / 2.0), 1e-12);
}

TEST(ChiSquare, RejectsOutOfDomain) {
  EXPECT_TRUE(std::isnan(chi_square_quantile(0.0, 2.0)));
  EXPECT_TRUE(std::isnan(chi_square_quantile(1.0, 2.0)));
  EXPECT_TRUE(std::isnan(chi_square_quantile(0.5, 0.0)));
  EXPECT_TRUE(std::isnan(regularized_gamma_p(-1.0, 1.0)));
}

}  // namespace
}  // namespace gannet::math
