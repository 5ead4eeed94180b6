#include "vikd/factors/leg_velocity_factor.h"

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>

#include "leg_factor_math.h"
#include "vikd/core/error.h"
#include "vikd/core/pose_manifold.h"
#include "vikd/core/so3.h"

namespace vikd {

using leg_factor_math::RotationTransposeOf;
using leg_factor_math::SymmetricInverseSqrt;

LegVelocityFactor::LegVelocityFactor(const Eigen::Vector3d& v_I_measured,
                                     const Eigen::Matrix3d& cov)
    : v_I_(v_I_measured) {
  if (!v_I_.allFinite()) {
    throw InputError("LegVelocityFactor", 0, "v_I", "expected a finite velocity");
  }
  if (!SymmetricInverseSqrt(cov, &sqrt_info_)) {
    throw InputError("LegVelocityFactor", 0, "covariance",
                     "expected a positive definite 3x3 covariance");
  }
}

bool LegVelocityFactor::Evaluate(double const* const* parameters, double* residuals,
                                 double** jacobians) const {
  const Eigen::Map<const Eigen::Quaterniond> q(parameters[0] + 3);
  const Eigen::Map<const Eigen::Vector3d> v_W_I(parameters[1]);
  const Eigen::Map<const Eigen::Vector3d> b_v(parameters[2]);
  if (!(q.coeffs().squaredNorm() > 1e-24)) return false;
  const Eigen::Matrix3d R_T = RotationTransposeOf(q);
  Eigen::Map<Eigen::Vector3d> r(residuals);
  r = sqrt_info_ * (R_T * v_W_I - (v_I_ - b_v));
  if (!r.allFinite()) return false;
  if (jacobians == nullptr) return true;
  if (jacobians[0] != nullptr) {
    Eigen::Map<Eigen::Matrix<double, 3, 7, Eigen::RowMajor>> J(jacobians[0]);
    J.leftCols<3>().setZero();
    J.rightCols<4>() = sqrt_info_ * RotateJacobian(q.conjugate(), v_W_I) * QuatInverseJacobian();
  }
  if (jacobians[1] != nullptr) {
    Eigen::Map<Eigen::Matrix<double, 3, 3, Eigen::RowMajor>> J(jacobians[1]);
    J = sqrt_info_ * R_T;
  }
  if (jacobians[2] != nullptr) {
    Eigen::Map<Eigen::Matrix<double, 3, 3, Eigen::RowMajor>> J(jacobians[2]);
    J = sqrt_info_;
  }
  return true;
}

}  // namespace vikd
