#include "vikd/estimation/node_window.h"

#include <glog/logging.h>

#include <algorithm>
#include <cstdlib>

namespace vikd {

std::vector<NodeBlock> Node::Blocks() const {
  double* data[kMaxBlocks];
  CHECK(has_leg_bias || !has_leg_scale) << "a leg scale needs the leg bias block";
  const int count = BlockData(data);
  const BlockSpec specs[kMaxBlocks] = {BlockSpec::Pose(), BlockSpec::Euclidean(3),
                                       BlockSpec::Euclidean(6), BlockSpec::Euclidean(3),
                                       BlockSpec::Euclidean(1)};
  std::vector<NodeBlock> blocks;
  blocks.reserve(static_cast<size_t>(count));
  for (int k = 0; k < count; ++k) blocks.push_back({data[k], specs[k]});
  return blocks;
}

int Node::BlockData(double* out[kMaxBlocks]) const {
  Node& self = const_cast<Node&>(*this);
  out[0] = self.pose;
  out[1] = self.velocity;
  out[2] = self.imu_bias;
  out[3] = self.leg_bias;
  out[4] = self.leg_scale;
  return has_leg_bias ? (has_leg_scale ? 5 : 4) : 3;
}

NavState Node::State() const {
  NavState s;
  s.t_ns = t_ns;
  s.p_W_I = Eigen::Vector3d(pose[0], pose[1], pose[2]);
  s.q_W_I = Eigen::Quaterniond(pose[6], pose[3], pose[4], pose[5]).normalized();
  s.v_W_I = Eigen::Vector3d(velocity[0], velocity[1], velocity[2]);
  s.b_a = Eigen::Vector3d(imu_bias[0], imu_bias[1], imu_bias[2]);
  s.b_g = Eigen::Vector3d(imu_bias[3], imu_bias[4], imu_bias[5]);
  s.b_v = Eigen::Vector3d(leg_bias[0], leg_bias[1], leg_bias[2]);
  s.s_v = leg_scale[0];
  return s;
}

void Node::SetState(const NavState& s) {
  const Eigen::Quaterniond q = s.q_W_I.normalized();
  for (int i = 0; i < 3; ++i) {
    pose[i] = s.p_W_I[i];
    velocity[i] = s.v_W_I[i];
    imu_bias[i] = s.b_a[i];
    imu_bias[3 + i] = s.b_g[i];
    leg_bias[i] = s.b_v[i];
  }
  leg_scale[0] = s.s_v;
  pose[3] = q.x();
  pose[4] = q.y();
  pose[5] = q.z();
  pose[6] = q.w();
}

Node& NodeWindow::Add(Timestamp t_ns) {
  CHECK(nodes_.empty() || t_ns > nodes_.back()->t_ns) << "nodes must be added in time order";
  nodes_.push_back(std::make_unique<Node>());
  nodes_.back()->t_ns = t_ns;
  nodes_.back()->index = next_index_++;
  return *nodes_.back();
}

void NodeWindow::PopFront() {
  CHECK(!nodes_.empty());
  nodes_.pop_front();
}

void NodeWindow::Clear() { nodes_.clear(); }

Node* NodeWindow::Find(Timestamp t_ns, Timestamp tolerance_ns) {
  // Nodes are sorted by time: binary search.
  auto it =
      std::lower_bound(nodes_.begin(), nodes_.end(), t_ns - tolerance_ns,
                       [](const std::unique_ptr<Node>& n, Timestamp t) { return n->t_ns < t; });
  if (it == nodes_.end() || std::llabs((*it)->t_ns - t_ns) > tolerance_ns) return nullptr;
  return it->get();
}

}  // namespace vikd
