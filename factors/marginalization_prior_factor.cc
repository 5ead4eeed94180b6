#include "vikd/factors/marginalization_prior_factor.h"

#include <glog/logging.h>

#include <string>

namespace vikd {

MarginalizationPriorFactor::MarginalizationPriorFactor(std::vector<PriorBlock> blocks,
                                                       Eigen::MatrixXd J0, Eigen::VectorXd r0)
    : blocks_(std::move(blocks)), J0_(std::move(J0)), r0_(std::move(r0)) {
  int offset = 0;
  for (const PriorBlock& b : blocks_) {
    std::string why;
    CHECK(b.spec.IsValid(&why)) << why;
    CHECK_EQ(b.x0.size(), b.spec.ambient_size);
    tangent_offsets_.push_back(offset);
    offset += b.spec.tangent_size;
    mutable_parameter_block_sizes()->push_back(b.spec.ambient_size);
  }
  CHECK_EQ(J0_.cols(), offset);
  CHECK_EQ(J0_.rows(), r0_.size());
  CHECK_GT(J0_.rows(), 0);
  for (size_t k = 0; k < blocks_.size(); ++k) {
    CHECK_LE(blocks_[k].spec.tangent_size, 32);
    uint32_t mask = 0;
    for (int c = 0; c < blocks_[k].spec.tangent_size; ++c) {
      if (!J0_.col(tangent_offsets_[k] + c).isZero(0.0)) mask |= 1u << c;
    }
    used_masks_.push_back(mask);
  }
  set_num_residuals(static_cast<int>(J0_.rows()));
}

bool MarginalizationPriorFactor::BlockMinus(const PriorBlock& block, const double* x, double* delta,
                                            double* jacobian_row_major) {
  return block.spec.Minus(x, block.x0.data(), delta, jacobian_row_major);
}

bool MarginalizationPriorFactor::Evaluate(double const* const* parameters, double* residuals,
                                          double** jacobians) const {
  const int n_tangent = static_cast<int>(J0_.cols());
  Eigen::VectorXd delta(n_tangent);
  std::vector<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> dminus(
      blocks_.size());
  for (size_t k = 0; k < blocks_.size(); ++k) {
    const PriorBlock& b = blocks_[k];
    double* jac = nullptr;
    if (jacobians != nullptr && jacobians[k] != nullptr) {
      dminus[k].resize(b.spec.tangent_size, b.spec.ambient_size);
      jac = dminus[k].data();
    }
    if (!BlockMinus(b, parameters[k], delta.data() + tangent_offsets_[k], jac)) return false;
  }
  Eigen::Map<Eigen::VectorXd> r(residuals, num_residuals());
  r = r0_ + J0_ * delta;
  if (!r.allFinite()) return false;
  if (jacobians == nullptr) return true;
  for (size_t k = 0; k < blocks_.size(); ++k) {
    if (jacobians[k] == nullptr) continue;
    const PriorBlock& b = blocks_[k];
    Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> J(
        jacobians[k], num_residuals(), b.spec.ambient_size);
    J = J0_.middleCols(tangent_offsets_[k], b.spec.tangent_size) * dminus[k];
  }
  return true;
}

}  // namespace vikd
