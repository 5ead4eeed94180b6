#include "vikd/robot/robot_model.h"

#include <glog/logging.h>
#include <urdf_model/model.h>
#include <urdf_parser/urdf_parser.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <map>
#include <set>
#include <sstream>
#include <utility>

#include "vikd/core/error.h"

namespace vikd {
namespace {

Eigen::Isometry3d ToIsometry(const urdf::Pose& pose) {
  Eigen::Quaterniond q(pose.rotation.w, pose.rotation.x, pose.rotation.y, pose.rotation.z);
  q.normalize();
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = q.toRotationMatrix();
  T.translation() = Eigen::Vector3d(pose.position.x, pose.position.y, pose.position.z);
  return T;
}

bool IsMovable(const urdf::Joint& joint) {
  return joint.type == urdf::Joint::REVOLUTE || joint.type == urdf::Joint::CONTINUOUS ||
         joint.type == urdf::Joint::PRISMATIC;
}

const char* TypeName(int type) {
  switch (type) {
    case urdf::Joint::REVOLUTE:
      return "revolute";
    case urdf::Joint::CONTINUOUS:
      return "continuous";
    case urdf::Joint::PRISMATIC:
      return "prismatic";
    case urdf::Joint::FIXED:
      return "fixed";
    case urdf::Joint::FLOATING:
      return "floating";
    case urdf::Joint::PLANAR:
      return "planar";
    default:
      return "unknown";
  }
}

// Throws InputError when following parent joints up from some link does not reach a root:
// urdfdom accepts a joint whose parent and child are the same link (and so a loop), and every
// walk up the tree below (leg chains, link poses) would then never end.
void CheckTreeHasNoLoop(urdf::ModelInterface* model, const std::string& source_name) {
  const size_t max_depth = model->links_.size();
  for (const auto& [name, start] : model->links_) {
    urdf::LinkConstSharedPtr l = start;
    for (size_t depth = 0; l && l->parent_joint; ++depth) {
      if (depth >= max_depth) {
        const std::string what = "the URDF's joints form a loop: following the parents of link '" +
                                 name + "' never reaches the root (loop through link '" + l->name +
                                 "', joint '" + l->parent_joint->name + "'); expected a tree";
        // A loop also makes links own each other (urdfdom's child_links are shared_ptr): break
        // the cycles, or the rejected model leaks.
        for (auto& entry : model->links_) entry.second->child_links.clear();
        throw InputError(source_name, 0, "joint", what);
      }
      l = model->getLink(l->parent_joint->parent_link_name);
    }
  }
}

// Pose of `link` in the tree root's frame with every movable joint at zero, and the names of
// the joints on the way (root first).
Eigen::Isometry3d PoseInRootAtZero(const urdf::ModelInterface& model, const std::string& link,
                                   std::vector<urdf::JointConstSharedPtr>* path) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  urdf::LinkConstSharedPtr l = model.getLink(link);
  std::vector<urdf::JointConstSharedPtr> joints;
  while (l && l->parent_joint) {
    T = ToIsometry(l->parent_joint->parent_to_joint_origin_transform) * T;
    joints.push_back(l->parent_joint);
    l = model.getLink(l->parent_joint->parent_link_name);
  }
  std::reverse(joints.begin(), joints.end());
  if (path) *path = std::move(joints);
  return T;
}

}  // namespace

// One movable joint of a leg chain: fixed transform from the previous movable joint's child
// frame (or B) to this joint's frame, then the joint motion about/along `axis` (joint frame).
struct ChainJoint {
  std::string name;
  Eigen::Isometry3d T_prev_joint = Eigen::Isometry3d::Identity();
  Eigen::Vector3d axis = Eigen::Vector3d::UnitZ();
  bool prismatic = false;
};

struct LegChain {
  std::string foot;
  std::vector<ChainJoint> joints;
  std::vector<std::string> joint_names;
  // From the last movable joint's child frame (or B for a rigid leg) to the foot frame.
  Eigen::Isometry3d T_last_foot = Eigen::Isometry3d::Identity();
};

struct JointLimitPair {
  double lower = -std::numeric_limits<double>::infinity();
  double upper = std::numeric_limits<double>::infinity();
};

struct RobotModel::Impl {
  std::string source;
  std::string name;
  std::string base;
  std::shared_ptr<const urdf::ModelInterface> model;
  std::vector<std::string> feet;
  std::vector<LegChain> legs;
  std::map<std::string, JointLimitPair> limits;  // every movable joint of the URDF
};

