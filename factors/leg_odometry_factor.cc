#include "vikd/factors/leg_odometry_factor.h"

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>

#include "vikd/core/error.h"
#include "vikd/core/pose_manifold.h"
#include "vikd/core/so3.h"

namespace vikd {
namespace {

// R(q)ᵀ as the matrix of the quaternion sandwich q̄ v q, exact off the unit sphere too.
Eigen::Matrix3d RotationTransposeOf(const Eigen::Quaterniond& q) {
  const Eigen::Matrix3d U = so3::Skew(Eigen::Vector3d(q.vec()));
  return Eigen::Matrix3d::Identity() - 2.0 * q.w() * U + 2.0 * U * U;
}

// W = Σ^(−1/2) (symmetric), so WᵀW = Σ⁻¹. Unlike a Cholesky factor it does not depend on the
// axis order, and it has no structural zeros that numerical Jacobian checks trip over.
bool SymmetricInverseSqrt(const Eigen::Matrix3d& cov, Eigen::Matrix3d* W) {
  if (!cov.allFinite() || (cov - cov.transpose()).norm() > 1e-9 * (1.0 + cov.norm())) return false;
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(0.5 * (cov + cov.transpose()));
  if (eig.info() != Eigen::Success || !(eig.eigenvalues().minCoeff() > 0.0)) return false;
  *W = eig.eigenvectors() * eig.eigenvalues().cwiseInverse().cwiseSqrt().asDiagonal() *
       eig.eigenvectors().transpose();
  return W->allFinite();
}

}  // namespace

LegOdometryFactor::LegOdometryFactor(const LegOdometryPreintegration& preintegration)
    : pre_(preintegration) {
  if (!SymmetricInverseSqrt(pre_.covariance(), &sqrt_info_)) {
    throw InputError("LegOdometryFactor", 0, "covariance",
                     "expected a positive definite preintegrated covariance (were samples with "
                     "a non-zero velocity covariance added?)");
  }
}

bool LegOdometryFactor::Evaluate(double const* const* parameters, double* residuals,
                                 double** jacobians) const {
  const Eigen::Map<const Eigen::Vector3d> p_i(parameters[0]);
  const Eigen::Map<const Eigen::Quaterniond> q_i(parameters[0] + 3);
  const Eigen::Map<const Eigen::Vector3d> p_j(parameters[1]);
  const Eigen::Map<const Eigen::Vector3d> b_v(parameters[2]);
  if (!(q_i.coeffs().squaredNorm() > 1e-24)) return false;
  const Eigen::Matrix3d R_i_T = RotationTransposeOf(q_i);
  const Eigen::Vector3d d = p_j - p_i;
  Eigen::Map<Eigen::Vector3d> r(residuals);
  r = sqrt_info_ * (R_i_T * d - pre_.DeltaP(b_v));
  if (!r.allFinite()) return false;
  if (jacobians == nullptr) return true;
  if (jacobians[0] != nullptr) {
    Eigen::Map<Eigen::Matrix<double, 3, 7, Eigen::RowMajor>> J(jacobians[0]);
    J.leftCols<3>() = -sqrt_info_ * R_i_T;
    J.rightCols<4>() = sqrt_info_ * RotateJacobian(q_i.conjugate(), d) * QuatInverseJacobian();
  }
  if (jacobians[1] != nullptr) {
    Eigen::Map<Eigen::Matrix<double, 3, 7, Eigen::RowMajor>> J(jacobians[1]);
    J.leftCols<3>() = sqrt_info_ * R_i_T;
    J.rightCols<4>().setZero();
  }
  if (jacobians[2] != nullptr) {
    Eigen::Map<Eigen::Matrix<double, 3, 3, Eigen::RowMajor>> J(jacobians[2]);
    J = -sqrt_info_ * pre_.d_delta_p_d_bv();
  }
  return true;
}

}  // namespace vikd
