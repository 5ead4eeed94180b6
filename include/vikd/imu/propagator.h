// High-rate IMU state propagation (strapdown integration, no covariance).
//
// Used by estimators to output the state at the IMU rate between solves (docs/estimation.md
// "Outputs"): start from the latest solved NavState and feed every new IMU sample. The step is
// the same as the preintegrator's (imu_params.h scheme), so propagating through a span gives the
// same state as ImuPreintegrator::Predict over it (to rounding):
//   R_k+1 = R_k Exp(ω̄ dt),  a_W = R·f̄ + g_W,  p += v dt + ½ a_W dt²,  v += a_W dt,
// ω̄, R·f̄ the scheme's averages of the bias-corrected samples. Biases are held constant.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "vikd/core/types.h"
#include "vikd/imu/imu_params.h"

namespace vikd {

class ImuPropagator {
 public:
  /// Uses params.gravity_magnitude and params.scheme. Params must be valid (CHECK).
  explicit ImuPropagator(const ImuNoiseParams& params);

  /// Starts from `state` (at state.t_ns; its b_a, b_g are removed from every sample). Forgets
  /// every earlier sample.
  void Reset(const NavState& state);

  /// Feeds one sample. A sample at or before the current time is only remembered (it is the
  /// left end for interpolating the measurement at the current time); a later one advances
  /// the state to its time. Before the first remembered sample the step holds the new sample
  /// constant. Throws InputError for non-finite values or a time not after the previous
  /// sample's (dt ≤ 0); the state is then unchanged.
  void Propagate(const ImuSample& sample);
  /// Propagate() for each sample in order.
  void Propagate(const std::vector<ImuSample>& samples);

  /// The current state (time of the last sample fed, or of Reset).
  NavState state() const;
  Timestamp t_ns() const { return t_ns_; }

  /// The state at t ≥ t_ns(), extrapolated with the last sample held constant; does not change
  /// the propagator. Throws InputError for t < t_ns() or when no sample was fed yet and t > t_ns().
  NavState StateAt(Timestamp t) const;

 private:
  void Step(const ImuSample& from, const ImuSample& to, double dt, Eigen::Matrix3d* R,
            Eigen::Vector3d* p, Eigen::Vector3d* v) const;

  ImuNoiseParams params_;
  Eigen::Vector3d g_W_;
  Timestamp t_ns_ = 0;
  Eigen::Matrix3d R_W_I_;
  Eigen::Vector3d p_W_I_;
  Eigen::Vector3d v_W_I_;
  Eigen::Vector3d b_a_;
  Eigen::Vector3d b_g_;
  Eigen::Vector3d b_v_;
  bool has_prev_ = false;
  ImuSample prev_;
};

/// Batch helper: the state at t ≥ state.t_ns, integrating exactly [state.t_ns, t] of `samples`
/// (interpolated at both bounds, like ImuPreintegrator::Integrate). Returns `state` when
/// t == state.t_ns. Throws InputError (t < state.t_ns, span not covered, bad samples).
NavState PropagateImu(const NavState& state, const std::vector<ImuSample>& samples, Timestamp t,
                      const ImuNoiseParams& params);

}  // namespace vikd