RobotModel::RobotModel(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
RobotModel::RobotModel(const RobotModel& other) : impl_(std::make_unique<Impl>(*other.impl_)) {}
RobotModel::RobotModel(RobotModel&&) noexcept = default;
RobotModel& RobotModel::operator=(const RobotModel& other) {
  if (this != &other) impl_ = std::make_unique<Impl>(*other.impl_);
  return *this;
}
RobotModel& RobotModel::operator=(RobotModel&&) noexcept = default;
RobotModel::~RobotModel() = default;

RobotModel RobotModel::FromUrdfFile(const std::string& path, const std::string& base_frame,
                                    const std::vector<std::string>& feet) {
  std::ifstream in(path);
  if (!in) throw InputError(path, 0, "", "cannot open URDF file (missing or unreadable)");
  std::stringstream buffer;
  buffer << in.rdbuf();
  return FromUrdfString(buffer.str(), base_frame, feet, path);
}

RobotModel RobotModel::FromUrdfString(const std::string& xml, const std::string& base_frame,
                                      const std::vector<std::string>& feet,
                                      const std::string& source_name) {
  urdf::ModelInterfaceSharedPtr parsed = urdf::parseURDF(xml);
  if (!parsed) {
    throw InputError(source_name, 0, "",
                     "not a valid URDF (malformed XML or URDF structure; see the urdfdom message "
                     "above)");
  }
  auto impl = std::make_unique<Impl>();
  impl->source = source_name;
  impl->name = parsed->getName();
  impl->base = base_frame;
  impl->model = parsed;
  const urdf::ModelInterface& model = *parsed;
  CheckTreeHasNoLoop(parsed.get(), source_name);

  for (const auto& [name, joint] : model.joints_) {
    if (!joint || !IsMovable(*joint)) continue;
    JointLimitPair lim;
    if (joint->type != urdf::Joint::CONTINUOUS && joint->limits) {
      lim.lower = joint->limits->lower;
      lim.upper = joint->limits->upper;
    }
    impl->limits[name] = lim;
  }

  if (base_frame.empty() || !model.getLink(base_frame)) {
    throw InputError(source_name, 0, "base_frame",
                     "expected a link of the URDF, got '" + base_frame + "'");
  }
  if (feet.empty()) throw InputError(source_name, 0, "feet", "expected at least one foot frame");
  std::set<std::string> seen;
  for (const std::string& foot : feet) {
    if (!seen.insert(foot).second) {
      throw InputError(source_name, 0, "feet", "foot frame '" + foot + "' is listed twice");
    }
    if (!model.getLink(foot)) {
      throw InputError(source_name, 0, "feet",
                       "expected a link of the URDF, got unknown foot frame '" + foot + "'");
    }
    if (foot == base_frame) {
      throw InputError(source_name, 0, "feet",
                       "foot frame '" + foot + "' is the base frame itself");
    }
    // Walk up from the foot to the base.
    std::vector<urdf::JointConstSharedPtr> chain;
    urdf::LinkConstSharedPtr link = model.getLink(foot);
    while (link && link->name != base_frame) {
      if (!link->parent_joint) break;
      chain.push_back(link->parent_joint);
      link = model.getLink(link->parent_joint->parent_link_name);
    }
    if (!link || link->name != base_frame) {
      throw InputError(source_name, 0, "feet",
                       "foot frame '" + foot + "' is not below the base frame '" + base_frame +
                           "' in the URDF tree");
    }
    std::reverse(chain.begin(), chain.end());
    LegChain leg;
    leg.foot = foot;
    Eigen::Isometry3d T_acc = Eigen::Isometry3d::Identity();
    for (const auto& joint : chain) {
      T_acc = T_acc * ToIsometry(joint->parent_to_joint_origin_transform);
      if (joint->type == urdf::Joint::FIXED) continue;
      if (!IsMovable(*joint)) {
        throw InputError(source_name, 0, "joint",
                         "joint '" + joint->name + "' on the chain to '" + foot + "' has type " +
                             TypeName(joint->type) +
                             "; leg chains support revolute, continuous, prismatic and fixed");
      }
      ChainJoint cj;
      cj.name = joint->name;
      cj.T_prev_joint = T_acc;
      cj.axis = Eigen::Vector3d(joint->axis.x, joint->axis.y, joint->axis.z);
      if (!(cj.axis.norm() > 1e-12) || !cj.axis.allFinite()) {
        throw InputError(source_name, 0, "joint",
                         "joint '" + joint->name + "': expected a non-zero axis");
      }
      cj.axis.normalize();
      cj.prismatic = joint->type == urdf::Joint::PRISMATIC;
      leg.joints.push_back(cj);
      leg.joint_names.push_back(cj.name);
      T_acc = Eigen::Isometry3d::Identity();
    }
    leg.T_last_foot = T_acc;
    impl->legs.push_back(std::move(leg));
  }
  impl->feet = feet;
  return RobotModel(std::move(impl));
}

const std::string& RobotModel::name() const { return impl_->name; }
const std::string& RobotModel::base_frame() const { return impl_->base; }
int RobotModel::NumLegs() const { return static_cast<int>(impl_->legs.size()); }
const std::vector<std::string>& RobotModel::FootNames() const { return impl_->feet; }

const std::vector<std::string>& RobotModel::LegJointNames(int leg) const {
  CHECK_GE(leg, 0);
  CHECK_LT(leg, NumLegs());
  return impl_->legs[leg].joint_names;
}

std::vector<std::string> RobotModel::AllLegJointNames() const {
  std::vector<std::string> out;
  std::set<std::string> seen;
  for (const LegChain& leg : impl_->legs) {
    for (const std::string& name : leg.joint_names) {
      if (seen.insert(name).second) out.push_back(name);
    }
  }
  return out;
}

void RobotModel::JointLimits(const std::string& joint, double* lower, double* upper) const {
  CHECK(lower != nullptr && upper != nullptr);
  const auto it = impl_->limits.find(joint);
  if (it == impl_->limits.end()) {
    throw InputError(impl_->source, 0, "joint",
                     "expected a movable joint of the URDF, got '" + joint + "'");
  }
  *lower = it->second.lower;
  *upper = it->second.upper;
}

bool RobotModel::HasLink(const std::string& link) const {
  return static_cast<bool>(impl_->model->getLink(link));
}

bool RobotModel::HasJoint(const std::string& joint) const {
  return static_cast<bool>(impl_->model->getJoint(joint));
}

Eigen::Isometry3d RobotModel::LinkPoseAtZero(const std::string& link,
                                             bool* moves_with_joints) const {
  if (!HasLink(link)) {
    throw InputError(impl_->source, 0, "link", "expected a link of the URDF, got '" + link + "'");
  }
  // Both through the tree root, so links that are not below B (e.g. a sensor on a parent of B)
  // work too.
  std::vector<urdf::JointConstSharedPtr> path_link, path_base;
  const Eigen::Isometry3d T_R_L = PoseInRootAtZero(*impl_->model, link, &path_link);
  const Eigen::Isometry3d T_R_B = PoseInRootAtZero(*impl_->model, impl_->base, &path_base);
  if (moves_with_joints) {
    size_t common = 0;
    while (common < path_link.size() && common < path_base.size() &&
           path_link[common] == path_base[common]) {
      ++common;
    }
    bool moves = false;
    for (size_t i = common; i < path_link.size(); ++i) moves |= IsMovable(*path_link[i]);
    for (size_t i = common; i < path_base.size(); ++i) moves |= IsMovable(*path_base[i]);
    *moves_with_joints = moves;
  }
  return T_R_B.inverse() * T_R_L;
}

namespace {

// T_B_n of the leg's last joint frame at q (the chain from B through every joint); optionally
// each joint's origin and axis in B, for the geometric Jacobian.
Eigen::Isometry3d LastJointPose(const LegChain& chain, const Eigen::VectorXd& q_leg,
                                Eigen::Matrix<double, 3, Eigen::Dynamic>* origins = nullptr,
                                Eigen::Matrix<double, 3, Eigen::Dynamic>* axes = nullptr) {
  const int n = static_cast<int>(chain.joints.size());
  CHECK_EQ(q_leg.size(), n) << "leg " << chain.foot << " has " << n << " joints";
  if (origins) origins->resize(3, n);
  if (axes) axes->resize(3, n);
  Eigen::Isometry3d T_B_k = Eigen::Isometry3d::Identity();
  for (int k = 0; k < n; ++k) {
    const ChainJoint& j = chain.joints[k];
    T_B_k = T_B_k * j.T_prev_joint;
    if (origins) origins->col(k) = T_B_k.translation();
    if (axes) axes->col(k) = T_B_k.linear() * j.axis;
    if (j.prismatic) {
      T_B_k.translate(j.axis * q_leg[k]);
    } else {
      T_B_k.rotate(Eigen::AngleAxisd(q_leg[k], j.axis));
    }
  }
  return T_B_k;
}

}  // namespace

Eigen::Vector3d RobotModel::FootPosition(int leg, const Eigen::VectorXd& q_leg,
                                         Eigen::Matrix<double, 3, Eigen::Dynamic>* J) const {
  CHECK_GE(leg, 0);
  CHECK_LT(leg, NumLegs());
  const LegChain& chain = impl_->legs[leg];
  Eigen::Matrix<double, 3, Eigen::Dynamic> origins, axes;
  const Eigen::Isometry3d T_B_n =
      J ? LastJointPose(chain, q_leg, &origins, &axes) : LastJointPose(chain, q_leg);
  const Eigen::Vector3d p_B_foot = T_B_n * chain.T_last_foot.translation();
  if (J) {
    const int n = static_cast<int>(chain.joints.size());
    J->resize(3, n);
    for (int k = 0; k < n; ++k) {
      if (chain.joints[k].prismatic) {
        J->col(k) = axes.col(k);
      } else {
        J->col(k) = axes.col(k).cross(p_B_foot - origins.col(k));
      }
    }
  }
  return p_B_foot;
}

Eigen::Matrix3d RobotModel::FootOrientation(int leg, const Eigen::VectorXd& q_leg) const {
  CHECK_GE(leg, 0);
  CHECK_LT(leg, NumLegs());
  const LegChain& chain = impl_->legs[leg];
  return (LastJointPose(chain, q_leg) * chain.T_last_foot).linear();
}

JointIndexMap RobotModel::MapJoints(const std::vector<std::string>& table_names,
                                    const std::string& source_name) const {
  std::map<std::string, int> index;
  for (int i = 0; i < static_cast<int>(table_names.size()); ++i) index.emplace(table_names[i], i);
  JointIndexMap map;
  for (const LegChain& leg : impl_->legs) {
    std::vector<int> cols;
    for (const std::string& name : leg.joint_names) {
      const auto it = index.find(name);
      if (it == index.end()) {
        throw InputError(
            source_name, 0, "q_" + name,
            "expected a column for joint '" + name + "' (on the chain to '" + leg.foot + "')");
      }
      cols.push_back(it->second);
    }
    map.leg_columns.push_back(std::move(cols));
  }
  return map;
}

Eigen::VectorXd RobotModel::LegVector(const JointIndexMap& map, int leg,
                                      const Eigen::VectorXd& row) {
  CHECK_GE(leg, 0);
  CHECK_LT(leg, static_cast<int>(map.leg_columns.size()));
  const std::vector<int>& cols = map.leg_columns[leg];
  Eigen::VectorXd out(cols.size());
  for (size_t k = 0; k < cols.size(); ++k) {
    CHECK_LT(cols[k], row.size());
    out[k] = row[cols[k]];
  }
  return out;
}

bool RobotModel::InverseKinematics(int leg, const Eigen::Vector3d& p_B_foot,
                                   const Eigen::VectorXd& q_seed, Eigen::VectorXd* q_leg,
                                   double tolerance_m, int max_iterations) const {
  CHECK(q_leg != nullptr);
  CHECK_GE(leg, 0);
  CHECK_LT(leg, NumLegs());
  const LegChain& chain = impl_->legs[leg];
  const int n = static_cast<int>(chain.joints.size());
  CHECK_EQ(q_seed.size(), n);
  Eigen::VectorXd lower(n), upper(n);
  for (int k = 0; k < n; ++k) {
    const JointLimitPair& lim = impl_->limits.at(chain.joints[k].name);
    // A limit pair with lower >= upper (absent or degenerate in the file) does not constrain IK.
    const bool limited = lim.lower < lim.upper;
    lower[k] = limited ? lim.lower : -std::numeric_limits<double>::infinity();
    upper[k] = limited ? lim.upper : std::numeric_limits<double>::infinity();
  }
  auto clamp = [&](const Eigen::VectorXd& q) { return q.cwiseMax(lower).cwiseMin(upper); };

  // Levenberg-Marquardt style damped least squares: the damping λ [m] shrinks after a step that
  // lowers the error and grows after one that does not, so the solver is robust far from the
  // solution (and near singular, stretched legs) and converges quadratically close to it.
  Eigen::VectorXd q = clamp(q_seed);
  Eigen::Matrix<double, 3, Eigen::Dynamic> J;
  Eigen::Vector3d e = p_B_foot - FootPosition(leg, q, &J);
  double err = e.norm();
  double lambda = 1e-2;
  for (int it = 0; it < max_iterations && err > tolerance_m; ++it) {
    const Eigen::Matrix3d A = J * J.transpose() + lambda * lambda * Eigen::Matrix3d::Identity();
    const Eigen::VectorXd step = J.transpose() * A.ldlt().solve(e);
    const Eigen::VectorXd q_try = clamp(q + step);
    Eigen::Matrix<double, 3, Eigen::Dynamic> J_try;
    const Eigen::Vector3d e_try = p_B_foot - FootPosition(leg, q_try, &J_try);
    if (e_try.norm() < err) {
      q = q_try;
      J = J_try;
      e = e_try;
      err = e.norm();
      lambda = std::max(lambda * 0.1, 1e-9);
    } else {
      lambda *= 10.0;
      if (lambda > 1e4) break;  // no descent direction within the limits
    }
  }
  *q_leg = q;
  return err <= tolerance_m;
}

}  // namespace vikd
