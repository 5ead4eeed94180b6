#include "vikd/evaluation/alignment.h"

#include <Eigen/SVD>
#include <cmath>

namespace vikd::evaluation {
namespace {

Eigen::Vector3d Mean(const std::vector<Eigen::Vector3d>& points) {
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3d& p : points) sum += p;
  return sum / static_cast<double>(points.size());
}

bool Reject(std::string* why, const std::string& what) {
  if (why) *why = what;
  return false;
}

}  // namespace

std::string ToString(AlignmentMethod method) {
  switch (method) {
    case AlignmentMethod::kSe3:
      return "se3";
    case AlignmentMethod::kSim3:
      return "sim3";
    case AlignmentMethod::kPosYaw:
      return "posyaw";
    case AlignmentMethod::kOrigin:
      return "origin";
    case AlignmentMethod::kNone:
      return "none";
  }
  return "unknown";
}

bool ParseAlignmentMethod(const std::string& name, AlignmentMethod* method) {
  static const AlignmentMethod kAll[] = {AlignmentMethod::kSe3, AlignmentMethod::kSim3,
                                         AlignmentMethod::kPosYaw, AlignmentMethod::kOrigin,
                                         AlignmentMethod::kNone};
  for (AlignmentMethod m : kAll) {
    if (name == ToString(m)) {
      *method = m;
      return true;
    }
  }
  return false;
}

StampedPose Sim3::Apply(const StampedPose& pose) const {
  StampedPose out;
  out.t_ns = pose.t_ns;
  out.p = (*this) * pose.p;
  out.q = Eigen::Quaterniond(R * pose.q.toRotationMatrix()).normalized();
  return out;
}

Eigen::Matrix4d Sim3::Matrix() const {
  Eigen::Matrix4d M = Eigen::Matrix4d::Identity();
  M.topLeftCorner<3, 3>() = s * R;
  M.topRightCorner<3, 1>() = t;
  return M;
}

bool UmeyamaAlignment(const std::vector<Eigen::Vector3d>& x, const std::vector<Eigen::Vector3d>& y,
                      bool with_scale, Sim3* result, std::string* why) {
  if (x.size() != y.size()) return Reject(why, "point lists of different sizes");
  const size_t n = x.size();
  if (n < 3) {
    return Reject(
        why, "Umeyama alignment needs at least 3 associated positions, got " + std::to_string(n));
  }
  const Eigen::Vector3d mean_x = Mean(x), mean_y = Mean(y);
  double sigma_x = 0.0;                           // variance of x (Umeyama eq. 36)
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();  // Σ_xy (eq. 38)
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d dx = x[i] - mean_x;
    sigma_x += dx.squaredNorm();
    cov += (y[i] - mean_y) * dx.transpose();
  }
  sigma_x /= static_cast<double>(n);
  cov /= static_cast<double>(n);
  if (!cov.allFinite()) return Reject(why, "non-finite positions");

  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(cov, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Vector3d d = svd.singularValues();  // descending
  if (!(d(0) > 0.0) || !(d(1) > kUmeyamaRankTolerance * d(0))) {
    return Reject(why,
                  "Umeyama alignment is degenerate: the associated positions are collinear or "
                  "all equal (rank of the cross-covariance < 2), so the rotation about their "
                  "line is undetermined; use --align=origin or --align=none");
  }
  Eigen::Matrix3d S = Eigen::Matrix3d::Identity();
  const Eigen::Matrix3d& U = svd.matrixU();
  const Eigen::Matrix3d& V = svd.matrixV();
  if (U.determinant() * V.determinant() < 0.0) S(2, 2) = -1.0;  // a rotation, not a reflection
  result->R = U * S * V.transpose();                            // eq. 40
  result->s = with_scale ? (d.asDiagonal() * S).trace() / sigma_x : 1.0;  // eq. 42
  result->t = mean_y - result->s * (result->R * mean_x);                  // eq. 41
  return true;
}

bool PosYawAlignment(const std::vector<Eigen::Vector3d>& x, const std::vector<Eigen::Vector3d>& y,
                     Sim3* result, std::string* why) {
  if (x.size() != y.size()) return Reject(why, "point lists of different sizes");
  const size_t n = x.size();
  if (n < 2) {
    return Reject(
        why, "posyaw alignment needs at least 2 associated positions, got " + std::to_string(n));
  }
  const Eigen::Vector3d mean_x = Mean(x), mean_y = Mean(y);
  // With centred points, Σ ỹᵀ Rz(ψ) x̃ = A cos ψ + B sin ψ + const, maximal at ψ = atan2(B, A).
  double A = 0.0;
  double B = 0.0;
  double scale = 0.0;  // Σ |x̃_xy| |ỹ_xy|, for a unit-free degeneracy test
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d a = x[i] - mean_x;
    const Eigen::Vector3d b = y[i] - mean_y;
    A += a.x() * b.x() + a.y() * b.y();
    B += a.x() * b.y() - a.y() * b.x();
    scale += a.head<2>().norm() * b.head<2>().norm();
  }
  if (!std::isfinite(A) || !std::isfinite(B)) return Reject(why, "non-finite positions");
  if (!(scale > 0.0) || !(std::hypot(A, B) > kUmeyamaRankTolerance * scale)) {
    return Reject(why,
                  "posyaw alignment is degenerate: the associated positions have no horizontal "
                  "extent, so the yaw is undetermined; use --align=origin or --align=none");
  }
  const double yaw = std::atan2(B, A);
  result->R = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  result->s = 1.0;
  result->t = mean_y - result->R * mean_x;
  return true;
}

Sim3 OriginAlignment(const StampedPose& reference_first, const StampedPose& estimate_first) {
  const Eigen::Isometry3d T = reference_first.T() * estimate_first.T().inverse();
  Sim3 S;
  S.R = T.linear();
  S.t = T.translation();
  S.s = 1.0;
  return S;
}

bool ComputeAlignment(AlignmentMethod method, const std::vector<StampedPose>& reference,
                      const std::vector<StampedPose>& estimate, Sim3* result, std::string* why) {
  if (reference.size() != estimate.size()) return Reject(why, "pose lists of different sizes");
  if (reference.empty()) return Reject(why, "no associated poses");
  std::vector<Eigen::Vector3d> x;
  std::vector<Eigen::Vector3d> y;
  x.reserve(estimate.size());
  y.reserve(reference.size());
  for (size_t i = 0; i < reference.size(); ++i) {
    x.push_back(estimate[i].p);
    y.push_back(reference[i].p);
  }
  switch (method) {
    case AlignmentMethod::kSe3:
      return UmeyamaAlignment(x, y, /*with_scale=*/false, result, why);
    case AlignmentMethod::kSim3:
      return UmeyamaAlignment(x, y, /*with_scale=*/true, result, why);
    case AlignmentMethod::kPosYaw:
      return PosYawAlignment(x, y, result, why);
    case AlignmentMethod::kOrigin:
      *result = OriginAlignment(reference.front(), estimate.front());
      return true;
    case AlignmentMethod::kNone:
      *result = Sim3();
      return true;
  }
  return Reject(why, "unknown alignment method");
}

Trajectory ApplyAlignment(const Sim3& S, const Trajectory& trajectory) {
  Trajectory out;
  out.name = trajectory.name;
  out.has_timestamps = trajectory.has_timestamps;
  out.poses.reserve(trajectory.size());
  for (const StampedPose& pose : trajectory.poses) out.poses.push_back(S.Apply(pose));
  return out;
}

}  // namespace vikd::evaluation
