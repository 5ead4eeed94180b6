// SupernodalCholesky: sparse LLᵀ whose symbolic analysis is kept between numeric factorizations.
//
// The window Hessian of the smoother has the same pattern from one update to the next, so
// GaussNewtonWindowSolver analyzes it once and then only refactors. A simplicial factorization
// (Eigen's SimplicialLDLT) does one indexed multiply-add per nonzero pair, about 2.8 G/s on
// this machine. Columns of L with the same row structure (supernodes; a window's units of 3
// and its band give many of width 6–20) can instead be factored with dense kernels at 5–9 G/s,
// which matters once skip factors make the factorization dominate (FG-IKD, docs/RESULTS.md).
//
// Algorithm: left-looking supernodal Cholesky (as in CHOLMOD). Symbolic: elimination tree,
// column structures, fundamental supernodes, and a map from the input's stored entries into the
// supernode panels. Numeric, per supernode s in order: scatter A's columns into s's dense panel
// (rows R_s × columns of s), subtract the updates L_d[R_d ≥ c0] · L_d[rows in s]ᵀ of every
// descendant d that reaches s (linked lists advance each d to the next supernode it reaches),
// then factor the diagonal block (dense LLᵀ) and solve for the rows below it.
//
// Input: the upper triangle of a symmetric matrix in CSC (column j holds rows i ≤ j; stored
// entries below the diagonal are ignored), in the elimination order (no permutation here).
#pragma once

#include <Eigen/Core>
#include <Eigen/SparseCore>
#include <cstdint>
#include <vector>

namespace vikd {

class SupernodalCholesky {
 public:
  /// Symbolic analysis of A's pattern. Values are not read.
  void Analyze(const Eigen::SparseMatrix<double>& A);
  /// Numeric LLᵀ of A, which must have the analyzed pattern. False if A is not positive
  /// definite (numerically).
  bool Factorize(const Eigen::SparseMatrix<double>& A);
  /// Solves A x = b in place. Requires a successful Factorize.
  void SolveInPlace(Eigen::VectorXd* b) const;

  bool analyzed() const { return n_ >= 0; }
  int64_t factor_nonzeros() const { return factor_nonzeros_; }  // lower triangle incl. diagonal
  int num_supernodes() const { return static_cast<int>(first_col_.size()) - 1; }

 private:
  // Analyze, once first_col_ is set: rows_, row_begin_, panel_begin_, super_of_col_, values_
  // and factor_nonzeros_ from the column structures of L (CSC, strictly below the diagonal).
  void LayOutPanels(const std::vector<int64_t>& col_begin, const std::vector<int>& col_rows);
  // Analyze, once the panels are laid out: scatter_, A's stored entries into the panels.
  void BuildScatterMap(const Eigen::SparseMatrix<double>& A);

  int n_ = -1;
  int64_t input_nonzeros_ = 0;
  // Supernode s: columns [first_col_[s], first_col_[s+1]), rows rows_[row_begin_[s] ..
  // row_begin_[s+1]) ascending (its own columns first), panel at values_[panel_begin_[s]],
  // column-major with leading dimension = number of rows.
  std::vector<int> first_col_;
  std::vector<int64_t> row_begin_;
  std::vector<int> rows_;
  std::vector<int64_t> panel_begin_;
  std::vector<int> super_of_col_;
  std::vector<int64_t> scatter_;  // per stored input entry: index into values_, −1 if ignored
  std::vector<double> values_;
  int64_t factor_nonzeros_ = 0;
  bool factorized_ = false;
  // Numeric scratch.
  std::vector<int> next_in_list_, list_head_, position_, relative_;
  std::vector<double> update_;
};

}  // namespace vikd
