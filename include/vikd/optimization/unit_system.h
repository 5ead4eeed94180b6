// UnitSystem: a sparse symmetric positive definite system laid out in units (small dense
// blocks of coordinates), with the ordering, the matrix layout and the symbolic factorization
// cached between numeric factorizations.
//
// The window solvers (window_solver.h, incremental_window_solver.h) describe a system by the
// sizes of its units, in a base order of their choosing, and the unordered unit pairs that are
// coupled. Analyze orders the units (approximate minimum degree on the unit graph, or the base
// order), lays out the upper triangle in CSC with every coupled unit pair stored as a dense
// block, and runs the symbolic factorization. A system with the same unit sizes whose pairs are
// contained in the analyzed ones reuses all of it: absent couplings are stored zeros.
#pragma once

#include <Eigen/Core>
#include <Eigen/OrderingMethods>
#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>
#include <cstdint>
#include <vector>

#include "vikd/optimization/supernodal_cholesky.h"

namespace vikd {

class UnitSystem {
 public:
  /// `supernodal`: SupernodalCholesky (true) or Eigen's SimplicialLDLT (reference).
  explicit UnitSystem(bool supernodal = true) : use_supernodal_(supernodal) {}
  /// Chooses the factorization; drops any analysis.
  void SetSupernodal(bool supernodal) {
    use_supernodal_ = supernodal;
    analyzed_ = false;
  }

  /// Analyzes the structure: unit sizes in base order and the coupled pairs i * n + j
  /// (i < j, base indices, sorted, unique).
  void Analyze(std::vector<int> sizes, std::vector<int64_t> pairs, bool fill_reducing);
  /// Analyzes `sizes` with the union of `wanted` and the analyzed pairs when the sizes are the
  /// same and the union is at most 25 % larger (alternating patterns then converge to one
  /// superset), with `wanted` alone otherwise.
  void AnalyzeMerged(const std::vector<int>& sizes, std::vector<int64_t> wanted,
                     bool fill_reducing);

  bool analyzed() const { return analyzed_; }
  int64_t analyses() const { return analyses_; }
  const std::vector<int>& sizes() const { return sizes_; }
  int num_units() const { return static_cast<int>(sizes_.size()); }
  int dimension() const { return dimension_; }

  /// Elimination position of a base unit.
  int Position(int base_unit) const { return pos_of_base_[static_cast<size_t>(base_unit)]; }
  /// Whether the units at positions a and b (any order) have a stored block.
  bool HasPair(int pos_a, int pos_b) const;
  /// First scalar row/column of the unit at a position.
  int ColStart(int pos) const { return col_start_[static_cast<size_t>(pos)]; }
  int UnitSize(int pos) const { return unit_size_[static_cast<size_t>(pos)]; }

  /// Zeroes the matrix values.
  void SetZero();
  /// The stored block of positions (row ≤ col): column-major with OuterStride(ColumnStride).
  double* Block(int row_pos, int col_pos);
  int ColumnStride(int col_pos) const { return height_[static_cast<size_t>(col_pos)]; }
  /// Adds Aᵀ B to the block of positions (row ≤ col), A: nr × size(row), B: nr × size(col),
  /// both row-major with the given row strides.
  void AddProduct(int row_pos, int col_pos, const double* A, int stride_a, const double* B,
                  int stride_b, int nr);
  /// Adds a dense symmetric matrix over the units at positions `unit_pos`, concatenated in
  /// that order (M's size is the sum of their sizes). Every pair of them must be stored.
  void AddDense(const Eigen::MatrixXd& M, const std::vector<int>& unit_pos);

  /// Numeric factorization; false if the matrix is not positive definite (numerically).
  bool Factorize();
  /// x = A⁻¹ rhs (coordinates in elimination order). Requires a successful Factorize.
  void Solve(const Eigen::VectorXd& rhs, Eigen::VectorXd* x) const;
  int64_t FactorNonzeros() const;

 private:
  bool use_supernodal_ = true;
  std::vector<int> sizes_;      // unit sizes, base order
  std::vector<int64_t> pairs_;  // i * nu + j, i < j, base unit indices, sorted
  bool analyzed_ = false;
  int64_t analyses_ = 0;
  int dimension_ = 0;
  // Layout, indexed by elimination position unless noted.
  std::vector<int> pos_of_base_;   // base unit index -> position
  std::vector<int> col_start_;     // first scalar column of the unit at a position
  std::vector<int> unit_size_;     // size of the unit at a position
  std::vector<int> height_;        // stored rows per scalar column of a unit column
  std::vector<int64_t> base_;      // value index of the first entry of a unit column
  std::vector<int> pair_offset_;   // [row_pos * nu + col_pos] (row ≤ col): row offset in column
  Eigen::SparseMatrix<double> H_;  // upper unit pattern, full diagonal units
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>, Eigen::Upper, Eigen::NaturalOrdering<int>>
      ldlt_;
  SupernodalCholesky supernodal_;
};

}  // namespace vikd
