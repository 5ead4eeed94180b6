#include "vikd/core/pose_manifold.h"

#include <Eigen/Geometry>

#include "vikd/core/so3.h"

namespace vikd {
namespace {

using Mat34 = Eigen::Matrix<double, 3, 4>;

// d(q ⊗ Exp(δ))/dδ at δ = 0, stored order (4x3).
Eigen::Matrix<double, 4, 3> QuatPlusJacobian(const Eigen::Quaterniond& q) {
  Eigen::Matrix<double, 4, 3> J;
  J.topRows<3>() =
      0.5 * (q.w() * Eigen::Matrix3d::Identity() + so3::Skew(Eigen::Vector3d(q.vec())));
  J.bottomRows<1>() = -0.5 * q.vec().transpose();
  return J;
}

bool IsValidQuat(const Eigen::Quaterniond& q) {
  const double n = q.coeffs().norm();
  return std::isfinite(n) && n > 1e-12;
}

}  // namespace

Eigen::Matrix4d QuatLeftMatrix(const Eigen::Quaterniond& a) {
  Eigen::Matrix4d L;
  L.topLeftCorner<3, 3>() =
      a.w() * Eigen::Matrix3d::Identity() + so3::Skew(Eigen::Vector3d(a.vec()));
  L.topRightCorner<3, 1>() = a.vec();
  L.bottomLeftCorner<1, 3>() = -a.vec().transpose();
  L(3, 3) = a.w();
  return L;
}

Eigen::Matrix4d QuatRightMatrix(const Eigen::Quaterniond& b) {
  Eigen::Matrix4d R;
  R.topLeftCorner<3, 3>() =
      b.w() * Eigen::Matrix3d::Identity() - so3::Skew(Eigen::Vector3d(b.vec()));
  R.topRightCorner<3, 1>() = b.vec();
  R.bottomLeftCorner<1, 3>() = -b.vec().transpose();
  R(3, 3) = b.w();
  return R;
}

Eigen::Matrix4d QuatInverseJacobian() { return Eigen::Vector4d(-1, -1, -1, 1).asDiagonal(); }

Mat34 RotateJacobian(const Eigen::Quaterniond& q, const Eigen::Vector3d& v) {
  // f = v + 2w(u×v) + 2u×(u×v), u = q.vec().
  const Eigen::Vector3d u = q.vec();
  const double w = q.w();
  Mat34 J;
  // d/du [2w u×v] = −2w [v]×;  d/du [2 u×(u×v)] = 2((u·v)I + u vᵀ − 2 v uᵀ)
  J.leftCols<3>() = -2.0 * w * so3::Skew(v) + 2.0 * (u.dot(v) * Eigen::Matrix3d::Identity() +
                                                     u * v.transpose() - 2.0 * v * u.transpose());
  J.col(3) = 2.0 * u.cross(v);
  return J;
}

Mat34 LogQuatJacobian(const Eigen::Quaterniond& q_in) {
  double sign = 1.0;
  Eigen::Vector3d v = q_in.vec();
  double w = q_in.w();
  if (w < 0) {
    sign = -1.0;
    v = -v;
    w = -w;
  }
  const double s_sq = v.squaredNorm();
  const double n_sq = s_sq + w * w;
  Mat34 J;
  if (s_sq < 1e-14) {
    J.leftCols<3>() = (2.0 / w - 2.0 * s_sq / (3.0 * w * w * w)) * Eigen::Matrix3d::Identity() -
                      (4.0 / (3.0 * w * w * w)) * v * v.transpose();
  } else {
    const double s = std::sqrt(s_sq);
    const double theta = 2.0 * std::atan2(s, w);
    const double dtheta_ds = 2.0 * w / n_sq;
    const double k = (dtheta_ds * s - theta) / (s_sq * s);  // d(θ/s)/ds / s
    J.leftCols<3>() = (theta / s) * Eigen::Matrix3d::Identity() + k * v * v.transpose();
  }
  J.col(3) = -2.0 * v / n_sq;
  return sign * J;
}

bool RightQuaternionManifold::Plus(const double* x, const double* delta,
                                   double* x_plus_delta) const {
  Eigen::Map<const Eigen::Quaterniond> q(x);
  Eigen::Map<const Eigen::Vector3d> d(delta);
  Eigen::Map<Eigen::Quaterniond> out(x_plus_delta);
  out = (q * so3::ExpQuat(Eigen::Vector3d(d))).normalized();
  return true;
}

bool RightQuaternionManifold::PlusJacobian(const double* x, double* jacobian) const {
  Eigen::Map<const Eigen::Quaterniond> q(x);
  Eigen::Map<Eigen::Matrix<double, 4, 3, Eigen::RowMajor>> J(jacobian);
  J = QuatPlusJacobian(q);
  return true;
}

bool RightQuaternionManifold::Minus(const double* y, const double* x, double* y_minus_x) const {
  Eigen::Map<const Eigen::Quaterniond> qy(y), qx(x);
  if (!IsValidQuat(qy) || !IsValidQuat(qx)) return false;
  Eigen::Map<Eigen::Vector3d> out(y_minus_x);
  out = so3::LogQuat(Eigen::Quaterniond(qx.conjugate() * qy));
  return true;
}

bool RightQuaternionManifold::MinusJacobian(const double* x, double* jacobian) const {
  Eigen::Map<const Eigen::Quaterniond> q(x);
  Eigen::Map<Eigen::Matrix<double, 3, 4, Eigen::RowMajor>> J(jacobian);
  // At y = x the product q⁻¹⊗y is the identity, where dLog = [2I 0].
  Mat34 dlog = Mat34::Zero();
  dlog.leftCols<3>() = 2.0 * Eigen::Matrix3d::Identity();
  J = dlog * QuatLeftMatrix(q.conjugate());
  return true;
}

bool PoseManifold::Plus(const double* x, const double* delta, double* x_plus_delta) const {
  for (int i = 0; i < 3; ++i) x_plus_delta[i] = x[i] + delta[i];
  return RightQuaternionManifold().Plus(x + 3, delta + 3, x_plus_delta + 3);
}

bool PoseManifold::PlusJacobian(const double* x, double* jacobian) const {
  Eigen::Map<Eigen::Matrix<double, 7, 6, Eigen::RowMajor>> J(jacobian);
  J.setZero();
  J.topLeftCorner<3, 3>().setIdentity();
  J.bottomRightCorner<4, 3>() = QuatPlusJacobian(Eigen::Map<const Eigen::Quaterniond>(x + 3));
  return true;
}

bool PoseManifold::Minus(const double* y, const double* x, double* y_minus_x) const {
  for (int i = 0; i < 3; ++i) y_minus_x[i] = y[i] - x[i];
  return RightQuaternionManifold().Minus(y + 3, x + 3, y_minus_x + 3);
}

bool PoseManifold::MinusJacobian(const double* x, double* jacobian) const {
  return MinusJacobianAt(x, x, jacobian);
}

bool PoseManifold::MinusJacobianAt(const double* y, const double* x, double* jacobian) {
  Eigen::Map<const Eigen::Quaterniond> qy(y + 3), qx(x + 3);
  if (!IsValidQuat(qy) || !IsValidQuat(qx)) return false;
  Eigen::Map<Eigen::Matrix<double, 6, 7, Eigen::RowMajor>> J(jacobian);
  J.setZero();
  J.topLeftCorner<3, 3>().setIdentity();
  const Eigen::Quaterniond qx_inv = qx.conjugate();
  J.bottomRightCorner<3, 4>() =
      LogQuatJacobian(Eigen::Quaterniond(qx_inv * qy)) * QuatLeftMatrix(qx_inv);
  return true;
}

}  // namespace vikd
