#include "vikd/estimation/estimator.h"

namespace vikd {

double EstimatorStatistics::Get(const std::string& name, double fallback) const {
  for (const auto& [key, value] : values) {
    if (key == name) return value;
  }
  return fallback;
}

}  // namespace vikd
