#include "vikd/optimization/unit_system.h"

#include <glog/logging.h>

#include <algorithm>
#include <iterator>

namespace vikd {

void UnitSystem::Analyze(std::vector<int> sizes, std::vector<int64_t> pairs, bool fill_reducing) {
  sizes_ = std::move(sizes);
  pairs_ = std::move(pairs);
  const int nu = static_cast<int>(sizes_.size());
  // Elimination order of the units.
  std::vector<int> base_at(nu);
  for (int i = 0; i < nu; ++i) base_at[i] = i;
  if (fill_reducing && nu > 2) {
    std::vector<Eigen::Triplet<int>> t;
    t.reserve(2 * pairs_.size() + nu);
    for (int i = 0; i < nu; ++i) t.emplace_back(i, i, 1);
    for (int64_t p : pairs_) {
      const int i = static_cast<int>(p / nu), j = static_cast<int>(p % nu);
      t.emplace_back(i, j, 1);
      t.emplace_back(j, i, 1);
    }
    Eigen::SparseMatrix<int> pattern(nu, nu);
    pattern.setFromTriplets(t.begin(), t.end());
    Eigen::PermutationMatrix<Eigen::Dynamic, Eigen::Dynamic, int> perm;
    Eigen::AMDOrdering<int> amd;
    amd(pattern, perm);
    // Eigen's orderings return P⁻¹ as SimplicialCholesky applies them (A → P A Pᵀ with
    // P = perm⁻¹): perm.indices()[k] is the unit eliminated k-th.
    for (int k = 0; k < nu; ++k) base_at[k] = perm.indices()[k];
  }
  pos_of_base_.assign(nu, -1);
  for (int k = 0; k < nu; ++k) pos_of_base_[base_at[k]] = k;
  unit_size_.resize(nu);
  col_start_.resize(nu + 1);
  col_start_[0] = 0;
  for (int k = 0; k < nu; ++k) {
    unit_size_[k] = sizes_[base_at[k]];
    col_start_[k + 1] = col_start_[k] + unit_size_[k];
  }
  dimension_ = col_start_[nu];

  // Row units of each unit column (upper triangle incl. the diagonal), ascending.
  std::vector<std::vector<int>> rows(nu);
  for (int k = 0; k < nu; ++k) rows[k].push_back(k);
  for (int64_t p : pairs_) {
    int a = pos_of_base_[p / nu], b = pos_of_base_[p % nu];
    if (a > b) std::swap(a, b);
    rows[b].push_back(a);
  }
  pair_offset_.assign(static_cast<size_t>(nu) * nu, -1);
  height_.resize(nu);
  base_.resize(nu);
  int64_t nnz = 0;
  for (int c = 0; c < nu; ++c) {
    std::vector<int>& r = rows[c];
    std::sort(r.begin(), r.end());
    r.erase(std::unique(r.begin(), r.end()), r.end());
    int h = 0;
    for (int ru : r) {
      pair_offset_[static_cast<size_t>(ru) * nu + c] = h;
      h += unit_size_[ru];
    }
    height_[c] = h;
    base_[c] = nnz;
    nnz += static_cast<int64_t>(h) * unit_size_[c];
  }
  // The CSC arrays directly: column j of unit c holds the rows of its row units in order.
  H_.resize(dimension_, dimension_);
  H_.resizeNonZeros(nnz);
  int* outer = H_.outerIndexPtr();
  int* inner = H_.innerIndexPtr();
  for (int c = 0; c < nu; ++c) {
    for (int j = 0; j < unit_size_[c]; ++j) {
      int64_t idx = base_[c] + static_cast<int64_t>(j) * height_[c];
      outer[col_start_[c] + j] = static_cast<int>(idx);
      for (int ru : rows[c]) {
        for (int i = 0; i < unit_size_[ru]; ++i) inner[idx++] = col_start_[ru] + i;
      }
    }
  }
  outer[dimension_] = static_cast<int>(nnz);
  std::fill(H_.valuePtr(), H_.valuePtr() + nnz, 0.0);
  if (use_supernodal_) {
    supernodal_.Analyze(H_);
  } else {
    ldlt_.analyzePattern(H_);
  }
  analyzed_ = true;
  ++analyses_;
}

void UnitSystem::AnalyzeMerged(const std::vector<int>& sizes, std::vector<int64_t> wanted,
                               bool fill_reducing) {
  if (analyzed_ && sizes == sizes_) {
    std::vector<int64_t> merged;
    std::set_union(pairs_.begin(), pairs_.end(), wanted.begin(), wanted.end(),
                   std::back_inserter(merged));
    if (merged.size() <= wanted.size() + wanted.size() / 4) wanted = std::move(merged);
  }
  Analyze(sizes, std::move(wanted), fill_reducing);
}

bool UnitSystem::HasPair(int pos_a, int pos_b) const {
  const size_t nu = sizes_.size();
  const size_t key = static_cast<size_t>(std::min(pos_a, pos_b)) * nu + std::max(pos_a, pos_b);
  return pair_offset_[key] >= 0;
}

void UnitSystem::SetZero() { std::fill(H_.valuePtr(), H_.valuePtr() + H_.nonZeros(), 0.0); }

double* UnitSystem::Block(int row_pos, int col_pos) {
  const size_t nu = sizes_.size();
  const int off = pair_offset_[static_cast<size_t>(row_pos) * nu + col_pos];
  DCHECK_GE(off, 0);
  return H_.valuePtr() + base_[static_cast<size_t>(col_pos)] + off;
}

void UnitSystem::AddProduct(int row_pos, int col_pos, const double* A, int stride_a,
                            const double* B, int stride_b, int nr) {
  const int sa = unit_size_[static_cast<size_t>(row_pos)];
  const int sb = unit_size_[static_cast<size_t>(col_pos)];
  double* dst = Block(row_pos, col_pos);
  const int ld = height_[static_cast<size_t>(col_pos)];
  if (sa == 3 && sb == 3) {
    using J3 = Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>, 0,
                          Eigen::OuterStride<>>;
    using H3 = Eigen::Map<Eigen::Matrix3d, 0, Eigen::OuterStride<>>;
    const J3 Am(A, nr, 3, Eigen::OuterStride<>(stride_a));
    const J3 Bm(B, nr, 3, Eigen::OuterStride<>(stride_b));
    H3(dst, 3, 3, Eigen::OuterStride<>(ld)).noalias() += Am.transpose().lazyProduct(Bm);
    return;
  }
  using JX =
      Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>, 0,
                 Eigen::OuterStride<>>;
  const JX Am(A, nr, sa, Eigen::OuterStride<>(stride_a));
  const JX Bm(B, nr, sb, Eigen::OuterStride<>(stride_b));
  Eigen::Map<Eigen::MatrixXd, 0, Eigen::OuterStride<>> blk(dst, sa, sb, Eigen::OuterStride<>(ld));
  blk.noalias() += Am.transpose() * Bm;
}

void UnitSystem::AddDense(const Eigen::MatrixXd& M, const std::vector<int>& unit_pos) {
  const size_t n = unit_pos.size();
  std::vector<int> off(n + 1, 0);
  for (size_t a = 0; a < n; ++a) off[a + 1] = off[a] + UnitSize(unit_pos[a]);
  CHECK_EQ(off[n], M.rows());
  for (size_t a = 0; a < n; ++a) {
    for (size_t b = 0; b < n; ++b) {
      const int pa = unit_pos[a], pb = unit_pos[b];
      if (pa > pb) continue;  // upper triangle: row position ≤ column position
      CHECK(HasPair(pa, pb) || pa == pb) << "dense block outside the analyzed pattern";
      const int sa = UnitSize(pa), sb = UnitSize(pb);
      Eigen::Map<Eigen::MatrixXd, 0, Eigen::OuterStride<>> blk(Block(pa, pb), sa, sb,
                                                               Eigen::OuterStride<>(height_[pb]));
      blk += M.block(off[a], off[b], sa, sb);
    }
  }
}

bool UnitSystem::Factorize() {
  if (use_supernodal_) return supernodal_.Factorize(H_);
  ldlt_.factorize(H_);
  return ldlt_.info() == Eigen::Success && ldlt_.vectorD().minCoeff() > 0.0;
}

void UnitSystem::Solve(const Eigen::VectorXd& rhs, Eigen::VectorXd* x) const {
  if (use_supernodal_) {
    *x = rhs;
    supernodal_.SolveInPlace(x);
  } else {
    *x = ldlt_.solve(rhs);
  }
}

int64_t UnitSystem::FactorNonzeros() const {
  return use_supernodal_ ? supernodal_.factor_nonzeros()
                         : ldlt_.matrixL().nestedExpression().nonZeros() + H_.rows();
}

}  // namespace vikd
