// Error metrics: statistics, APE and RPE building blocks (docs/evaluation.md).
//
// Semantics follow evo (evo.core.metrics, evo.core.filters):
//   statistics  rmse = √(mean e²), mean, median (mean of the two middle values for even n),
//               std = population standard deviation (numpy's np.std, ddof = 0), min, max, n.
//   APE         e_k = ‖p_est,k − p_ref,k‖ after alignment (translation part).
//   RPE pairs   filter_pairs_by_path with all_pairs = False (evo/core/filters.py): walking the
//               poses from pose 0, the path length since the last mark is accumulated step by
//               step; each pose at which it reaches Δ (≥) is a mark and restarts the sum. Pairs
//               join consecutive marks (m_1, m_2), (m_2, m_3), ...: pose 0 is not a mark, so
//               the first pair starts at the first pose whose path from pose 0 reaches Δ.
//   RPE error   e_ij = ‖trans((Q_i⁻¹ Q_j)⁻¹ (P_i⁻¹ P_j))‖, Q reference, P estimate.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "vikd/evaluation/trajectory.h"

namespace vikd::evaluation {

struct ErrorStatistics {
  double rmse = std::numeric_limits<double>::quiet_NaN();
  double mean = std::numeric_limits<double>::quiet_NaN();
  double median = std::numeric_limits<double>::quiet_NaN();
  double std = std::numeric_limits<double>::quiet_NaN();  // population (ddof = 0)
  double min = std::numeric_limits<double>::quiet_NaN();
  double max = std::numeric_limits<double>::quiet_NaN();
  size_t n = 0;
};

/// Statistics of `errors`; all NaN with n = 0 for an empty list.
ErrorStatistics ComputeStatistics(const std::vector<double>& errors);

/// ‖p_est,k − p_ref,k‖ for pairwise associated lists of equal length.
std::vector<double> AbsoluteTranslationErrors(const std::vector<StampedPose>& reference,
                                              const std::vector<StampedPose>& estimate);

/// Cumulative path length d_k = Σ_{m<k} ‖x_{m+1} − x_m‖, d_0 = 0.
std::vector<double> AccumulatedDistances(const std::vector<Eigen::Vector3d>& positions);

/// Consecutive, non-overlapping pairs by travelled path length Δ > 0, exactly as evo selects
/// them (see above). Pair (i, j) has a path length ≥ Δ between i and j; fewer than two marks
/// (roughly, a path shorter than 2Δ) give no pair. evo's path tolerance applies only to its
/// all-pairs mode, which vikd does not have.
std::vector<std::pair<size_t, size_t>> SelectPairsByPath(
    const std::vector<Eigen::Vector3d>& positions, double delta_m);

/// ‖trans((Q_i⁻¹ Q_j)⁻¹ (P_i⁻¹ P_j))‖.
double RelativeTranslationError(const StampedPose& Q_i, const StampedPose& Q_j,
                                const StampedPose& P_i, const StampedPose& P_j);

}  // namespace vikd::evaluation
