#include "vikd/core/quantiles.h"

#include <algorithm>

namespace vikd {

Quantiles ComputeQuantiles(std::vector<double> v) {
  Quantiles q;
  q.n = v.size();
  if (v.empty()) return q;
  std::sort(v.begin(), v.end());
  auto at = [&](double f) {
    return v[std::min(v.size() - 1, static_cast<size_t>(f * (v.size() - 1) + 0.5))];
  };
  q.median = at(0.5);
  q.p90 = at(0.9);
  q.p95 = at(0.95);
  q.p99 = at(0.99);
  q.max = v.back();
  return q;
}

}  // namespace vikd
