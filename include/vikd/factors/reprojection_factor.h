// Reprojection factors: one landmark observed in one image (docs/estimation.md "Visual factors").
//
// ReprojectionFactor, world-point landmark. Parameter blocks: pose_W_I[7] of the observing node
// (stored (px, py, pz, qx, qy, qz, qw), PoseManifold) and p_W[3] (Euclidean):
//   r = Σ^(−1/2) (π(T_C_I · T_I_W · p_W) − z)
//
// InverseDepthReprojectionFactor, anchored inverse depth. Parameter blocks: pose_W_Ia[7] of the
// anchor node, pose_W_Io[7] of the observing node, ρ[1] (Euclidean):
//   r = Σ^(−1/2) (π(T_C_I · T_Io_W · T_W_Ia · T_I_C · b/ρ) − z)
// b = (x, y, 1): the bearing of the landmark's first observation in the anchor camera frame
// (PinholeRadtanCamera::Unproject), fixed; ρ the inverse depth along the anchor camera's z. The
// anchor's own observation is not a factor: it defines b (its pixel noise is not modelled), and
// as a factor with anchor = observing block it would be independent of ρ and the pose (π(b) − z,
// zero Jacobians). Ceres refuses a residual block with a duplicate block; Evaluate CHECKs it too.
//
// AnchoredPointReprojectionFactor, anchored inverse-depth point λ = (α, β, ρ). Parameter
// blocks: pose_W_Ia[7] of the anchor node, pose_W_Io[7] of the observing node, λ[3]
// (Euclidean):
//   r = Σ^(−1/2) (π(T_C_I · T_Io_W · T_W_Ia · T_I_C · (α, β, 1)/ρ) − z)
// The bearing is part of the block, so the anchor's own pixel is a factor too:
// AnchorBearingFactor on λ[3] alone, r = Σ^(−1/2) (π_C(α, β, 1) − z_a), with π_C the camera's
// projection of a point in the anchor camera frame (independent of ρ and of every pose). With
// both, every pixel is an equally weighted measurement, as with a world point, while ρ keeps
// the inverse depth's conditioning. Jacobians: d r/d pose_a, d r/d pose_o and d r/d ρ as
// ProjectInverseDepth's; d r/d (α, β) = d uv/d p_W · R_W_Ia R_I_C e_{x,y} / ρ, with d uv/d p_W
// the position columns of d uv/d pose_a (one projection per evaluation).
//
// z is the observed distorted pixel, π the PinholeRadtanCamera with the IMU-to-camera extrinsics
// T_I_C = T_B_I⁻¹ T_B_C (ReprojectionModel), Σ = σ² I with σ the pixel noise [px] of
// calibration.yaml (cameras[].pixel_noise), so ½‖r‖² is the negative log-likelihood up to a
// constant. The robust loss (Huber, Cauchy) is not part of the factor: it is passed to
// AddResidualBlock / WindowProblem::AddFactor.
//
// Jacobians: analytic, w.r.t. the stored coordinates (2×7 per pose, 2×3 for p_W, 2×1 for ρ),
// ReprojectionModel's (vikd/vision/reprojection_model.h, with the derivation) divided by σ. The
// filter can use the same model.
//
// Behind the camera (ReprojectionStatus::kBehindCamera: behind, or closer than the model's
// min_depth, 1 cm by default): Evaluate returns true with the constant penalty residual
//   r = (d/σ) (1, 1)/√2,  d = image diagonal [px],   and zero Jacobians.
// Not false: false is a numerical failure; at the start point Ceres then aborts the solve, and
// the window solver falls back to Ceres (docs/estimation.md "Solve"), so one landmark that an
// iterate moved behind a camera would fail every update until it is culled. Not zero: a zero
// residual would make "behind the camera" a minimum of the cost that a step could move
// landmarks into. The penalty is above the error of any observation whose landmark projects
// into the image (‖π − z‖ < d), also under any monotone robust loss, so a step that moves a
// landmark behind a camera raises the cost and is rejected (Levenberg-Marquardt, and the window
// solver's acceptance test); a landmark found behind at the current estimate contributes no
// information through this factor and is an outlier for the landmark manager to cull.
// Evaluate returns false only on numerical failure: non-finite input or result, a zero
// quaternion.
#pragma once

