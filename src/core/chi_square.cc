#include "vikd/core/chi_square.h"

#include <glog/logging.h>

#include <cmath>

namespace vikd {
namespace {

// Regularized lower incomplete gamma P(a, x): the series for x < a + 1, else the continued
// fraction of Q = 1 − P (modified Lentz), both to machine precision.
double RegularizedGammaP(double a, double x) {
  if (x <= 0) return 0.0;
  const double log_prefix = a * std::log(x) - x - std::lgamma(a);
  if (x < a + 1) {
    double term = 1.0 / a, sum = term;
    for (int n = 1; n < 1000 && std::abs(term) > 1e-17 * std::abs(sum); ++n) {
      term *= x / (a + n);
      sum += term;
    }
    return sum * std::exp(log_prefix);
  }
  const double tiny = 1e-300;
  double b = x + 1 - a, c = 1 / tiny, d = 1 / b, h = d;
  for (int n = 1; n < 1000; ++n) {
    const double an = -n * (n - a);
    b += 2;
    d = an * d + b;
    if (std::abs(d) < tiny) d = tiny;
    c = b + an / c;
    if (std::abs(c) < tiny) c = tiny;
    d = 1 / d;
    const double delta = d * c;
    h *= delta;
    if (std::abs(delta - 1) < 1e-16) break;
  }
  return 1.0 - std::exp(log_prefix) * h;
}

}  // namespace

double ChiSquareCdf(double x, int dof) {
  CHECK_GE(dof, 1);
  return RegularizedGammaP(0.5 * dof, 0.5 * x);
}

double ChiSquareQuantile(double p, int dof) {
  CHECK(p >= 0.0 && p < 1.0) << p;
  CHECK_GE(dof, 1);
  // Bracket, then bisect: the CDF is monotone.
  double lo = 0.0, hi = dof + 10.0;
  while (ChiSquareCdf(hi, dof) < p) hi *= 2;
  for (int k = 0; k < 200 && hi - lo > 1e-12 * (1 + hi); ++k) {
    const double mid = 0.5 * (lo + hi);
    (ChiSquareCdf(mid, dof) < p ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

}  // namespace vikd
