// Alignment of an estimated trajectory to a reference (docs/evaluation.md, "Alignment").
//
// Every method returns a similarity S(x) = s·R·x + t that maps estimate coordinates into the
// reference frame; an estimated pose P = (R_P, p_P) becomes S·P = (R·R_P, s·R·p_P + t), as evo
// applies it (scale the positions, then the rigid transform).
//   se3     Umeyama (1991) on the associated positions, s = 1 (evo -a).
//   sim3    Umeyama with scale (evo -as).
//   posyaw  translation + rotation about the gravity axis z only, least squares (4-DoF; evo has
//           no such mode; this is the closed-form minimiser of Σ‖y_i − Rz(ψ)x_i − t‖²).
//   origin  the first associated poses coincide: T = Q_0·P_0⁻¹ (evo --align_origin).
//   none    identity.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <string>
#include <vector>

#include "vikd/evaluation/trajectory.h"

namespace vikd::evaluation {

enum class AlignmentMethod { kSe3, kSim3, kPosYaw, kOrigin, kNone };

/// "se3", "sim3", "posyaw", "origin", "none".
std::string ToString(AlignmentMethod method);
/// Parses the names above. Returns false for anything else.
bool ParseAlignmentMethod(const std::string& name, AlignmentMethod* method);

/// x ↦ s·R·x + t.
struct Sim3 {
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  double s = 1.0;

  Eigen::Vector3d operator*(const Eigen::Vector3d& x) const { return s * (R * x) + t; }
  /// (R·R_P, s·R·p_P + t); the timestamp is kept.
  StampedPose Apply(const StampedPose& pose) const;
  /// The 4x4 matrix [s·R t; 0 1].
  Eigen::Matrix4d Matrix() const;
};

/// Relative tolerance of the rank test of Umeyama's covariance: a singular value below
/// kUmeyamaRankTolerance · (largest singular value) counts as zero.
inline constexpr double kUmeyamaRankTolerance = 1e-10;

/// Umeyama's least-squares S minimising Σ‖y_i − S(x_i)‖² (s = 1 unless with_scale), with the
/// reflection guard. Returns false and says why for fewer than 3 points, different sizes,
/// or degenerate geometry (rank of the cross-covariance < 2: all points collinear or equal).
bool UmeyamaAlignment(const std::vector<Eigen::Vector3d>& x, const std::vector<Eigen::Vector3d>& y,
                      bool with_scale, Sim3* result, std::string* why);

/// Least-squares yaw ψ and translation t minimising Σ‖y_i − (Rz(ψ)·x_i + t)‖². Returns false and
/// says why for fewer than 2 points or when the yaw is unobservable (no horizontal extent).
bool PosYawAlignment(const std::vector<Eigen::Vector3d>& x, const std::vector<Eigen::Vector3d>& y,
                     Sim3* result, std::string* why);

/// T = Q_0·P_0⁻¹: the estimate's first pose is moved onto the reference's first pose.
Sim3 OriginAlignment(const StampedPose& reference_first, const StampedPose& estimate_first);

/// Computes `method` from associated pose lists (same length, pairwise associated). Returns
/// false and says why when the method's geometry is degenerate or the lists are too short.
bool ComputeAlignment(AlignmentMethod method, const std::vector<StampedPose>& reference,
                      const std::vector<StampedPose>& estimate, Sim3* result, std::string* why);

/// Every pose of `trajectory` transformed by S; name and timestamps kept.
Trajectory ApplyAlignment(const Sim3& S, const Trajectory& trajectory);

}  // namespace vikd::evaluation
