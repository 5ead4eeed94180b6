// Nearest-rank quantiles of a sample (timings, errors): the value at index round(f·(n−1)) of the
// sorted sample. One definition shared by the estimators' statistics and the runner's reports.
#pragma once

#include <cstddef>
#include <vector>

namespace vikd {

struct Quantiles {
  double median = 0, p90 = 0, p95 = 0, p99 = 0, max = 0;
  size_t n = 0;
};

/// All zero for an empty sample.
Quantiles ComputeQuantiles(std::vector<double> values);

}  // namespace vikd
