#include "vikd/vision/reprojection_model.h"

#include <glog/logging.h>

#include <algorithm>
#include <cmath>

#include "vikd/core/pose_manifold.h"
#include "vikd/core/so3.h"

namespace vikd {
namespace {

using Mat23 = Eigen::Matrix<double, 2, 3>;
using Mat27 = Eigen::Matrix<double, 2, 7, Eigen::RowMajor>;

// S(q) = I + 2w[u]× + 2[u]×²: R(q) on the unit sphere, smooth off it; d(S(q)v)/dq is
// RotateJacobian(q, v) exactly (see the header).
Eigen::Matrix3d SandwichMatrix(const Eigen::Quaterniond& q) {
  const Eigen::Matrix3d U = so3::Skew(Eigen::Vector3d(q.vec()));
  return Eigen::Matrix3d::Identity() + 2.0 * q.w() * U + 2.0 * U * U;
}

// d(S(q̄) v)/dq, the stored-coordinate Jacobian of the inverse rotation of v.
Eigen::Matrix<double, 3, 4> RotateInverseJacobian(const Eigen::Quaterniond& q,
                                                  const Eigen::Vector3d& v) {
  return RotateJacobian(q.conjugate(), v) * QuatInverseJacobian();
}

bool AllFinite(const double* x, int n) {
  for (int k = 0; k < n; ++k) {
    if (!std::isfinite(x[k])) return false;
  }
  return true;
}

// Finite pose with a non-zero quaternion (S(q) of a zero quaternion is the identity, which would
// silently stand for a rotation).
bool IsUsablePose(const double* pose) {
  if (!AllFinite(pose, 7)) return false;
  const double n2 = pose[3] * pose[3] + pose[4] * pose[4] + pose[5] * pose[5] + pose[6] * pose[6];
  return n2 > 1e-12;
}

}  // namespace

const char* ToString(ReprojectionStatus status) {
  switch (status) {
    case ReprojectionStatus::kOk:
      return "ok";
    case ReprojectionStatus::kBehindCamera:
      return "behind_camera";
    case ReprojectionStatus::kNumericalFailure:
      return "numerical_failure";
  }
  return "unknown";
}

Eigen::Isometry3d ImuFromCamera(const ImuCalibration& imu, const CameraCalibration& camera) {
  return imu.T_B_I.inverse() * camera.T_B_C;
}

ReprojectionModel::ReprojectionModel(const PinholeRadtanCamera& camera,
                                     const Eigen::Isometry3d& T_I_C, double min_depth)
    : camera_(camera), T_I_C_(T_I_C), min_depth_(min_depth) {
  const Eigen::Matrix3d R_I_C = T_I_C.linear();
  CHECK(T_I_C.matrix().allFinite()) << "T_I_C must be finite";
  CHECK((R_I_C.transpose() * R_I_C - Eigen::Matrix3d::Identity()).norm() < 1e-6 &&
        R_I_C.determinant() > 0.0)
      << "T_I_C must have a rotation part";
  CHECK(min_depth >= PinholeRadtanCamera::kMinDepth && std::isfinite(min_depth))
      << "min_depth " << min_depth << " below the camera's " << PinholeRadtanCamera::kMinDepth;
  R_C_I_ = R_I_C.transpose();
  p_I_C_ = T_I_C.translation();
}

ReprojectionModel::ReprojectionModel(const ImuCalibration& imu, const CameraCalibration& camera,
                                     double min_depth)
    : ReprojectionModel(PinholeRadtanCamera(camera), ImuFromCamera(imu, camera), min_depth) {}

ReprojectionStatus ReprojectionModel::ProjectWorldPoint(const double* pose_W_I, const double* p_W,
                                                        Eigen::Vector2d* uv, double* d_uv_d_pose,
                                                        double* d_uv_d_p_W) const {
  if (!IsUsablePose(pose_W_I) || !AllFinite(p_W, 3)) return ReprojectionStatus::kNumericalFailure;
  const Eigen::Map<const Eigen::Vector3d> p_W_I(pose_W_I);
  const Eigen::Map<const Eigen::Quaterniond> q_W_I(pose_W_I + 3);
  const Eigen::Vector3d e = Eigen::Map<const Eigen::Vector3d>(p_W) - p_W_I;
  const Eigen::Matrix3d R_I_W = SandwichMatrix(q_W_I.conjugate());
  const Eigen::Vector3d p_C = R_C_I_ * (R_I_W * e - p_I_C_);
  if (!p_C.allFinite()) return ReprojectionStatus::kNumericalFailure;
  if (!(p_C.z() >= min_depth_)) return ReprojectionStatus::kBehindCamera;

  const bool need_jacobians = d_uv_d_pose != nullptr || d_uv_d_p_W != nullptr;
  Eigen::Vector2d uv_C;
  Mat23 d_uv_d_p_C;
  if (!camera_.Project(p_C, &uv_C, need_jacobians ? &d_uv_d_p_C : nullptr) || !uv_C.allFinite()) {
    return ReprojectionStatus::kNumericalFailure;
  }
  if (need_jacobians) {
    const Mat23 A = d_uv_d_p_C * R_C_I_;  // d uv / d p_I
    const Mat23 d_uv_d_e = A * R_I_W;
    if (!d_uv_d_e.allFinite()) return ReprojectionStatus::kNumericalFailure;
    if (d_uv_d_pose != nullptr) {
      Eigen::Map<Mat27> J(d_uv_d_pose);
      J.leftCols<3>() = -d_uv_d_e;
      J.rightCols<4>() = A * RotateInverseJacobian(q_W_I, e);
    }
    if (d_uv_d_p_W != nullptr) {
      Eigen::Map<Eigen::Matrix<double, 2, 3, Eigen::RowMajor>> J(d_uv_d_p_W);
      J = d_uv_d_e;
    }
  }
  *uv = uv_C;
  return ReprojectionStatus::kOk;
}

ReprojectionStatus ReprojectionModel::ProjectInverseDepth(
    const Eigen::Vector3d& bearing_Ca, const double* pose_W_Ia, const double* pose_W_Io, double rho,
    Eigen::Vector2d* uv, double* d_uv_d_pose_a, double* d_uv_d_pose_o, double* d_uv_d_rho) const {
  if (!IsUsablePose(pose_W_Ia) || !IsUsablePose(pose_W_Io) || !bearing_Ca.allFinite() ||
      !std::isfinite(rho) || !(bearing_Ca.z() > 0.0)) {
    return ReprojectionStatus::kNumericalFailure;
  }
  // Anchor side: behind (ρ < 0) or closer than min_depth (Z_a = b_z/ρ).
  if (rho < 0.0 || rho * min_depth_ > bearing_Ca.z()) return ReprojectionStatus::kBehindCamera;
  const Eigen::Map<const Eigen::Vector3d> p_a(pose_W_Ia), p_o(pose_W_Io);
  const Eigen::Map<const Eigen::Quaterniond> q_a(pose_W_Ia + 3), q_o(pose_W_Io + 3);
  const Eigen::Matrix3d R_W_Ia = SandwichMatrix(q_a);
  const Eigen::Matrix3d R_Io_W = SandwichMatrix(q_o.conjugate());
  const Eigen::Vector3d f = T_I_C_.linear() * bearing_Ca + rho * p_I_C_;
  const Eigen::Vector3d g = R_W_Ia * f + rho * (p_a - p_o);
  const Eigen::Vector3d h = R_C_I_ * (R_Io_W * g - rho * p_I_C_);
  if (!h.allFinite()) return ReprojectionStatus::kNumericalFailure;
  // Observing side: Z_o = h_z/ρ ≥ min_depth; the absolute floor keeps π defined as ρ → 0.
  if (!(h.z() >= std::max(rho * min_depth_, PinholeRadtanCamera::kMinDepth))) {
    return ReprojectionStatus::kBehindCamera;
  }

  const bool need_jacobians =
      d_uv_d_pose_a != nullptr || d_uv_d_pose_o != nullptr || d_uv_d_rho != nullptr;
  Eigen::Vector2d uv_h;
  Mat23 d_uv_d_h;
  if (!camera_.Project(h, &uv_h, need_jacobians ? &d_uv_d_h : nullptr) || !uv_h.allFinite()) {
    return ReprojectionStatus::kNumericalFailure;
  }
  if (need_jacobians) {
    const Mat23 A = d_uv_d_h * R_C_I_;  // d uv / d(S(q̄_o) g)
    const Mat23 B = A * R_Io_W;         // d uv / d g
    if (!B.allFinite()) return ReprojectionStatus::kNumericalFailure;
    if (d_uv_d_pose_a != nullptr) {
      Eigen::Map<Mat27> J(d_uv_d_pose_a);
      J.leftCols<3>() = rho * B;
      J.rightCols<4>() = B * RotateJacobian(q_a, f);
    }
    if (d_uv_d_pose_o != nullptr) {
      Eigen::Map<Mat27> J(d_uv_d_pose_o);
      J.leftCols<3>() = -rho * B;
      J.rightCols<4>() = A * RotateInverseJacobian(q_o, g);
    }
    if (d_uv_d_rho != nullptr) {
      Eigen::Map<Eigen::Vector2d> J(d_uv_d_rho);
      J = B * (R_W_Ia * p_I_C_ + p_a - p_o) - A * p_I_C_;
    }
  }
  *uv = uv_h;
  return ReprojectionStatus::kOk;
}

bool ReprojectionModel::InverseDepthToWorld(const Eigen::Vector3d& bearing_Ca,
                                            const double* pose_W_Ia, double rho,
                                            Eigen::Vector3d* p_W) const {
  if (!IsUsablePose(pose_W_Ia) || !bearing_Ca.allFinite() || !(rho > 0.0) || !std::isfinite(rho)) {
    return false;
  }
  const Eigen::Quaterniond q_W_Ia =
      Eigen::Map<const Eigen::Quaterniond>(pose_W_Ia + 3).normalized();
  const Eigen::Vector3d p_Ia = T_I_C_ * (bearing_Ca / rho);
  *p_W = q_W_Ia * p_Ia + Eigen::Map<const Eigen::Vector3d>(pose_W_Ia);
  return p_W->allFinite();
}

bool ReprojectionModel::WorldToInverseDepth(const double* pose_W_Ia, const Eigen::Vector3d& p_W,
                                            Eigen::Vector3d* bearing_Ca, double* rho) const {
  if (!IsUsablePose(pose_W_Ia) || !p_W.allFinite()) return false;
  const Eigen::Quaterniond q_W_Ia =
      Eigen::Map<const Eigen::Quaterniond>(pose_W_Ia + 3).normalized();
  const Eigen::Vector3d p_Ia =
      q_W_Ia.conjugate() * (p_W - Eigen::Map<const Eigen::Vector3d>(pose_W_Ia));
  const Eigen::Vector3d p_Ca = T_I_C_.inverse() * p_Ia;
  if (!(p_Ca.z() >= min_depth_)) return false;
  *bearing_Ca = p_Ca / p_Ca.z();
  *rho = 1.0 / p_Ca.z();
  return true;
}

}  // namespace vikd
