// The rotation the gyroscope measured between two times, without bias correction: for seeding
// feature tracking across frames (vision/feature_tracker.h), where a degree per second of bias
// moves a prediction by well under a pixel between frames.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <vector>

#include "vikd/core/types.h"

namespace vikd {

/// R_I0_I1 = Π Exp(ω_k Δt_k) over [t0_ns, t1_ns], each sample's rate held until the next sample
/// (the last one until t1). `imu` is sorted by time; `*cursor` (optional, start at 0) is a search
/// hint for calls with increasing t0. Returns false, leaving *R untouched, when [t0, t1] is not
/// covered by samples, is empty, or a gap between samples exceeds `max_gap_ns`.
bool GyroRotation(const std::vector<ImuSample>& imu, Timestamp t0_ns, Timestamp t1_ns,
                  Timestamp max_gap_ns, Eigen::Matrix3d* R, size_t* cursor = nullptr);

}  // namespace vikd
