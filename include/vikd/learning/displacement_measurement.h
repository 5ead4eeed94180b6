// The learned displacement measurement and its residual model (docs/learning.md §1, §10).
//
// Measurement (network output for the window [t_i, t_j], t_j − t_i = 1 s):
//   d̂ ≈ d = H_iᵀ (p_W_I(t_j) − p_W_I(t_i)),   H_i = Rz(ψ_i),  ψ_i = yaw(R_W_I(t_i))
//   Σ = diag(exp(2û))
// The paper writes R_iᵀ; the network input is gravity aligned and yaw removed (heading frame),
// so the displacement is expressed in the heading frame H_i as in TLIO.
//
// Residual on node poses x_i = (p_i, q_i), x_j = (p_j, q_j) in stored order (px,py,pz,qx,qy,qz,qw):
//   r = diag(exp(−û)) (H(q_i)ᵀ (p_j − p_i) − d̂)          (whitened: ½‖r‖² is the cost)
//
// Yaw as a function of the stored quaternion q = (x, y, z, w), in the homogeneous form of the
// rotation matrix (exactly scale invariant, so it is a function of the stored coordinates for any
// non-zero q, not only on the unit sphere):
//   a = R00 = w² + x² − y² − z²,   b = R10 = 2(xy + wz),   ψ = atan2(b, a),   ρ² = a² + b²
//   dψ/dq = (a·db/dq − b·da/dq) / ρ²,  da/dq = 2(x, −y, −z, w),  db/dq = 2(y, x, w, z)
// With c = a/ρ, s = b/ρ and e = p_j − p_i:
//   u = H(q_i)ᵀ e = (c·e_x + s·e_y, −s·e_x + c·e_y, e_z),  du/dψ = (u_y, −u_x, 0)
//   d r/d p_i = −S Hᵀ,  d r/d p_j = S Hᵀ,  d r/d q_i = S (u_y, −u_x, 0)ᵀ dψ/dq,  d r/d q_j = 0
// with S = diag(exp(−û)).
//
// Pitch guard: at pitch ±90° (R00 = R10 = 0) the yaw is undefined and dψ/dq grows like
// 1/cos(pitch). cos(pitch) = ρ/‖q‖². Below `min_cos_pitch` (default 1e-6, i.e. |pitch| within
// 0.2 mdeg of 90°) the residual is not evaluated: the functions return false, which a Ceres cost
// function reports as a numerical failure (the step is rejected). Legged robots do not reach
// this; callers that may (e.g. a robot that fell over) should not add the factor when
// HeadingWellDefined() is false for the node, with a margin of their choice.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "vikd/core/types.h"

namespace vikd {

/// Default pitch guard (cos(pitch) threshold) of the heading functions below.
constexpr double kDefaultMinHeadingCosPitch = 1e-6;

/// One component of a mixture-output network (model.yaml `modes: K`, docs/learning.md §3
/// "Modes"): a displacement hypothesis with its σ and its weight.
struct DisplacementMode {
  Eigen::Vector3d d = Eigen::Vector3d::Zero();              // d̂_k in H_i [m]
  Eigen::Vector3d log_sigma = Eigen::Vector3d::Zero();      // û_k (calibrated, clamped)
  Eigen::Vector3d raw_log_sigma = Eigen::Vector3d::Zero();  // network output
  double log_weight = 0.0;                                  // log softmax of the mode logits
};

/// One network output, with û clamped to the model's range.
struct DisplacementMeasurement {
  Timestamp t_start_ns = 0;                                 // t_i
  Timestamp t_end_ns = 0;                                   // t_j
  Eigen::Vector3d d = Eigen::Vector3d::Zero();              // d̂ in H_i [m]
  Eigen::Vector3d log_sigma = Eigen::Vector3d::Zero();      // û (clamped) [log m]
  Eigen::Vector3d raw_log_sigma = Eigen::Vector3d::Zero();  // network output before clamping
  double yaw = 0.0;  // ψ_i of the orientation the input was aligned with [rad]
  /// Every mode of a mixture model (empty for a one-mode model). d, log_sigma and
  /// raw_log_sigma above are then those of `mode` (the most probable one after Infer, until
  /// UseDisplacementMode chooses another).
  std::vector<DisplacementMode> modes;
  int mode = 0;

