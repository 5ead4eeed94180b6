#include "vikd/evaluation/association.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "vikd/core/error.h"

namespace vikd::evaluation {
namespace {

// Index of the stamp in `stamps` (strictly increasing) nearest to t; the earlier on a tie.
size_t Nearest(const std::vector<Timestamp>& stamps, Timestamp t) {
  const auto it = std::lower_bound(stamps.begin(), stamps.end(), t);
  if (it == stamps.begin()) return 0;
  if (it == stamps.end()) return stamps.size() - 1;
  const size_t after = static_cast<size_t>(it - stamps.begin());
  const size_t before = after - 1;
  // Differences are non-negative here; compare without overflow for realistic clocks.
  const Timestamp d_before = t - stamps[before];
  const Timestamp d_after = stamps[after] - t;
  return d_after < d_before ? after : before;
}

std::vector<Timestamp> Stamps(const Trajectory& trajectory) {
  std::vector<Timestamp> stamps;
  stamps.reserve(trajectory.size());
  for (const StampedPose& pose : trajectory.poses) stamps.push_back(pose.t_ns);
  return stamps;
}

std::string Span(const Trajectory& trajectory) {
  return "[" + FormatSeconds(trajectory.poses.front().t_ns) + ", " +
         FormatSeconds(trajectory.poses.back().t_ns) + "] s";
}

}  // namespace

bool AssociationOptions::IsValid(std::string* why) const {
  if (!std::isfinite(max_diff_s) || max_diff_s < 0.0 || max_diff_s > 1e6) {
    if (why) *why = "max_diff_s must be finite and in [0, 1e6] s";
    return false;
  }
  return true;
}

Association AssociateTrajectories(const Trajectory& reference, const Trajectory& estimate,
                                  const AssociationOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) throw std::invalid_argument("AssociationOptions: " + why);
  const std::string est_name = estimate.name.empty() ? "estimate" : estimate.name;
  if (reference.empty()) throw InputError(reference.name, 0, "", "reference has no poses");
  if (estimate.empty()) throw InputError(est_name, 0, "", "estimate has no poses");

  Association association;
  if (!reference.has_timestamps || !estimate.has_timestamps) {
    if (reference.size() != estimate.size()) {
      throw InputError(est_name, 0, "",
                       "a trajectory without timestamps (KITTI) is associated by index, so both "
                       "need the same number of poses: reference has " +
                           std::to_string(reference.size()) + ", estimate " +
                           std::to_string(estimate.size()));
    }
    association.by_index = true;
    for (size_t k = 0; k < reference.size(); ++k) {
      association.reference_index.push_back(k);
      association.estimate_index.push_back(k);
    }
    return association;
  }

  const Timestamp max_diff_ns = static_cast<Timestamp>(std::llround(options.max_diff_s * 1e9));
  // evo: the shorter trajectory queries the longer one; on equal length the estimate queries.
  const bool estimate_queries = estimate.size() <= reference.size();
  const Trajectory& query = estimate_queries ? estimate : reference;
  const std::vector<Timestamp> other = Stamps(estimate_queries ? reference : estimate);
  for (size_t q = 0; q < query.size(); ++q) {
    const Timestamp t = query.poses[q].t_ns;
    const size_t o = Nearest(other, t);
    const Timestamp diff = t > other[o] ? t - other[o] : other[o] - t;
    if (diff > max_diff_ns) continue;
    association.reference_index.push_back(estimate_queries ? o : q);
    association.estimate_index.push_back(estimate_queries ? q : o);
  }
  if (association.size() == 0) {
    throw InputError(est_name, 0, "",
                     "no pose is within max_diff = " + FormatDouble(options.max_diff_s) +
                         " s of a reference pose: reference spans " + Span(reference) +
                         ", estimate spans " + Span(estimate) + " (different clocks? wrong file?)");
  }
  return association;
}

}  // namespace vikd::evaluation
