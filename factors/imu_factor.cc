#include "vikd/factors/imu_factor.h"

#include <glog/logging.h>

#include <cmath>
#include <utility>

#include "vikd/core/so3.h"

// Many small fixed-size Eigen expressions: flattening inlines their out-of-line assignment loops.
#if defined(__GNUC__)
#define VIKD_IMU_FACTOR_FLATTEN __attribute__((flatten))
#else
#define VIKD_IMU_FACTOR_FLATTEN
#endif

namespace vikd {
namespace {

using Mat34 = Eigen::Matrix<double, 3, 4>;

// ∂θ/∂q (3x4, stored order x, y, z, w) of θ(q) = Log(q̂₀⁻¹ ⊗ q/|q|) at q = q₀.
Mat34 TangentFromQuaternionJacobian(const Eigen::Quaterniond& q_hat, double norm) {
  Mat34 J;
  J.leftCols<3>() =
      q_hat.w() * Eigen::Matrix3d::Identity() - so3::Skew(Eigen::Vector3d(q_hat.vec()));
  J.col(3) = -q_hat.vec();
  return (2.0 / norm) * J;
}

// Everything the residual and its Jacobians need, from the raw parameter blocks.
struct Terms {
  double norm_i, norm_j;
  Eigen::Quaterniond q_W_Ii, q_W_Ij;  // normalized
  Eigen::Matrix3d R_W_Ii, R_W_Ij, R_Ii_W;
  Eigen::Vector3d phi_b;  // ∂ΔR/∂b_g δb_g
  Eigen::Vector3d r_R, Ru_v, Ru_p;
  Eigen::Matrix<double, 9, 1> e;  // unwhitened residual
};

VIKD_IMU_FACTOR_FLATTEN bool ComputeTerms(const ImuPreintegrator& pre,
                                          double const* const* parameters, Terms* t) {
  if (!pre.IsFinalized()) return false;
  const Eigen::Map<const Eigen::Vector3d> p_W_Ii(parameters[0]);
  const Eigen::Map<const Eigen::Quaterniond> q_W_Ii_raw(parameters[0] + 3);
  const Eigen::Map<const Eigen::Vector3d> v_W_Ii(parameters[1]);
  const Eigen::Map<const Eigen::Vector3d> b_a_i(parameters[2]);
  const Eigen::Map<const Eigen::Vector3d> b_g_i(parameters[2] + 3);
  const Eigen::Map<const Eigen::Vector3d> p_W_Ij(parameters[3]);
  const Eigen::Map<const Eigen::Quaterniond> q_W_Ij_raw(parameters[3] + 3);
  const Eigen::Map<const Eigen::Vector3d> v_W_Ij(parameters[4]);

  t->norm_i = q_W_Ii_raw.coeffs().norm();
  t->norm_j = q_W_Ij_raw.coeffs().norm();
  if (!(t->norm_i > 1e-12) || !(t->norm_j > 1e-12) || !std::isfinite(t->norm_i) ||
      !std::isfinite(t->norm_j)) {
    return false;
  }
  t->q_W_Ii.coeffs() = q_W_Ii_raw.coeffs() / t->norm_i;
  t->q_W_Ij.coeffs() = q_W_Ij_raw.coeffs() / t->norm_j;
  t->R_W_Ii = t->q_W_Ii.toRotationMatrix();
  t->R_W_Ij = t->q_W_Ij.toRotationMatrix();
  t->R_Ii_W = t->R_W_Ii.transpose();

  const double dt = pre.delta_t();
  const Eigen::Vector3d g_W = pre.params().GravityW();
  const Eigen::Vector3d d_b_a = b_a_i - pre.b_a_lin();
  const Eigen::Vector3d d_b_g = b_g_i - pre.b_g_lin();
  t->phi_b = pre.d_R_d_bg() * d_b_g;
  const Eigen::Matrix3d delta_R = pre.delta_R() * so3::Exp(t->phi_b);
  const Eigen::Vector3d delta_v = pre.delta_v() + pre.d_v_d_ba() * d_b_a + pre.d_v_d_bg() * d_b_g;
  const Eigen::Vector3d delta_p = pre.delta_p() + pre.d_p_d_ba() * d_b_a + pre.d_p_d_bg() * d_b_g;

  t->r_R = so3::Log(Eigen::Matrix3d(delta_R.transpose() * t->R_Ii_W * t->R_W_Ij));
  t->Ru_v = t->R_Ii_W * (v_W_Ij - v_W_Ii - g_W * dt);
  t->Ru_p = t->R_Ii_W * (p_W_Ij - p_W_Ii - v_W_Ii * dt - 0.5 * dt * dt * g_W);
  t->e << t->r_R, t->Ru_v - delta_v, t->Ru_p - delta_p;
  return t->e.allFinite();
}

}  // namespace

ImuFactor::ImuFactor(std::shared_ptr<const ImuPreintegrator> preintegration)
    : preintegration_(std::move(preintegration)) {
  CHECK(preintegration_ != nullptr) << "ImuFactor needs a preintegration";
  CHECK(preintegration_->IsFinalized())
      << "ImuFactor needs a finalized preintegration (Integrate() or Finalize())";
}

bool ImuFactor::UnwhitenedResidual(double const* const* parameters,
                                   Eigen::Matrix<double, 9, 1>* residual) const {
  Terms t;
  if (!ComputeTerms(*preintegration_, parameters, &t)) return false;
  *residual = t.e;
  return true;
}

VIKD_IMU_FACTOR_FLATTEN bool ImuFactor::Evaluate(double const* const* parameters, double* residuals,
                                                 double** jacobians) const {
  const ImuPreintegrator& pre = *preintegration_;
  Terms t;
  if (!ComputeTerms(pre, parameters, &t)) return false;
  const auto S = pre.SqrtInformation().triangularView<Eigen::Lower>();
  Eigen::Map<Eigen::Matrix<double, 9, 1>> res(residuals);
  res.noalias() = S * t.e;
  if (!res.allFinite()) return false;
  if (jacobians == nullptr) return true;

  const double dt = pre.delta_t();
  const Eigen::Matrix3d Jr_inv = so3::RightJacobianInverse(t.r_R);

  if (jacobians[0] != nullptr) {    // pose_i
    Eigen::Matrix<double, 9, 6> T;  // tangent (δp, δθ), δp additive in W
    T.setZero();
    T.block<3, 3>(0, 3) = -Jr_inv * t.R_W_Ij.transpose() * t.R_W_Ii;
    T.block<3, 3>(3, 3) = so3::Skew(t.Ru_v);
    T.block<3, 3>(6, 0) = -t.R_Ii_W;
    T.block<3, 3>(6, 3) = so3::Skew(t.Ru_p);
    Eigen::Matrix<double, 9, 7> J;
    J.leftCols<3>() = T.leftCols<3>();
    J.rightCols<4>() = T.rightCols<3>() * TangentFromQuaternionJacobian(t.q_W_Ii, t.norm_i);
    Eigen::Map<Eigen::Matrix<double, 9, 7, Eigen::RowMajor>> out(jacobians[0]);
    out.noalias() = S * J;
  }
  if (jacobians[1] != nullptr) {  // velocity_i
    Eigen::Matrix<double, 9, 3> J;
    J.topRows<3>().setZero();
    J.middleRows<3>(3) = -t.R_Ii_W;
    J.bottomRows<3>() = -dt * t.R_Ii_W;
    Eigen::Map<Eigen::Matrix<double, 9, 3, Eigen::RowMajor>> out(jacobians[1]);
    out.noalias() = S * J;
  }
  if (jacobians[2] != nullptr) {  // imu_bias_i = (b_a, b_g)
    Eigen::Matrix<double, 9, 6> J;
    J.block<3, 3>(0, 0).setZero();
    J.block<3, 3>(0, 3) =
        -Jr_inv * so3::Exp(t.r_R).transpose() * so3::RightJacobian(t.phi_b) * pre.d_R_d_bg();
    J.middleRows<3>(3) = -pre.bias_jacobian().middleRows<3>(3);
    J.bottomRows<3>() = -pre.bias_jacobian().bottomRows<3>();
    Eigen::Map<Eigen::Matrix<double, 9, 6, Eigen::RowMajor>> out(jacobians[2]);
    out.noalias() = S * J;
  }
  if (jacobians[3] != nullptr) {  // pose_j
    Eigen::Matrix<double, 9, 7> J;
    J.setZero();
    J.block<3, 4>(0, 3) = Jr_inv * TangentFromQuaternionJacobian(t.q_W_Ij, t.norm_j);
    J.block<3, 3>(6, 0) = t.R_Ii_W;
    Eigen::Map<Eigen::Matrix<double, 9, 7, Eigen::RowMajor>> out(jacobians[3]);
    out.noalias() = S * J;
  }
  if (jacobians[4] != nullptr) {  // velocity_j
    Eigen::Matrix<double, 9, 3> J;
    J.setZero();
    J.middleRows<3>(3) = t.R_Ii_W;
    Eigen::Map<Eigen::Matrix<double, 9, 3, Eigen::RowMajor>> out(jacobians[4]);
    out.noalias() = S * J;
  }
  return true;
}

}  // namespace vikd