  Eigen::Vector3d Sigma() const { return log_sigma.array().exp(); }
  /// Σ = diag(exp(2û)) [m²].
  Eigen::Matrix3d Covariance() const {
    return (2.0 * log_sigma).array().exp().matrix().asDiagonal();
  }
};

/// The mode most likely to have produced `prediction` (the caller's own estimate of the
/// displacement, in H_i, with isotropic uncertainty `prediction_sigma_m`):
///   argmax_k log w_k − ½ Σ_axes [log s² + (prediction − d̂_k)² / s²],  s² = σ_k² + σ_pred²
/// (the rule of apps/train/train.py select_modes). 0 for a one-mode measurement.
int SelectDisplacementMode(const DisplacementMeasurement& m, const Eigen::Vector3d& prediction,
                           double prediction_sigma_m);

/// Makes mode k the measurement (d, log_sigma, raw_log_sigma, mode). CHECKs k is a mode.
void UseDisplacementMode(DisplacementMeasurement* m, int k);

/// Makes the mode SelectDisplacementMode picks for `prediction` the measurement. Returns true
/// when that changed the measurement's mode (after Infer: the estimator overrode the network's
/// most probable mode); false, and no change, for a one-mode measurement.
bool UseModeSupportedBy(DisplacementMeasurement* m, const Eigen::Vector3d& prediction,
                        double prediction_sigma_m);

/// ψ = atan2(R10, R00) of the stored quaternion q[4] = (x, y, z, w) and, if `d_yaw_d_q` is not
/// null, dψ/dq (4 values). Returns false when q is not finite, is zero, or cos(pitch) <
/// min_cos_pitch.
bool HeadingOfQuaternion(const double* q, double* yaw, double* d_yaw_d_q = nullptr,
                         double min_cos_pitch = kDefaultMinHeadingCosPitch);

/// Whether the heading of q (stored order) is defined under the pitch guard.
bool HeadingWellDefined(const double* q, double min_cos_pitch = kDefaultMinHeadingCosPitch);

/// Which parts of the displacement a residual uses (docs/learning.md §10, "Residual models").
struct DisplacementResidualModel {
  /// false: the heading frame is H(q_i), live (the paper's factor; it pulls on node i's yaw).
  /// true: the frame is Rz(fixed_yaw), the heading the network input was aligned with when the
  /// measurement was made, so d r/d q_i = 0 and the factor constrains positions only.
  bool fixed_heading = false;
  double fixed_yaw = 0.0;  // [rad]
  /// Per-axis weight of the whitened residual (x, y, z of the heading frame): 1 keeps an axis,
  /// 0 removes it (its residual and Jacobian rows are then exactly zero).
  Eigen::Vector3d axis_weight = Eigen::Vector3d::Ones();
  double min_cos_pitch = kDefaultMinHeadingCosPitch;
};

/// Whitened residual r[3] = W·S·(H(ψ)ᵀ (p_j − p_i) − d̂) under `model` (W = diag(axis_weight))
/// and, when not null, its Jacobians w.r.t. the stored coordinates of pose_i and pose_j (3 × 7,
/// row-major). Returns false on non-finite input or when the pitch guard trips (live heading).
bool DisplacementResidual(const double* pose_i, const double* pose_j, const Eigen::Vector3d& d_hat,
                          const Eigen::Vector3d& log_sigma, const DisplacementResidualModel& model,
                          double* residual, double* d_res_d_pose_i = nullptr,
                          double* d_res_d_pose_j = nullptr);

/// The paper's residual (live heading, all axes); see the file comment.
bool DisplacementResidual(const double* pose_i, const double* pose_j, const Eigen::Vector3d& d_hat,
                          const Eigen::Vector3d& log_sigma, double* residual,
                          double* d_res_d_pose_i = nullptr, double* d_res_d_pose_j = nullptr,
                          double min_cos_pitch = kDefaultMinHeadingCosPitch);

}  // namespace vikd
