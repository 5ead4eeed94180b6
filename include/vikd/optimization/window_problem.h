// WindowProblem: one persistent ceres::Problem for a sliding window, updated incrementally.
//
// It owns the factor bookkeeping (which residual touches which block, and of what kind) that
// marginalization needs, and it implements first-estimate Jacobians (FEJ): once a block is
// connected to a marginalization prior it gets a frozen linearization point, and every factor on
// that block evaluates its Jacobians there (residuals stay at the current estimate). This keeps
// the prior's nullspace (global position and yaw) and that of the re-linearized factors aligned,
// so the window does not gain spurious information in unobservable directions.
#pragma once

#include <ceres/ceres.h>

#include <Eigen/Core>
#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <unordered_map>
#include <vector>

#include "vikd/core/block_spec.h"
#include "vikd/factors/marginalization_prior_factor.h"

namespace vikd {

using FactorId = int64_t;

/// Wraps a cost function so that chosen blocks evaluate their Jacobians at a frozen point.
class FejCostFunction : public ceres::CostFunction {
 public:
  explicit FejCostFunction(std::unique_ptr<ceres::CostFunction> inner);
  /// Freezes the Jacobian of parameter block `index` at `x_lin` (copied). Empty clears.
  void SetLinearizationPoint(int index, const Eigen::VectorXd& x_lin);
  bool HasLinearizationPoints() const { return num_frozen_ > 0; }
  const ceres::CostFunction& inner() const { return *inner_; }

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

 private:
  std::unique_ptr<ceres::CostFunction> inner_;
  std::vector<Eigen::VectorXd> x_lin_;  // empty: not frozen
  int num_frozen_ = 0;
};

/// A parameter block as solvers see it. Slots are small integers reused after removal, so a
/// solver can index per-block scratch by slot instead of hashing pointers.
struct BlockSlot {
  double* block = nullptr;  // null: free slot
  BlockSpec spec;
  bool constant = false;
};

struct WindowFactor {
  FactorId id = -1;
  std::string type;  // "imu", "leg_odometry", "prior", "displacement", ...
  ceres::ResidualBlockId residual_id = nullptr;
  FejCostFunction* cost = nullptr;      // owned by the problem
  ceres::LossFunction* loss = nullptr;  // owned by the problem, may be null
  std::vector<double*> blocks;
  std::vector<int> block_slots;  // slot of each block (BlockSlot)
  /// Per block: tangent coordinates with possibly nonzero Jacobian columns (TangentSparsity of
  /// the cost function; all coordinates when it does not implement it).
  std::vector<uint32_t> used_tangent_masks;
};

/// Whitened linearization of one factor in tangent coordinates (WindowProblem::Linearize).
/// Storage is flat and reused between calls, so that linearizing a window allocates nothing
/// once the buffers have grown to the largest factor.
class FactorLinearization {
 public:
  using RowMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  using ConstRowMap = Eigen::Map<const RowMatrix>;

  int num_residuals() const { return num_residuals_; }
  /// Robust-corrected residual.
  Eigen::Map<const Eigen::VectorXd> r() const {
    return Eigen::Map<const Eigen::VectorXd>(r_.data(), num_residuals_);
  }
  /// Corrected Jacobian of block k: num_residuals × tangent size, row-major.
  ConstRowMap J(size_t k) const {
    return ConstRowMap(tangent_ptr_[k], num_residuals_, tangent_cols_[k]);
  }
  /// Row stride of J(k) (its number of columns).
  int cols(size_t k) const { return tangent_cols_[k]; }
  const double* data(size_t k) const { return tangent_ptr_[k]; }
  double cost = 0.0;  // ½ ρ(‖r_raw‖²), Ceres' cost of the factor

