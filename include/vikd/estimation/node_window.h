// NodeWindow: bookkeeping of the nodes in the sliding window (no Ceres, no solving).
//
// A node owns its Ceres parameter blocks (docs/conventions.md): pose[7] = (p_W_I, q_W_I),
// velocity[3] = v_W_I, imu_bias[6] = (b_a, b_g), leg_bias[3] = b_v, leg_scale[1] = s_v. Nodes live
// in stable heap storage so their block addresses stay valid while the window slides.
#pragma once

#include <deque>
#include <memory>
#include <vector>

#include "vikd/core/block_spec.h"
#include "vikd/core/types.h"

namespace vikd {

/// One parameter block of a node: its storage and its description.
struct NodeBlock {
  double* data = nullptr;
  BlockSpec spec;
};

struct Node {
  int64_t index = 0;  // running index since the (re-)start
  Timestamp t_ns = 0;
  double pose[7] = {0, 0, 0, 0, 0, 0, 1};
  double velocity[3] = {0, 0, 0};
  double imu_bias[6] = {0, 0, 0, 0, 0, 0};
  double leg_bias[3] = {0, 0, 0};
  /// Whether leg_bias is a block of the problem (the estimator uses leg odometry).
  bool has_leg_bias = true;
  double leg_scale[1] = {0};
  /// Whether leg_scale is a block (SmootherOptions::estimate_leg_scale); needs has_leg_bias.
  bool has_leg_scale = false;

  /// The node's blocks, in the fixed order pose, velocity, imu_bias[, leg_bias[, leg_scale]]: the
  /// one list that adding, priors, ordering, divergence checks and marginalization all use. The
  /// pointers are mutable even from a const Node because the problem changes the values through
  /// them.
  std::vector<NodeBlock> Blocks() const;
  /// The storage of the same blocks in the same order, without allocating (the solver asks for
  /// it every update); returns how many.
  static constexpr int kMaxBlocks = 5;
  int BlockData(double* out[kMaxBlocks]) const;
  NavState State() const;
  void SetState(const NavState& s);
};

class NodeWindow {
 public:
  Node& Add(Timestamp t_ns);
  void PopFront();
  void Clear();
  bool empty() const { return nodes_.empty(); }
  int size() const { return static_cast<int>(nodes_.size()); }
  Node& front() { return *nodes_.front(); }
  Node& back() { return *nodes_.back(); }
  const Node& back() const { return *nodes_.back(); }
  Node& at(int i) { return *nodes_.at(static_cast<size_t>(i)); }
  const Node& at(int i) const { return *nodes_.at(static_cast<size_t>(i)); }
  /// The node whose time is within `tolerance_ns` of t, or nullptr.
  Node* Find(Timestamp t_ns, Timestamp tolerance_ns);

 private:
  std::deque<std::unique_ptr<Node>> nodes_;
  int64_t next_index_ = 0;
};

}  // namespace vikd
