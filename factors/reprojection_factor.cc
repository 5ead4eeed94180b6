#include "vikd/factors/reprojection_factor.h"

#include <glog/logging.h>

#include <cmath>
#include <utility>

namespace vikd {
namespace {

void CheckMeasurement(const ReprojectionModel* model, const Eigen::Vector2d& z,
                      double pixel_sigma) {
  CHECK(model != nullptr) << "reprojection factor needs a model";
  CHECK(z.allFinite()) << "non-finite pixel " << z.transpose();
  CHECK(pixel_sigma > 0.0 && std::isfinite(pixel_sigma)) << "pixel sigma " << pixel_sigma;
}

// Whitens the prediction, or writes the behind-camera penalty with zero Jacobians (see the
// header). `jacobians[k]` of `sizes[k]` columns were filled by the model unwhitened.
template <int kNumBlocks>
bool Finish(ReprojectionStatus status, const Eigen::Vector2d& uv, const Eigen::Vector2d& z,
            double inv_sigma, double behind_residual, const int (&sizes)[kNumBlocks],
            double* residuals, double** jacobians) {
  if (status == ReprojectionStatus::kNumericalFailure) return false;
  Eigen::Map<Eigen::Vector2d> r(residuals);
  const bool behind = status == ReprojectionStatus::kBehindCamera;
  r = behind ? Eigen::Vector2d::Constant(behind_residual) : Eigen::Vector2d(inv_sigma * (uv - z));
  if (jacobians == nullptr) return true;
  for (int k = 0; k < kNumBlocks; ++k) {
    if (jacobians[k] == nullptr) continue;
    Eigen::Map<Eigen::VectorXd> J(jacobians[k], 2 * sizes[k]);
    if (behind) {
      J.setZero();
    } else {
      J *= inv_sigma;
    }
  }
  return true;
}

}  // namespace

double BehindCameraPenaltyPx(const PinholeRadtanCamera& camera) {
  return std::hypot(static_cast<double>(camera.width()), static_cast<double>(camera.height()));
}

ReprojectionFactor::ReprojectionFactor(std::shared_ptr<const ReprojectionModel> model,
                                       const Eigen::Vector2d& z, double pixel_sigma)
    : model_(std::move(model)), z_(z), pixel_sigma_(pixel_sigma) {
  CheckMeasurement(model_.get(), z_, pixel_sigma_);
  behind_residual_ = BehindCameraPenaltyPx(model_->camera()) / (pixel_sigma_ * std::sqrt(2.0));
}

bool ReprojectionFactor::Evaluate(double const* const* parameters, double* residuals,
                                  double** jacobians) const {
  double* d_res_d_pose = jacobians != nullptr ? jacobians[0] : nullptr;
  double* d_res_d_p_W = jacobians != nullptr ? jacobians[1] : nullptr;
  Eigen::Vector2d uv;
  const ReprojectionStatus status =
      model_->ProjectWorldPoint(parameters[0], parameters[1], &uv, d_res_d_pose, d_res_d_p_W);
  static constexpr int kSizes[2] = {7, 3};
  return Finish<2>(status, uv, z_, 1.0 / pixel_sigma_, behind_residual_, kSizes, residuals,
                   jacobians);
}

InverseDepthReprojectionFactor::InverseDepthReprojectionFactor(
    std::shared_ptr<const ReprojectionModel> model, const Eigen::Vector3d& bearing_Ca,
    const Eigen::Vector2d& z, double pixel_sigma)
    : model_(std::move(model)), z_(z), pixel_sigma_(pixel_sigma) {
  CheckMeasurement(model_.get(), z_, pixel_sigma_);
  CHECK(bearing_Ca.allFinite() && bearing_Ca.z() > 0.0)
      << "bearing must be finite with z > 0, got " << bearing_Ca.transpose();
  bearing_Ca_ = bearing_Ca / bearing_Ca.z();
  behind_residual_ = BehindCameraPenaltyPx(model_->camera()) / (pixel_sigma_ * std::sqrt(2.0));
}

bool InverseDepthReprojectionFactor::Evaluate(double const* const* parameters, double* residuals,
                                              double** jacobians) const {
  CHECK(parameters[0] != parameters[1])
      << "the anchor's own observation is not an inverse-depth factor";
  double* d_res_d_pose_a = jacobians != nullptr ? jacobians[0] : nullptr;
  double* d_res_d_pose_o = jacobians != nullptr ? jacobians[1] : nullptr;
  double* d_res_d_rho = jacobians != nullptr ? jacobians[2] : nullptr;
  Eigen::Vector2d uv;
  const ReprojectionStatus status =
      model_->ProjectInverseDepth(bearing_Ca_, parameters[0], parameters[1], parameters[2][0], &uv,
                                  d_res_d_pose_a, d_res_d_pose_o, d_res_d_rho);
  static constexpr int kSizes[3] = {7, 7, 1};
  return Finish<3>(status, uv, z_, 1.0 / pixel_sigma_, behind_residual_, kSizes, residuals,
                   jacobians);
}

AnchoredPointReprojectionFactor::AnchoredPointReprojectionFactor(
    std::shared_ptr<const ReprojectionModel> model, const Eigen::Vector2d& z, double pixel_sigma)
    : model_(std::move(model)), z_(z), pixel_sigma_(pixel_sigma) {
  CheckMeasurement(model_.get(), z_, pixel_sigma_);
  behind_residual_ = BehindCameraPenaltyPx(model_->camera()) / (pixel_sigma_ * std::sqrt(2.0));
}

bool AnchoredPointReprojectionFactor::Evaluate(double const* const* parameters, double* residuals,
                                               double** jacobians) const {
  CHECK(parameters[0] != parameters[1]) << "the anchor's own observation is an AnchorBearingFactor";
  const double* lambda = parameters[2];
  const Eigen::Vector3d bearing(lambda[0], lambda[1], 1.0);
  const double rho = lambda[2];
  const bool want_lambda = jacobians != nullptr && jacobians[2] != nullptr;
  // d uv/d (α, β) needs d uv/d p_W, which is the position part of d uv/d pose_a (p_W depends on
  // the anchor's stored position with the identity): take it even when pose_a is constant.
  Eigen::Matrix<double, 2, 7, Eigen::RowMajor> d_pose_a_local;
  double* d_pose_a = jacobians != nullptr ? jacobians[0] : nullptr;
  if (want_lambda && d_pose_a == nullptr) d_pose_a = d_pose_a_local.data();
  double* d_pose_o = jacobians != nullptr ? jacobians[1] : nullptr;
  double d_rho[2];
  Eigen::Vector2d uv;
  const ReprojectionStatus status =
      model_->ProjectInverseDepth(bearing, parameters[0], parameters[1], rho, &uv, d_pose_a,
                                  d_pose_o, want_lambda ? d_rho : nullptr);
  if (status == ReprojectionStatus::kOk && want_lambda) {
    // d uv/d (α, β) = d uv/d p_W · R_W_Ca · e_{x,y} / ρ.
    const Eigen::Map<const Eigen::Matrix<double, 2, 7, Eigen::RowMajor>> J_a(d_pose_a);
    const Eigen::Matrix<double, 2, 3> d_p_W = J_a.leftCols<3>();
    const Eigen::Quaterniond q_a(parameters[0][6], parameters[0][3], parameters[0][4],
                                 parameters[0][5]);
    const Eigen::Matrix3d R_W_Ca = q_a.normalized().toRotationMatrix() * model_->T_I_C().linear();
    Eigen::Map<Eigen::Matrix<double, 2, 3, Eigen::RowMajor>> J(jacobians[2]);
    J.col(0) = d_p_W * R_W_Ca.col(0) / rho;
    J.col(1) = d_p_W * R_W_Ca.col(1) / rho;
    J.col(2) = Eigen::Vector2d(d_rho[0], d_rho[1]);
  }
  static constexpr int kSizes[3] = {7, 7, 3};
  return Finish<3>(status, uv, z_, 1.0 / pixel_sigma_, behind_residual_, kSizes, residuals,
                   jacobians);
}

AnchorBearingFactor::AnchorBearingFactor(std::shared_ptr<const ReprojectionModel> model,
                                         const Eigen::Vector2d& z, double pixel_sigma)
    : model_(std::move(model)), z_(z), pixel_sigma_(pixel_sigma) {
  CheckMeasurement(model_.get(), z_, pixel_sigma_);
}

bool AnchorBearingFactor::Evaluate(double const* const* parameters, double* residuals,
                                   double** jacobians) const {
  const Eigen::Vector3d p_C(parameters[0][0], parameters[0][1], 1.0);
  if (!p_C.allFinite()) return false;
  Eigen::Vector2d uv;
  Eigen::Matrix<double, 2, 3> d_uv;
  CHECK(model_->camera().Project(p_C, &uv, &d_uv));  // z = 1 is always in front
  if (!uv.allFinite()) return false;
  const double inv_sigma = 1.0 / pixel_sigma_;
  Eigen::Map<Eigen::Vector2d> r(residuals);
  r = inv_sigma * (uv - z_);
  if (jacobians != nullptr && jacobians[0] != nullptr) {
    Eigen::Map<Eigen::Matrix<double, 2, 3, Eigen::RowMajor>> J(jacobians[0]);
    J.leftCols<2>() = inv_sigma * d_uv.leftCols<2>();
    J.col(2).setZero();  // the pixel says nothing about the depth
  }
  return true;
}

}  // namespace vikd
