// RobotModel: kinematic chains from a URDF (urdfdom), base frame to each configured foot.
//
// Any number of legs; revolute, continuous, prismatic and fixed joints. Forward kinematics and
// the analytic foot-position Jacobian are expressed in the base frame B. Joints are addressed by
// their URDF names so a JointTable (joints.csv, any column order) maps onto the legs by name.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <memory>
#include <string>
#include <vector>

namespace vikd {

/// Per-leg column indices into a joint vector ordered like `names` of a JointTable.
struct JointIndexMap {
  std::vector<std::vector<int>> leg_columns;  // leg_columns[leg][k]: column of the k-th chain joint
};

class RobotModel {
 public:
  /// Parses a URDF file. Throws InputError naming the file for a missing file, malformed XML,
  /// an unknown base or foot frame, or a foot not below the base in the tree.
  static RobotModel FromUrdfFile(const std::string& path, const std::string& base_frame,
                                 const std::vector<std::string>& feet);
  /// Same from an XML string; `source_name` appears in error messages.
  static RobotModel FromUrdfString(const std::string& xml, const std::string& base_frame,
                                   const std::vector<std::string>& feet,
                                   const std::string& source_name = "<urdf>");

  RobotModel(const RobotModel&);
  RobotModel(RobotModel&&) noexcept;
  RobotModel& operator=(const RobotModel&);
  RobotModel& operator=(RobotModel&&) noexcept;
  ~RobotModel();

  const std::string& name() const;
  const std::string& base_frame() const;
  int NumLegs() const;
  const std::vector<std::string>& FootNames() const;
  /// Movable joints on the chain base → foot of `leg`, in chain order.
  const std::vector<std::string>& LegJointNames(int leg) const;
  /// Every movable joint on any configured chain, legs in order (no duplicates).
  std::vector<std::string> AllLegJointNames() const;
  /// Lower/upper limits of a movable joint (±inf for continuous joints).
  void JointLimits(const std::string& joint, double* lower, double* upper) const;

  bool HasLink(const std::string& link) const;
  bool HasJoint(const std::string& joint) const;

  /// T_B_L of a link with all movable joints between B and L at q = 0. Throws InputError for an
  /// unknown link. `moves_with_joints` (optional) says whether a movable joint lies between.
  Eigen::Isometry3d LinkPoseAtZero(const std::string& link,
                                   bool* moves_with_joints = nullptr) const;

  /// Foot position in B for the leg's joint positions (chain order) and, optionally, its
  /// Jacobian d p_B_foot / d q_leg (3 x n_leg).
  Eigen::Vector3d FootPosition(int leg, const Eigen::VectorXd& q_leg,
                               Eigen::Matrix<double, 3, Eigen::Dynamic>* J = nullptr) const;
  /// Orientation R_B_F of the foot frame (the link the foot is fixed to) for the leg's joint
  /// positions: what a rounded foot rolls with.
  Eigen::Matrix3d FootOrientation(int leg, const Eigen::VectorXd& q_leg) const;

  /// Maps the columns of a joint table onto the legs. Throws InputError (naming `source_name`
  /// and the first missing joint) when a chain joint is absent; extra columns are ignored.
  JointIndexMap MapJoints(const std::vector<std::string>& table_names,
                          const std::string& source_name = "joints.csv") const;
  /// Extracts one leg's joint vector from a full table row using a map from MapJoints.
  static Eigen::VectorXd LegVector(const JointIndexMap& map, int leg, const Eigen::VectorXd& row);

  /// Damped least-squares inverse kinematics for one foot position in B, started at `q_seed`.
  /// Returns false if the residual stays above `tolerance_m` (unreachable target).
  bool InverseKinematics(int leg, const Eigen::Vector3d& p_B_foot, const Eigen::VectorXd& q_seed,
                         Eigen::VectorXd* q_leg, double tolerance_m = 1e-9,
                         int max_iterations = 100) const;

 private:
  struct Impl;
  explicit RobotModel(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace vikd
