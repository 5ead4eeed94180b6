// MarginalizationPriorFactor: the Gaussian prior left behind by marginalized states.
//
//   r(x) = r0 + J0 · [Minus(x_1, x0_1); …; Minus(x_n, x0_n)]
//
// x0 is the linearization point of the kept blocks at marginalization time (their first
// estimates), Minus the block's BlockSpec::Minus (PoseManifold for poses, subtraction for
// Euclidean blocks). The Jacobian w.r.t. the stored coordinates of block k is
// J0[:, k] · ∂Minus(x_k, x0_k)/∂x_k, exact at any x (not only at x0), so the factor stays
// correct when the solver moves the kept blocks away from x0. A column of J0 that is exactly
// zero stays exactly zero in the stored-coordinate Jacobian (∂Minus/∂x is block diagonal in
// position and rotation), which UsedTangentMask reports.
#pragma once

#include <ceres/cost_function.h>

#include <Eigen/Core>
#include <vector>

#include "vikd/core/block_spec.h"
#include "vikd/factors/tangent_sparsity.h"

namespace vikd {

struct PriorBlock {
  BlockSpec spec;
  Eigen::VectorXd x0;  // linearization point, stored coordinates
};

class MarginalizationPriorFactor : public ceres::CostFunction, public TangentSparsity {
 public:
  /// J0: m x Σ tangent sizes, r0: m. Blocks in the order of the parameter blocks passed to Ceres.
  MarginalizationPriorFactor(std::vector<PriorBlock> blocks, Eigen::MatrixXd J0,
                             Eigen::VectorXd r0);

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

  /// Coordinates whose column of J0 is not exactly zero (the Marginalizer leaves exact zeros
  /// where no marginalized factor reached a coordinate).
  uint32_t UsedTangentMask(int block) const override { return used_masks_.at(block); }

  const std::vector<PriorBlock>& blocks() const { return blocks_; }
  const Eigen::MatrixXd& J0() const { return J0_; }
  const Eigen::VectorXd& r0() const { return r0_; }

  /// Minus(x, x0) for one block, and optionally its Jacobian (tangent x ambient, row-major).
  static bool BlockMinus(const PriorBlock& block, const double* x, double* delta,
                         double* jacobian_row_major);

 private:
  std::vector<PriorBlock> blocks_;
  std::vector<int> tangent_offsets_;
  std::vector<uint32_t> used_masks_;
  Eigen::MatrixXd J0_;
  Eigen::VectorXd r0_;
};

}  // namespace vikd
