#pragma once
// Distribution functions for filter consistency checks: innovation gates, fault thresholds
// and the NEES/NIS bounds of the tests. Evaluated at configuration time, not in the loop.

namespace gannet::math {

/// Regularised lower incomplete gamma function P(a, x), a > 0, x ≥ 0. NaN outside the domain.
double regularized_gamma_p(double a, double x) noexcept;

/// CDF of the χ² distribution with `dof` degrees of freedom at x.
double chi_square_cdf(double x, double dof) noexcept;

/// Quantile (inverse CDF) of the χ² distribution: the x with chi_square_cdf(x, dof) = p,
/// for 0 < p < 1, dof > 0; accurate to ~1e-10 relative. NaN outside the domain.
double chi_square_quantile(double p, double dof) noexcept;

}  // namespace gannet::math
