#include "vikd/optimization/window_problem.h"

#include <glog/logging.h>

#include <algorithm>
#include <cmath>

#include "vikd/core/pose_manifold.h"
#include "vikd/factors/tangent_sparsity.h"

namespace vikd {

FejCostFunction::FejCostFunction(std::unique_ptr<ceres::CostFunction> inner)
    : inner_(std::move(inner)) {
  CHECK(inner_ != nullptr);
  set_num_residuals(inner_->num_residuals());
  *mutable_parameter_block_sizes() = inner_->parameter_block_sizes();
  x_lin_.resize(parameter_block_sizes().size());
}

void FejCostFunction::SetLinearizationPoint(int index, const Eigen::VectorXd& x_lin) {
  CHECK_GE(index, 0);
  CHECK_LT(index, static_cast<int>(x_lin_.size()));
  CHECK(x_lin.size() == 0 || x_lin.size() == parameter_block_sizes()[index]);
  const bool was = x_lin_[index].size() > 0;
  x_lin_[index] = x_lin;
  num_frozen_ += (x_lin.size() > 0 ? 1 : 0) - (was ? 1 : 0);
}

bool FejCostFunction::Evaluate(double const* const* parameters, double* residuals,
                               double** jacobians) const {
  if (jacobians == nullptr || num_frozen_ == 0) {
    return inner_->Evaluate(parameters, residuals, jacobians);
  }
  // Residual at the current estimate, Jacobians with the frozen blocks at their first estimate.
  // Scratch is per thread (Ceres may evaluate in parallel) and reused (no allocation per call).
  if (!inner_->Evaluate(parameters, residuals, nullptr)) return false;
  thread_local std::vector<const double*> lin;
  thread_local std::vector<double> scratch;
  const size_t n = x_lin_.size();
  lin.resize(n);
  for (size_t k = 0; k < n; ++k) lin[k] = x_lin_[k].size() > 0 ? x_lin_[k].data() : parameters[k];
  scratch.resize(static_cast<size_t>(num_residuals()));
  return inner_->Evaluate(lin.data(), scratch.data(), jacobians);
}

bool WindowProblemOptions::IsValid(std::string* /*why*/) const { return true; }

WindowProblem::WindowProblem(const WindowProblemOptions& options)
    : options_(options), pose_manifold_(std::make_unique<PoseManifold>()) {
  ceres::Problem::Options po;
  po.enable_fast_removal = true;
  po.cost_function_ownership = ceres::TAKE_OWNERSHIP;
  po.loss_function_ownership = ceres::TAKE_OWNERSHIP;
  po.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  problem_ = std::make_unique<ceres::Problem>(po);
}

void WindowProblem::AddBlock(double* block, const BlockSpec& spec) {
  if (blocks_.count(block)) return;
  std::string why;
  CHECK(spec.IsValid(&why)) << why;
  problem_->AddParameterBlock(block, spec.ambient_size);
  if (spec.manifold == BlockManifold::kPose) problem_->SetManifold(block, pose_manifold_.get());
  BlockInfo info;
  info.spec = spec;
  if (free_slots_.empty()) {
    info.slot = static_cast<int>(slots_.size());
    slots_.emplace_back();
  } else {
    info.slot = free_slots_.back();
    free_slots_.pop_back();
  }
  BlockSlot& slot = slots_[static_cast<size_t>(info.slot)];
  slot.block = block;
  slot.spec = spec;
  slot.constant = false;
  blocks_.emplace(block, std::move(info));
}

void WindowProblem::RemoveBlock(double* block) {
  auto it = blocks_.find(block);
  CHECK(it != blocks_.end()) << "unknown block";
  const std::vector<FactorId> ids = it->second.factors;
  for (FactorId id : ids) RemoveFactor(id);
  problem_->RemoveParameterBlock(block);
  slots_[static_cast<size_t>(it->second.slot)] = BlockSlot();
  free_slots_.push_back(it->second.slot);
  blocks_.erase(block);
}

bool WindowProblem::HasBlock(const double* block) const { return blocks_.count(block) > 0; }

void WindowProblem::SetBlockConstant(double* block, bool constant) {
  CHECK(HasBlock(block));
  blocks_.at(block).constant = constant;
  slots_[static_cast<size_t>(blocks_.at(block).slot)].constant = constant;
  if (constant) {
    problem_->SetParameterBlockConstant(block);
  } else {
    problem_->SetParameterBlockVariable(block);
  }
}

FactorId WindowProblem::AddFactor(std::unique_ptr<ceres::CostFunction> cost,
                                  ceres::LossFunction* loss, const std::vector<double*>& blocks,
                                  const std::string& type) {
  CHECK_EQ(cost->parameter_block_sizes().size(), blocks.size());
  for (size_t k = 0; k < blocks.size(); ++k) {
    CHECK(HasBlock(blocks[k])) << "factor '" << type << "' on a block not in the window";
    CHECK_EQ(cost->parameter_block_sizes()[k], blocks_.at(blocks[k]).spec.ambient_size);
  }
  WindowFactor f;
  f.id = next_id_++;
  f.type = type;
  auto wrapped = std::make_unique<FejCostFunction>(std::move(cost));
  f.cost = wrapped.get();
  f.loss = loss;
  f.blocks = blocks;
  for (double* b : blocks) f.block_slots.push_back(blocks_.at(b).slot);
  const auto* sparsity = dynamic_cast<const TangentSparsity*>(&f.cost->inner());
  for (size_t k = 0; k < blocks.size(); ++k) {
    const uint32_t all = AllTangentCoordinates(Spec(blocks[k]).tangent_size);
    f.used_tangent_masks.push_back(
        sparsity != nullptr ? (sparsity->UsedTangentMask(static_cast<int>(k)) & all) : all);
  }
  f.residual_id = problem_->AddResidualBlock(wrapped.release(), loss, blocks);
  for (double* b : blocks) blocks_.at(b).factors.push_back(f.id);
  ApplyLinearizationPoint(f);
  const FactorId id = f.id;
  factors_.emplace(id, std::move(f));
  return id;
}

void WindowProblem::RemoveFactor(FactorId id) {
  auto it = factors_.find(id);
  CHECK(it != factors_.end()) << "unknown factor " << id;
  problem_->RemoveResidualBlock(it->second.residual_id);
  for (double* b : it->second.blocks) {
    auto& list = blocks_.at(b).factors;
    list.erase(std::remove(list.begin(), list.end(), id), list.end());
  }
  factors_.erase(it);
}

std::vector<FactorId> WindowProblem::FactorsOf(const double* block) const {
  return blocks_.at(block).factors;
}

int WindowProblem::NumFactorsOf(const double* block) const {
  const auto it = blocks_.find(block);
  return it == blocks_.end() ? 0 : static_cast<int>(it->second.factors.size());
}

const WindowFactor& WindowProblem::factor(FactorId id) const { return factors_.at(id); }

int WindowProblem::NumFactorsOfType(const std::string& type) const {
  int n = 0;
  for (const auto& [id, f] : factors_) n += f.type == type ? 1 : 0;
  return n;
}

std::map<std::string, double> WindowProblem::CostByType() const {
  std::map<std::string, double> out;
  for (const auto& [id, f] : factors_) {
    double cost = 0.0;
    if (problem_->EvaluateResidualBlock(f.residual_id, true, &cost, nullptr, nullptr)) {
      out[f.type] += cost;
    }
  }
  return out;
}

std::vector<double*> WindowProblem::Blocks() const {
  std::vector<double*> out;
  out.reserve(blocks_.size());
  for (const auto& [b, info] : blocks_) out.push_back(const_cast<double*>(b));
  return out;
}

bool WindowProblem::Linearize(const WindowFactor& f, FactorLinearization* lin) const {
  const int nr = f.cost->num_residuals();
  const size_t nb = f.blocks.size();
  lin->num_residuals_ = nr;
  lin->r_.resize(static_cast<size_t>(nr));
  lin->jacobian_ptrs_.resize(nb);
  lin->parameter_ptrs_.resize(nb);
  lin->tangent_ptr_.resize(nb);
  lin->tangent_cols_.resize(nb);
  auto slot = [&](size_t k) -> const BlockSlot& {
    return slots_[static_cast<size_t>(f.block_slots[k])];
  };
  size_t ambient_total = 0, tangent_total = 0;
  for (size_t k = 0; k < nb; ++k) {
    const BlockSpec& spec = slot(k).spec;
    ambient_total += static_cast<size_t>(nr * spec.ambient_size);
    if (spec.manifold != BlockManifold::kEuclidean) {
      tangent_total += static_cast<size_t>(nr * spec.tangent_size);
    }
  }
  lin->ambient_.resize(ambient_total);
  lin->tangent_.resize(tangent_total);
  size_t a_off = 0, t_off = 0;
  for (size_t k = 0; k < nb; ++k) {
    lin->jacobian_ptrs_[k] = lin->ambient_.data() + a_off;
    lin->parameter_ptrs_[k] = f.blocks[k];
    a_off += static_cast<size_t>(nr * slot(k).spec.ambient_size);
  }
  double* r = lin->r_.data();
  if (!f.cost->Evaluate(lin->parameter_ptrs_.data(), r, lin->jacobian_ptrs_.data())) return false;
  // Tangent Jacobians (J · PlusJacobian); Euclidean blocks use the stored ones in place.
  for (size_t k = 0; k < nb; ++k) {
    const BlockSpec& spec = slot(k).spec;
    if (spec.manifold == BlockManifold::kEuclidean) {
      lin->tangent_ptr_[k] = lin->jacobian_ptrs_[k];
    } else {
      double* t = lin->tangent_.data() + t_off;
      t_off += static_cast<size_t>(nr * spec.tangent_size);
      if (!spec.TangentJacobian(f.blocks[k], lin->jacobian_ptrs_[k], nr, t)) return false;
      lin->tangent_ptr_[k] = t;
    }
    lin->tangent_cols_[k] = spec.tangent_size;
  }
  Eigen::Map<Eigen::VectorXd> rv(r, nr);
  auto J = [&](size_t k) {
    return Eigen::Map<FactorLinearization::RowMatrix>(lin->tangent_ptr_[k], nr,
                                                      lin->tangent_cols_[k]);
  };
  const double sq_norm = rv.squaredNorm();
  if (f.loss == nullptr) {
    lin->cost = 0.5 * sq_norm;
  } else {
    // Ceres' Corrector (internal/ceres/corrector.cc): J ← √ρ' (I − α r rᵀ/‖r‖²) J and
    // r ← √ρ'/(1 − α) r with α = 1 − √(1 + 2‖r‖²ρ''/ρ') when ρ'' > 0, else α = 0.
    double rho[3];
    f.loss->Evaluate(sq_norm, rho);
    lin->cost = 0.5 * rho[0];
    const double sqrt_rho1 = std::sqrt(std::max(rho[1], 0.0));
    if (sq_norm == 0.0 || rho[2] <= 0.0 || rho[1] <= 0.0) {
      for (size_t k = 0; k < nb; ++k) J(k) *= sqrt_rho1;
      rv *= sqrt_rho1;
    } else {
      const double alpha = 1.0 - std::sqrt(1.0 + 2.0 * sq_norm * rho[2] / rho[1]);
      const double alpha_sq_norm = alpha / sq_norm;
      for (size_t k = 0; k < nb; ++k) {
        auto Jk = J(k);
        const Eigen::RowVectorXd rTJ = rv.transpose() * Jk;
        Jk = sqrt_rho1 * (Jk - alpha_sq_norm * rv * rTJ);
      }
      rv *= sqrt_rho1 / (1.0 - alpha);
    }
  }
  if (!rv.allFinite() || !std::isfinite(lin->cost)) return false;
  for (size_t k = 0; k < nb; ++k) {
    if (!J(k).allFinite()) return false;
  }
  return true;
}

bool WindowProblem::TotalCost(double* cost) const {
  double total = 0.0;
  std::vector<double> r;
  std::vector<const double*> params;
  for (const auto& [id, f] : factors_) {
    r.resize(static_cast<size_t>(f.cost->num_residuals()));
    params.assign(f.blocks.begin(), f.blocks.end());
    if (!f.cost->Evaluate(params.data(), r.data(), nullptr)) return false;
    double sq = 0.0;
    for (double v : r) sq += v * v;
    if (f.loss != nullptr) {
      double rho[3];
      f.loss->Evaluate(sq, rho);
      sq = rho[0];
    }
    total += 0.5 * sq;
  }
  if (!std::isfinite(total)) return false;
  *cost = total;
  return true;
}

const BlockSpec& WindowProblem::Spec(const double* block) const { return blocks_.at(block).spec; }

const Eigen::VectorXd* WindowProblem::LinearizationPoint(const double* block) const {
  const BlockInfo& b = blocks_.at(block);
  return b.x_lin.size() > 0 ? &b.x_lin : nullptr;
}

void WindowProblem::FreezeLinearizationPoint(double* block) {
  BlockInfo& b = blocks_.at(block);
  if (!options_.first_estimate_jacobians || b.x_lin.size() > 0) return;
  b.x_lin = Eigen::Map<const Eigen::VectorXd>(block, b.spec.ambient_size);
  for (FactorId id : b.factors) ApplyLinearizationPoint(factors_.at(id));
}

void WindowProblem::ApplyLinearizationPoint(WindowFactor& f) {
  if (!options_.first_estimate_jacobians || f.type == "prior" || f.type == "init_prior") return;
  for (size_t k = 0; k < f.blocks.size(); ++k) {
    const BlockInfo& b = blocks_.at(f.blocks[k]);
    if (b.x_lin.size() > 0) f.cost->SetLinearizationPoint(static_cast<int>(k), b.x_lin);
  }
}

}  // namespace vikd
