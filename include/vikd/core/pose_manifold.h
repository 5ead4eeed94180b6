// PoseManifold: the one perturbation convention of vikd (docs/conventions.md).
//
// Stored coordinates: x = (px, py, pz, qx, qy, qz, qw), Eigen's quaternion order.
// Tangent: δ = (δp, δθ), right perturbation, full angle:
//   Plus(x, δ)  = (p + δp, q ⊗ Exp(δθ))
//   Minus(y, x) = (p_y − p_x, Log(q_x⁻¹ ⊗ q_y))
// Position is perturbed additively in W (not in the body frame), so the position and rotation
// parts are decoupled. Every analytic factor returns true Jacobians w.r.t. the 7 stored
// coordinates; Ceres multiplies them with PlusJacobian().
#pragma once

#include <ceres/manifold.h>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace vikd {

class PoseManifold : public ceres::Manifold {
 public:
  int AmbientSize() const override { return 7; }
  int TangentSize() const override { return 6; }
  bool Plus(const double* x, const double* delta, double* x_plus_delta) const override;
  bool PlusJacobian(const double* x, double* jacobian) const override;
  bool Minus(const double* y, const double* x, double* y_minus_x) const override;
  bool MinusJacobian(const double* x, double* jacobian) const override;

  /// d Minus(y, x) / d y at y (6x7, row-major), for priors r = J0·Minus(x, x0) evaluated at any
  /// y (not only y = x as MinusJacobian). Returns false if y is not a valid pose.
  static bool MinusJacobianAt(const double* y, const double* x, double* jacobian);
};

/// The quaternion part alone: q ⊗ Exp(δθ), stored (qx, qy, qz, qw).
class RightQuaternionManifold : public ceres::Manifold {
 public:
  int AmbientSize() const override { return 4; }
  int TangentSize() const override { return 3; }
  bool Plus(const double* x, const double* delta, double* x_plus_delta) const override;
  bool PlusJacobian(const double* x, double* jacobian) const override;
  bool Minus(const double* y, const double* x, double* y_minus_x) const override;
  bool MinusJacobian(const double* x, double* jacobian) const override;
};

/// Quaternion product as a matrix in stored order (x, y, z, w): a ⊗ b = QuatLeftMatrix(a)·b.
Eigen::Matrix4d QuatLeftMatrix(const Eigen::Quaterniond& a);
/// a ⊗ b = QuatRightMatrix(b)·a.
Eigen::Matrix4d QuatRightMatrix(const Eigen::Quaterniond& b);
/// d(q⁻¹)/dq for a unit quaternion in stored order: diag(−1, −1, −1, 1).
Eigen::Matrix4d QuatInverseJacobian();
/// d(R(q)·v)/dq (3x4, stored order) for a unit quaternion, R(q) the rotation matrix. Uses the
/// unnormalised form R(q)v = v + 2w(u×v) + 2u×(u×v), which is exact on the unit sphere.
Eigen::Matrix<double, 3, 4> RotateJacobian(const Eigen::Quaterniond& q, const Eigen::Vector3d& v);

/// d Log(q)/d q (3x4, columns qx, qy, qz, qw) of the quaternion logarithm used by Minus and by
/// every rotation residual, valid for any (not necessarily unit) quaternion with w ≠ 0 or
/// |v| > 0. The residual is normalised internally so it is scale invariant.
Eigen::Matrix<double, 3, 4> LogQuatJacobian(const Eigen::Quaterniond& q);

}  // namespace vikd
