// SO(3) helpers: hat/vee, exponential and logarithm maps, right Jacobians, yaw.
//
// Conventions: rotation vectors are full angles (not half angles). The right Jacobian
// satisfies Exp(φ + δφ) ≈ Exp(φ) Exp(Jr(φ) δφ) (Forster et al. 2017, eq. 8). All functions are
// templated so they can be used inside Ceres autodiff functors.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>

namespace vikd {
namespace so3 {

template <typename T>
Eigen::Matrix<T, 3, 3> Skew(const Eigen::Matrix<T, 3, 1>& v) {
  Eigen::Matrix<T, 3, 3> S;
  S << T(0), -v.z(), v.y(), v.z(), T(0), -v.x(), -v.y(), v.x(), T(0);
  return S;
}

/// Exponential map as a unit quaternion. Uses a Taylor expansion below 1e-8 rad, which is
/// exact to double precision there and differentiable for autodiff.
template <typename T>
Eigen::Quaternion<T> ExpQuat(const Eigen::Matrix<T, 3, 1>& phi) {
  using std::cos;
  using std::sin;
  using std::sqrt;
  const T theta_sq = phi.squaredNorm();
  T real, imag_factor;
  if (theta_sq < T(1e-16)) {
    real = T(1) - theta_sq / T(8);
    imag_factor = T(0.5) - theta_sq / T(48);
  } else {
    const T theta = sqrt(theta_sq);
    const T half = T(0.5) * theta;
    real = cos(half);
    imag_factor = sin(half) / theta;
  }
  return Eigen::Quaternion<T>(real, imag_factor * phi.x(), imag_factor * phi.y(),
                              imag_factor * phi.z());
}

template <typename T>
Eigen::Matrix<T, 3, 3> Exp(const Eigen::Matrix<T, 3, 1>& phi) {
  return ExpQuat(phi).toRotationMatrix();
}

/// Logarithm of a unit quaternion; the result has norm in [0, π]. q and −q give the same.
template <typename T>
Eigen::Matrix<T, 3, 1> LogQuat(const Eigen::Quaternion<T>& q_in) {
  using std::atan2;
  using std::sqrt;
  Eigen::Quaternion<T> q = q_in;
  if (q.w() < T(0)) q.coeffs() = -q.coeffs();
  const Eigen::Matrix<T, 3, 1> v = q.vec();
  const T s_sq = v.squaredNorm();
  if (s_sq < T(1e-16)) {
    // 2·atan2(s, w)/s ≈ 2/w (1 − s²/(3w²)); keeps autodiff derivatives finite at identity.
    const T w = q.w();
    return (T(2) / w - T(2) * s_sq / (T(3) * w * w * w)) * v;
  }
  const T s = sqrt(s_sq);
  return (T(2) * atan2(s, q.w()) / s) * v;
}

template <typename T>
Eigen::Matrix<T, 3, 1> Log(const Eigen::Matrix<T, 3, 3>& R) {
  return LogQuat(Eigen::Quaternion<T>(R));
}

/// Right Jacobian Jr(φ).
inline Eigen::Matrix3d RightJacobian(const Eigen::Vector3d& phi) {
  const double theta_sq = phi.squaredNorm();
  const Eigen::Matrix3d K = Skew(phi);
  if (theta_sq < 1e-10) return Eigen::Matrix3d::Identity() - 0.5 * K + K * K / 6.0;
  const double theta = std::sqrt(theta_sq);
  return Eigen::Matrix3d::Identity() - (1.0 - std::cos(theta)) / theta_sq * K +
         (theta - std::sin(theta)) / (theta_sq * theta) * K * K;
}

/// Inverse of the right Jacobian, Jr(φ)⁻¹. Singular at |φ| = 2π; fine on [0, π].
inline Eigen::Matrix3d RightJacobianInverse(const Eigen::Vector3d& phi) {
  const double theta_sq = phi.squaredNorm();
  const Eigen::Matrix3d K = Skew(phi);
  if (theta_sq < 1e-10) return Eigen::Matrix3d::Identity() + 0.5 * K + K * K / 12.0;
  const double theta = std::sqrt(theta_sq);
  return Eigen::Matrix3d::Identity() + 0.5 * K +
         (1.0 / theta_sq - (1.0 + std::cos(theta)) / (2.0 * theta * std::sin(theta))) * K * K;
}

/// Left Jacobian Jl(φ) = Jr(−φ).
inline Eigen::Matrix3d LeftJacobian(const Eigen::Vector3d& phi) { return RightJacobian(-phi); }

/// Yaw ψ of R = Rz(ψ)Ry(θ)Rx(φ) (z-y-x Euler). Well defined except at pitch ±90°.
template <typename T>
T Yaw(const Eigen::Matrix<T, 3, 3>& R) {
  using std::atan2;
  return atan2(R(1, 0), R(0, 0));
}

template <typename T>
Eigen::Matrix<T, 3, 3> Rz(const T& yaw) {
  using std::cos;
  using std::sin;
  Eigen::Matrix<T, 3, 3> R;
  const T c = cos(yaw), s = sin(yaw);
  R << c, -s, T(0), s, c, T(0), T(0), T(0), T(1);
  return R;
}

/// Heading frame H = Rz(yaw(R)) (docs/learning.md §1).
template <typename T>
Eigen::Matrix<T, 3, 3> HeadingOf(const Eigen::Matrix<T, 3, 3>& R) {
  return Rz(Yaw(R));
}

/// Projects a near-rotation matrix onto SO(3) (SVD), for matrices read from files.
inline Eigen::Matrix3d Orthonormalize(const Eigen::Matrix3d& M) {
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(M, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d R = svd.matrixU() * svd.matrixV().transpose();
  if (R.determinant() < 0) {
    Eigen::Matrix3d U = svd.matrixU();
    U.col(2) *= -1.0;
    R = U * svd.matrixV().transpose();
  }
  return R;
}

}  // namespace so3
}  // namespace vikd
