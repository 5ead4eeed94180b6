#include "vikd/factors/leg_odometry_factor.h"

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>

#include "leg_factor_math.h"
#include "vikd/core/error.h"
#include "vikd/core/pose_manifold.h"
#include "vikd/core/so3.h"

namespace vikd {

using leg_factor_math::RotationTransposeOf;
using leg_factor_math::SymmetricInverseSqrt;

namespace {

Eigen::Matrix3d SqrtInformationOf(const LegOdometryPreintegration& pre) {
  Eigen::Matrix3d sqrt_info;
  if (!SymmetricInverseSqrt(pre.covariance(), &sqrt_info)) {
    throw InputError("LegOdometryFactor", 0, "covariance",
                     "expected a positive definite preintegrated covariance (were samples with "
                     "a non-zero velocity covariance added?)");
  }
  return sqrt_info;
}

// Both factors: with_scale for LegOdometryScaleFactor, whose fourth block is the scale s.
bool EvaluateLegOdometry(const LegOdometryPreintegration& pre, const Eigen::Matrix3d& sqrt_info,
                         double const* const* parameters, bool with_scale, double* residuals,
                         double** jacobians) {
  const Eigen::Map<const Eigen::Vector3d> p_i(parameters[0]);
  const Eigen::Map<const Eigen::Quaterniond> q_i(parameters[0] + 3);
  const Eigen::Map<const Eigen::Vector3d> p_j(parameters[1]);
  const Eigen::Map<const Eigen::Vector3d> b_v(parameters[2]);
  if (!(q_i.coeffs().squaredNorm() > 1e-24)) return false;
  const Eigen::Matrix3d R_i_T = RotationTransposeOf(q_i);
  const Eigen::Vector3d d = p_j - p_i;
  Eigen::Map<Eigen::Vector3d> r(residuals);
  r = sqrt_info * (R_i_T * d - (with_scale ? pre.DeltaP(b_v, parameters[3][0]) : pre.DeltaP(b_v)));
  if (!r.allFinite()) return false;
  if (jacobians == nullptr) return true;
  if (jacobians[0] != nullptr) {
    Eigen::Map<Eigen::Matrix<double, 3, 7, Eigen::RowMajor>> J(jacobians[0]);
    J.leftCols<3>() = -sqrt_info * R_i_T;
    J.rightCols<4>() = sqrt_info * RotateJacobian(q_i.conjugate(), d) * QuatInverseJacobian();
  }
  if (jacobians[1] != nullptr) {
    Eigen::Map<Eigen::Matrix<double, 3, 7, Eigen::RowMajor>> J(jacobians[1]);
    J.leftCols<3>() = sqrt_info * R_i_T;
    J.rightCols<4>().setZero();
  }
  if (jacobians[2] != nullptr) {
    Eigen::Map<Eigen::Matrix<double, 3, 3, Eigen::RowMajor>> J(jacobians[2]);
    J = -sqrt_info * pre.d_delta_p_d_bv();
  }
  if (with_scale && jacobians[3] != nullptr) {
    Eigen::Map<Eigen::Vector3d> J(jacobians[3]);
    J = -sqrt_info * pre.d_delta_p_d_scale();
  }
  return true;
}

}  // namespace

LegOdometryFactor::LegOdometryFactor(const LegOdometryPreintegration& preintegration)
    : pre_(preintegration), sqrt_info_(SqrtInformationOf(pre_)) {}

bool LegOdometryFactor::Evaluate(double const* const* parameters, double* residuals,
                                 double** jacobians) const {
  return EvaluateLegOdometry(pre_, sqrt_info_, parameters, false, residuals, jacobians);
}

LegOdometryScaleFactor::LegOdometryScaleFactor(const LegOdometryPreintegration& preintegration)
    : pre_(preintegration), sqrt_info_(SqrtInformationOf(pre_)) {}

bool LegOdometryScaleFactor::Evaluate(double const* const* parameters, double* residuals,
                                      double** jacobians) const {
  return EvaluateLegOdometry(pre_, sqrt_info_, parameters, true, residuals, jacobians);
}

}  // namespace vikd
