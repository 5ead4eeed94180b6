#include "vikd/evaluation/metrics.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace vikd::evaluation {

ErrorStatistics ComputeStatistics(const std::vector<double>& errors) {
  ErrorStatistics stats;
  if (errors.empty()) return stats;
  const double n = static_cast<double>(errors.size());
  double sum = 0.0;
  double sum_sq = 0.0;
  for (double e : errors) {
    sum += e;
    sum_sq += e * e;
  }
  stats.n = errors.size();
  stats.mean = sum / n;
  stats.rmse = std::sqrt(sum_sq / n);
  double var = 0.0;
  for (double e : errors) var += (e - stats.mean) * (e - stats.mean);
  stats.std = std::sqrt(var / n);
  std::vector<double> sorted = errors;
  std::sort(sorted.begin(), sorted.end());
  stats.min = sorted.front();
  stats.max = sorted.back();
  const size_t mid = sorted.size() / 2;
  stats.median = sorted.size() % 2 == 1 ? sorted[mid] : 0.5 * (sorted[mid - 1] + sorted[mid]);
  return stats;
}

std::vector<double> AbsoluteTranslationErrors(const std::vector<StampedPose>& reference,
                                              const std::vector<StampedPose>& estimate) {
  if (reference.size() != estimate.size()) {
    throw std::invalid_argument("AbsoluteTranslationErrors: lists of different sizes");
  }
  std::vector<double> errors;
  errors.reserve(reference.size());
  for (size_t k = 0; k < reference.size(); ++k) {
    errors.push_back((estimate[k].p - reference[k].p).norm());
  }
  return errors;
}

std::vector<double> AccumulatedDistances(const std::vector<Eigen::Vector3d>& positions) {
  std::vector<double> d(positions.size(), 0.0);
  for (size_t k = 1; k < positions.size(); ++k) {
    d[k] = d[k - 1] + (positions[k] - positions[k - 1]).norm();
  }
  return d;
}

std::vector<std::pair<size_t, size_t>> SelectPairsByPath(
    const std::vector<Eigen::Vector3d>& positions, double delta_m) {
  if (!std::isfinite(delta_m) || !(delta_m > 0.0)) {
    throw std::invalid_argument("SelectPairsByPath: delta_m must be finite and > 0");
  }
  // evo marks every pose at which the path accumulated since the previous mark reaches Δ. The
  // walk starts at pose 0, but pose 0 is not itself a mark (with Δ > 0 its path is 0 < Δ), so
  // the first pair starts at the first mark, not at pose 0; pairs join consecutive marks.
  std::vector<size_t> marks;
  double path = 0.0;  // accumulated step by step in evo's order, so ties compare alike
  for (size_t k = 1; k < positions.size(); ++k) {
    path += (positions[k] - positions[k - 1]).norm();
    if (path >= delta_m) {
      marks.push_back(k);
      path = 0.0;
    }
  }
  std::vector<std::pair<size_t, size_t>> pairs;
  for (size_t m = 1; m < marks.size(); ++m) pairs.emplace_back(marks[m - 1], marks[m]);
  return pairs;
}

double RelativeTranslationError(const StampedPose& Q_i, const StampedPose& Q_j,
                                const StampedPose& P_i, const StampedPose& P_j) {
  const Eigen::Isometry3d Q_rel = Q_i.T().inverse() * Q_j.T();
  const Eigen::Isometry3d P_rel = P_i.T().inverse() * P_j.T();
  return (Q_rel.inverse() * P_rel).translation().norm();
}

}  // namespace vikd::evaluation
