// Chi-square distribution: CDF and quantile, for the measurement gates of the smoother's
// learned-displacement factors and the filter's updates.
#pragma once

namespace vikd {

/// P(X ≤ x) for X ~ χ²(dof), dof ≥ 1 (the regularized lower incomplete gamma P(dof/2, x/2)).
double ChiSquareCdf(double x, int dof);

/// The x with ChiSquareCdf(x, dof) = p, for p in [0, 1) and dof ≥ 1.
double ChiSquareQuantile(double p, int dof);

}  // namespace vikd
