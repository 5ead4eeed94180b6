// Small math shared by the leg factors (private to factors/).
#pragma once

#include <Eigen/Core>
#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>

#include "vikd/core/so3.h"

namespace vikd {
namespace leg_factor_math {

// M(q) = I − 2w[u]× + 2[u]×²: R(q)ᵀ on the unit sphere (the quaternion sandwich q̄ v q), and a
// smooth function of all four coordinates off it, so its derivatives are exact stored Jacobians.
inline Eigen::Matrix3d RotationTransposeOf(const Eigen::Quaterniond& q) {
  const Eigen::Matrix3d U = so3::Skew(Eigen::Vector3d(q.vec()));
  return Eigen::Matrix3d::Identity() - 2.0 * q.w() * U + 2.0 * U * U;
}

// W = Σ^(−1/2) (symmetric), so WᵀW = Σ⁻¹. Unlike a Cholesky factor it does not depend on the
// axis order, and it has no structural zeros that numerical Jacobian checks trip over.
inline bool SymmetricInverseSqrt(const Eigen::Matrix3d& cov, Eigen::Matrix3d* W) {
  if (!cov.allFinite() || (cov - cov.transpose()).norm() > 1e-9 * (1.0 + cov.norm())) return false;
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(0.5 * (cov + cov.transpose()));
  if (eig.info() != Eigen::Success || !(eig.eigenvalues().minCoeff() > 0.0)) return false;
  *W = eig.eigenvectors() * eig.eigenvalues().cwiseInverse().cwiseSqrt().asDiagonal() *
       eig.eigenvectors().transpose();
  return W->allFinite();
}

}  // namespace leg_factor_math
}  // namespace vikd
