// Filter consistency against ground truth: the normalized estimation error squared (NEES) of the
// filter's position and yaw at every output state.
//
// The estimator's world frame is fixed by its own start (gravity aligned, yaw and position
// unobservable), so the estimate is first put in the ground truth's world by the yaw and
// translation that map its first output pose onto the true pose at that time (tilt is
// observable and not aligned). Then, per output k:
//   e_p = p_true − p_aligned,  NEES_p = e_pᵀ (Rz P_pp Rzᵀ)⁻¹ e_p  (dimension 3)
//   e_ψ = ψ_true − ψ_aligned,  NEES_ψ = e_ψ² / var_ψ               (dimension 1)
// A consistent filter has mean NEES equal to the dimension; larger means overconfident.
#pragma once

#include <vector>

#include "vikd/core/types.h"
#include "vikd/estimation/displacement_plugin.h"
#include "vikd/filter/error_state_ekf.h"

namespace vikd {

struct ConsistencyResult {
  int samples = 0;                // output states with ground truth
  double nees_position_mean = 0;  // expected 3
  double nees_yaw_mean = 0;       // expected 1
};

/// NEES of `outputs` (IMU frame, one EkfOutputCovariance each) against `truth` (the true IMU
/// pose in the ground truth's world). Outputs the truth does not cover, or whose covariance is
/// not positive definite, are skipped (samples counts the rest).
ConsistencyResult FilterConsistency(const std::vector<NavState>& outputs,
                                    const std::vector<EkfOutputCovariance>& covariances,
                                    const GroundTruthPoseFn& truth);

}  // namespace vikd