 private:
  friend class WindowProblem;
  int num_residuals_ = 0;
  std::vector<double> r_;
  std::vector<double> ambient_;  // stored-coordinate Jacobians (Euclidean blocks: also tangent)
  std::vector<double> tangent_;  // tangent Jacobians of manifold blocks
  std::vector<double*> tangent_ptr_;
  std::vector<int> tangent_cols_;
  std::vector<double*> jacobian_ptrs_;
  std::vector<const double*> parameter_ptrs_;
};

struct WindowProblemOptions {
  /// Freeze Jacobians of prior-connected blocks at their first estimate (see header comment).
  bool first_estimate_jacobians = true;
  bool IsValid(std::string* why) const;
};

class WindowProblem {
 public:
  explicit WindowProblem(const WindowProblemOptions& options = {});

  /// Adds a parameter block (no-op if present). Pose blocks get the PoseManifold.
  void AddBlock(double* block, const BlockSpec& spec);
  /// Removes a block and every factor on it.
  void RemoveBlock(double* block);
  bool HasBlock(const double* block) const;
  void SetBlockConstant(double* block, bool constant);

  /// Adds a factor; takes ownership of cost and loss. Blocks must have been added.
  FactorId AddFactor(std::unique_ptr<ceres::CostFunction> cost, ceres::LossFunction* loss,
                     const std::vector<double*>& blocks, const std::string& type);
  void RemoveFactor(FactorId id);

  /// Ids of the factors on a block.
  std::vector<FactorId> FactorsOf(const double* block) const;
  /// Number of factors on a block; 0 when the block is not in the window.
  int NumFactorsOf(const double* block) const;
  const WindowFactor& factor(FactorId id) const;
  int NumFactors() const { return static_cast<int>(factors_.size()); }
  int NumFactorsOfType(const std::string& type) const;
  /// Σ ½‖r‖² (after robust losses) per factor type at the current estimate, for diagnostics.
  std::map<std::string, double> CostByType() const;
  int NumBlocks() const { return static_cast<int>(blocks_.size()); }
  /// Every parameter block in the window (unordered).
  std::vector<double*> Blocks() const;
  /// All factors, in the order they were added (FactorId order).
  const std::map<FactorId, WindowFactor>& factors() const { return factors_; }
  bool IsConstant(const double* block) const { return blocks_.at(block).constant; }
  /// Block slots, indexed by slot (free slots have block == nullptr), and a block's slot.
  const std::vector<BlockSlot>& slots() const { return slots_; }
  int SlotOf(const double* block) const { return blocks_.at(block).slot; }

  /// Linearizes factor `f` at the current estimate, as Ceres does inside a solve: Jacobians
  /// through each block's PlusJacobian (tangent coordinates), FEJ points respected, the robust
  /// loss folded in with Ceres' corrector (√ρ' scaling plus the Triggs term when ρ'' > 0).
  /// `lin` is reused between calls to avoid allocations. Returns false on evaluation failure
  /// or non-finite output.
  bool Linearize(const WindowFactor& f, FactorLinearization* lin) const;
  /// Σ ½ρ(‖r‖²) over all factors at the current estimate (residuals only); false on failure.
  bool TotalCost(double* cost) const;

  const BlockSpec& Spec(const double* block) const;

  /// FEJ: the frozen point of a block (nullptr if none). Setting applies it to all its factors
  /// and to factors added later. No-op when first_estimate_jacobians is off.
  const Eigen::VectorXd* LinearizationPoint(const double* block) const;
  void FreezeLinearizationPoint(double* block);

  ceres::Problem& problem() { return *problem_; }
  const ceres::Problem& problem() const { return *problem_; }
  const WindowProblemOptions& options() const { return options_; }

 private:
  struct BlockInfo {
    BlockSpec spec;
    std::vector<FactorId> factors;
    Eigen::VectorXd x_lin;  // FEJ point, empty if none
    bool constant = false;
    int slot = -1;
  };
  void ApplyLinearizationPoint(WindowFactor& f);

  WindowProblemOptions options_;
  std::unique_ptr<ceres::Problem> problem_;
  std::unique_ptr<ceres::Manifold> pose_manifold_;
  std::unordered_map<const double*, BlockInfo> blocks_;
  std::map<FactorId, WindowFactor> factors_;
  std::vector<BlockSlot> slots_;
  std::vector<int> free_slots_;
  FactorId next_id_ = 0;
};

}  // namespace vikd
