// Association of reference and estimated poses (docs/evaluation.md, "Association").
//
// evo's nearest_time semantics (evo.core.sync.associate_trajectories): the trajectory with fewer
// poses is the query side (the estimate when both have the same number); each of its poses is
// matched to the pose of the other trajectory with the nearest timestamp (the earlier one on a
// tie), and kept when |Δt| ≤ max_diff. Query poses are never reused; like evo, two query poses
// may match the same pose of the other side (only possible when the query side is locally
// denser). Comparisons are exact in integer nanoseconds. Trajectories without timestamps
// (KITTI) are associated by index and must have the same number of poses.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "vikd/evaluation/trajectory.h"

namespace vikd::evaluation {

struct AssociationOptions {
  /// Largest accepted |t_reference − t_estimate| [s], inclusive (evo's --t_max_diff).
  double max_diff_s = 0.01;

  bool IsValid(std::string* why) const;
};

/// Pairs k = (reference.poses[reference_index[k]], estimate.poses[estimate_index[k]]), in
/// increasing time.
struct Association {
  std::vector<size_t> reference_index;
  std::vector<size_t> estimate_index;
  /// True when associated by index (a trajectory without timestamps).
  bool by_index = false;

  size_t size() const { return reference_index.size(); }
};

/// Associates by nearest timestamp (or by index, see above). Throws InputError when no pair is
/// found or when by-index association gets different lengths; std::invalid_argument for
/// invalid options.
Association AssociateTrajectories(const Trajectory& reference, const Trajectory& estimate,
                                  const AssociationOptions& options);

}  // namespace vikd::evaluation