#include <ceres/sized_cost_function.h>

#include <Eigen/Core>
#include <memory>

#include "vikd/vision/reprojection_model.h"

namespace vikd {

/// The behind-camera penalty of the reprojection factors (raw, before whitening) [px]: the
/// image diagonal.
double BehindCameraPenaltyPx(const PinholeRadtanCamera& camera);

class ReprojectionFactor : public ceres::SizedCostFunction<2, 7, 3> {
 public:
  /// `z` the observed pixel, `pixel_sigma` σ [px]. CHECKs a non-null model, finite z and a
  /// positive finite σ (programmer errors: readers reject non-finite features).
  ReprojectionFactor(std::shared_ptr<const ReprojectionModel> model, const Eigen::Vector2d& z,
                     double pixel_sigma);

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

  const ReprojectionModel& model() const { return *model_; }
  const Eigen::Vector2d& z() const { return z_; }
  double pixel_sigma() const { return pixel_sigma_; }

 private:
  std::shared_ptr<const ReprojectionModel> model_;
  Eigen::Vector2d z_;
  double pixel_sigma_;
  double behind_residual_;  // whitened penalty per component
};

class InverseDepthReprojectionFactor : public ceres::SizedCostFunction<2, 7, 7, 1> {
 public:
  /// `bearing_Ca` from the anchor's observation (any positive z; it is scaled to z = 1), `z` the
  /// pixel observed from the other node, `pixel_sigma` σ [px]. CHECKs a non-null model, finite
  /// z and bearing with z > 0, and a positive finite σ.
  InverseDepthReprojectionFactor(std::shared_ptr<const ReprojectionModel> model,
                                 const Eigen::Vector3d& bearing_Ca, const Eigen::Vector2d& z,
                                 double pixel_sigma);

  /// CHECKs that the anchor and observing blocks differ.
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

  const ReprojectionModel& model() const { return *model_; }
  const Eigen::Vector3d& bearing_Ca() const { return bearing_Ca_; }
  const Eigen::Vector2d& z() const { return z_; }
  double pixel_sigma() const { return pixel_sigma_; }

 private:
  std::shared_ptr<const ReprojectionModel> model_;
  Eigen::Vector3d bearing_Ca_;
  Eigen::Vector2d z_;
  double pixel_sigma_;
  double behind_residual_;
};

class AnchoredPointReprojectionFactor : public ceres::SizedCostFunction<2, 7, 7, 3> {
 public:
  /// `z` the pixel observed from the other node, `pixel_sigma` σ [px]. CHECKs a non-null
  /// model, finite z and a positive finite σ.
  AnchoredPointReprojectionFactor(std::shared_ptr<const ReprojectionModel> model,
                                  const Eigen::Vector2d& z, double pixel_sigma);

  /// CHECKs that the anchor and observing blocks differ.
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

 private:
  std::shared_ptr<const ReprojectionModel> model_;
  Eigen::Vector2d z_;
  double pixel_sigma_;
  double behind_residual_;
};

class AnchorBearingFactor : public ceres::SizedCostFunction<2, 3> {
 public:
  /// `z` the anchor's own pixel; CHECKs as AnchoredPointReprojectionFactor.
  AnchorBearingFactor(std::shared_ptr<const ReprojectionModel> model, const Eigen::Vector2d& z,
                      double pixel_sigma);

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

 private:
  std::shared_ptr<const ReprojectionModel> model_;
  Eigen::Vector2d z_;
  double pixel_sigma_;
};

}  // namespace vikd
