// Reprojection measurement model: where a landmark appears in the image of a camera rigidly
// mounted on the IMU, with Jacobians w.r.t. the stored coordinates of the parameter blocks. The
// smoother's factors (vikd/factors/reprojection_factor.h) whiten it; a filter can use the same
// prediction and Jacobians (turned into error-state ones) as its update model, so both share one
// implementation (docs/estimation.md "Visual factors").
//
// Frames (docs/conventions.md): T_W_I the node pose, stored pose[7] = (p_W_I, q_W_I) in Eigen's
// order (x, y, z, w) with PoseManifold; T_I_C the camera extrinsics, T_B_I⁻¹ · T_B_C from
// calibration.yaml, constant; C optical (z forward). R_C_I = R_I_Cᵀ.
//
// Rotations of stored quaternions are written through the sandwich matrix
//   S(q) = I + 2w[u]× + 2[u]×²,   u = (x, y, z):   S(q) = R(q) on the unit sphere,
// a smooth function of all four coordinates off it, whose derivative is RotateJacobian (core).
// R(q)ᵀ is S(q̄), q̄ = (−u, w), so d(S(q̄) v)/dq = RotateJacobian(q̄, v) · diag(−1, −1, −1, 1).
// The Jacobians below are therefore exact stored-coordinate Jacobians (Ceres multiplies them
// with PlusJacobian), not tangent Jacobians padded with zeros.
//
// World point (landmark block p_W[3]):
//   e = p_W − p_W_I,   p_C = R_C_I (S(q̄) e − p_I_C),   uv = π(p_C)
//   d p_C/d p_W = R_C_I S(q̄) = −d p_C/d p_W_I
//   d p_C/d q   = R_C_I RotateJacobian(q̄, e) diag(−1, −1, −1, 1)
//
// Anchored inverse depth (landmark block ρ[1]; bearing b = (x, y, 1) fixed in the anchor camera
// frame Ca at the landmark's first observation; anchor pose a = T_W_Ia, observing pose
// o = T_W_Io): p_Ca = b/ρ, p_Co = T_C_I · T_Io_W · T_W_Ia · T_I_C · p_Ca. π is invariant to a
// positive scale, so the model projects h = ρ·p_Co, which stays finite at ρ = 0 (a point at
// infinity, where only the rotations enter):
//   f = R_I_C b + ρ p_I_C,   g = S(q_a) f + ρ (p_a − p_o),   h = R_C_I (S(q̄_o) g − ρ p_I_C)
//   dh/dp_a = ρ R_C_I S(q̄_o) = −dh/dp_o,      dh/dq_a = R_C_I S(q̄_o) RotateJacobian(q_a, f)
//   dh/dq_o = R_C_I RotateJacobian(q̄_o, g) diag(−1,−1,−1,1)
//   dh/dρ   = R_C_I (S(q̄_o) (S(q_a) p_I_C + p_a − p_o) − p_I_C)
// and uv = π(h), d uv/d· = (dπ/dh at h) · dh/d·. ρ is the inverse of the depth along the anchor
// camera's z axis.
//
// Depth policy (ReprojectionStatus). A landmark behind a camera, or closer than min_depth (an
// optical impossibility; 1/Z² Jacobians there are numerically useless), is kBehindCamera: a
// well-defined outcome of an iterate, not a numerical failure. Inverse depth: ρ < 0 is behind
// the anchor, ρ > 1/min_depth too close to it; at the observing camera the point must satisfy
// Z_o = h_z/ρ ≥ min_depth (and h_z ≥ PinholeRadtanCamera::kMinDepth, which only matters for
// ρ → 0). Non-finite input or output and zero quaternions are kNumericalFailure. On any status
// but kOk the outputs are left untouched.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "vikd/core/calibration.h"
#include "vikd/vision/camera_model.h"

namespace vikd {

enum class ReprojectionStatus {
  kOk,                // in front of the camera(s): prediction and Jacobians are valid
  kBehindCamera,      // behind a camera or closer than min_depth to it
  kNumericalFailure,  // non-finite input or result, zero quaternion
};

const char* ToString(ReprojectionStatus status);

/// Default smallest landmark depth [m] in front of a camera: closer than any camera focuses, and
/// far enough that the projection's 1/Z Jacobian (f/Z ≈ 4·10⁴ px/m at f = 430 px) stays sane.
constexpr double kDefaultMinLandmarkDepth = 0.01;

/// T_I_C = T_B_I⁻¹ · T_B_C of calibration.yaml's IMU and camera.
Eigen::Isometry3d ImuFromCamera(const ImuCalibration& imu, const CameraCalibration& camera);

class ReprojectionModel {
 public:
  /// CHECKs that T_I_C is finite with an orthonormal rotation and that min_depth ≥
  /// PinholeRadtanCamera::kMinDepth (programmer errors: calibration readers validate both).
  ReprojectionModel(const PinholeRadtanCamera& camera, const Eigen::Isometry3d& T_I_C,
                    double min_depth = kDefaultMinLandmarkDepth);
  /// From calibration.yaml's structs; throws InputError when the camera is not a valid
  /// pinhole-radtan calibration (PinholeRadtanCamera).
  ReprojectionModel(const ImuCalibration& imu, const CameraCalibration& camera,
                    double min_depth = kDefaultMinLandmarkDepth);

  const PinholeRadtanCamera& camera() const { return camera_; }
  const Eigen::Isometry3d& T_I_C() const { return T_I_C_; }
  double min_depth() const { return min_depth_; }

  /// Pixel of the world point p_W[3] seen from the IMU pose pose_W_I[7], and optionally
  /// d uv/d pose (2×7) and d uv/d p_W (2×3), row-major.
  ReprojectionStatus ProjectWorldPoint(const double* pose_W_I, const double* p_W,
                                       Eigen::Vector2d* uv, double* d_uv_d_pose = nullptr,
                                       double* d_uv_d_p_W = nullptr) const;

  /// Pixel of the anchored inverse-depth landmark (bearing_Ca with z = 1, inverse depth rho)
  /// seen from pose_W_Io, and optionally d uv/d pose_W_Ia (2×7), d uv/d pose_W_Io (2×7),
  /// d uv/d ρ (2×1), row-major.
  ReprojectionStatus ProjectInverseDepth(const Eigen::Vector3d& bearing_Ca, const double* pose_W_Ia,
                                         const double* pose_W_Io, double rho, Eigen::Vector2d* uv,
                                         double* d_uv_d_pose_a = nullptr,
                                         double* d_uv_d_pose_o = nullptr,
                                         double* d_uv_d_rho = nullptr) const;

  /// p_W of an anchored inverse-depth landmark with ρ > 0 (false otherwise or on non-finite
  /// input), for converting between the parametrizations.
  bool InverseDepthToWorld(const Eigen::Vector3d& bearing_Ca, const double* pose_W_Ia, double rho,
                           Eigen::Vector3d* p_W) const;
  /// Bearing (x, y, 1) and ρ of p_W in the anchor camera; false when p_W is closer than
  /// min_depth to it or behind it.
  bool WorldToInverseDepth(const double* pose_W_Ia, const Eigen::Vector3d& p_W,
                           Eigen::Vector3d* bearing_Ca, double* rho) const;

 private:
  PinholeRadtanCamera camera_;
  Eigen::Isometry3d T_I_C_;
  Eigen::Matrix3d R_C_I_;
  Eigen::Vector3d p_I_C_;
  double min_depth_;
};

}  // namespace vikd
