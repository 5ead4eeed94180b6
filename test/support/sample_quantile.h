// Order statistics of test samples.
#pragma once

#include <algorithm>
#include <cmath>
#include <vector>

namespace vikd::testing {

/// The sample at rank ⌊q·(n − 1)⌋ of the sorted values (q in [0, 1]); NaN for no samples.
inline double Quantile(std::vector<double> v, double q) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  return v[static_cast<size_t>(q * (v.size() - 1))];
}

}  // namespace vikd::testing
