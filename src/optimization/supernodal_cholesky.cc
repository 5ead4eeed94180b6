#include "vikd/optimization/supernodal_cholesky.h"

#include <glog/logging.h>

#include <Eigen/Cholesky>
#include <algorithm>

namespace vikd {
namespace {

using PanelMap = Eigen::Map<Eigen::MatrixXd, 0, Eigen::OuterStride<>>;
using ConstPanelMap = Eigen::Map<const Eigen::MatrixXd, 0, Eigen::OuterStride<>>;

// Elimination tree (Liu's algorithm with path compression) from the upper triangle: parent of
// each column, −1 at a root.
std::vector<int> EliminationTree(int n, const int* outer, const int* inner) {
  std::vector<int> parent(n, -1), ancestor(n, -1);
  for (int k = 0; k < n; ++k) {
    for (int p = outer[k]; p < outer[k + 1]; ++p) {
      for (int i = inner[p]; i != -1 && i < k;) {
        const int next = ancestor[i];
        ancestor[i] = k;
        if (next == -1) {
          parent[i] = k;
          break;
        }
        i = next;
      }
    }
  }
  return parent;
}

// Row structures of L strictly below the diagonal, column by column (CSC).
struct ColumnStructures {
  std::vector<int> count;      // rows of column j below the diagonal
  std::vector<int64_t> begin;  // column j: rows[begin[j] .. begin[j + 1]), ascending
  std::vector<int> rows;
};

// Column structures of L strictly below the diagonal, flat (CSC): row k of L is the set of
// columns reached from A's entries of column k by walking up the elimination tree (CSparse's
// ereach); appending k to each of those columns, k ascending, leaves every column sorted.
// Two passes: counts, then fill.
ColumnStructures ComputeColumnStructures(int n, const int* outer, const int* inner,
                                         const std::vector<int>& parent) {
  ColumnStructures L;
  L.count.assign(n, 0);
  std::vector<int> mark(n, -1);
  auto for_each_in_row = [&](int k, auto&& visit) {
    mark[k] = k;
    for (int p = outer[k]; p < outer[k + 1]; ++p) {
      for (int i = inner[p]; i < k && mark[i] != k; i = parent[i]) {
        mark[i] = k;
        visit(i);
      }
    }
  };
  for (int k = 0; k < n; ++k) for_each_in_row(k, [&](int i) { ++L.count[i]; });
  L.begin.assign(n + 1, 0);
  for (int j = 0; j < n; ++j) L.begin[j + 1] = L.begin[j] + L.count[j];
  L.rows.resize(static_cast<size_t>(L.begin[n]));
  std::vector<int64_t> fill(L.begin.begin(), L.begin.end() - 1);
  std::fill(mark.begin(), mark.end(), -1);
  for (int k = 0; k < n; ++k) for_each_in_row(k, [&](int i) { L.rows[fill[i]++] = k; });
  return L;
}

// Fundamental supernodes, as their first columns followed by n: j + 1 joins j's supernode when
// it is j's parent, j is its only child and struct(L_j) = {j + 1} ∪ struct(L_{j+1}).
std::vector<int> FundamentalSupernodes(const std::vector<int>& parent,
                                       const std::vector<int>& count) {
  const int n = static_cast<int>(parent.size());
  std::vector<int> num_children(n, 0);
  for (int j = 0; j < n; ++j) {
    if (parent[j] >= 0) ++num_children[parent[j]];
  }
  std::vector<int> fundamental;
  for (int j = 0; j < n; ++j) {
    const bool joins =
        j > 0 && parent[j - 1] == j && num_children[j] == 1 && count[j - 1] == count[j] + 1;
    if (!joins) fundamental.push_back(j);
  }
  fundamental.push_back(n);
  return fundamental;
}

// Relaxed amalgamation (CHOLMOD's rule): merge a supernode into the next one when that one
// holds its parent and the explicit zeros this adds stay a small fraction; wider panels run
// the dense kernels closer to their peak. A window's units of 3 otherwise leave many
// width-3 supernodes. Writes the first columns of the merged supernodes, followed by n.
void AmalgamateSupernodes(const std::vector<int>& fundamental, const std::vector<int>& parent,
                          const std::vector<int>& count, std::vector<int>* first_col) {
  const int n = static_cast<int>(parent.size());
  first_col->clear();
  if (n > 0) {
    int cur_start = fundamental[0], cur_end = fundamental[1];
    for (size_t t = 1; t + 1 < fundamental.size(); ++t) {
      const int next_start = fundamental[t], next_end = fundamental[t + 1];
      const int par = parent[cur_end - 1];
      bool merge = false;
      if (par >= next_start && par < next_end) {
        int64_t zeros = 0, total = 0;
        const int64_t below = count[next_end - 1];
        for (int j = cur_start; j < next_end; ++j) {
          const int64_t h = (next_end - j) + below;
          total += h;
          zeros += h - (static_cast<int64_t>(count[j]) + 1);
        }
        const int w = next_end - cur_start;
        const double frac = static_cast<double>(zeros) / static_cast<double>(total);
        merge = w <= 4 || (w <= 16 && frac < 0.8) || (w <= 48 && frac < 0.1) || frac < 0.05;
      }
      if (merge) {
        cur_end = next_end;
      } else {
        first_col->push_back(cur_start);
        cur_start = next_start;
        cur_end = next_end;
      }
    }
    first_col->push_back(cur_start);
  }
  first_col->push_back(n);
}

}  // namespace

void SupernodalCholesky::Analyze(const Eigen::SparseMatrix<double>& A) {
  CHECK_EQ(A.rows(), A.cols());
  CHECK(A.isCompressed());
  const int n = static_cast<int>(A.cols());
  const int* outer = A.outerIndexPtr();
  const int* inner = A.innerIndexPtr();

  const std::vector<int> parent = EliminationTree(n, outer, inner);
  const ColumnStructures structure = ComputeColumnStructures(n, outer, inner, parent);
  AmalgamateSupernodes(FundamentalSupernodes(parent, structure.count), parent, structure.count,
                       &first_col_);
  LayOutPanels(structure.begin, structure.rows);
  BuildScatterMap(A);
  input_nonzeros_ = A.nonZeros();
  n_ = n;
  factorized_ = false;
  const int ns = num_supernodes();
  next_in_list_.assign(ns, -1);
  list_head_.assign(ns, -1);
  position_.assign(ns, 0);
  relative_.assign(n, -1);
}

void SupernodalCholesky::LayOutPanels(const std::vector<int64_t>& col_begin,
                                      const std::vector<int>& col_rows) {
  const int n = static_cast<int>(col_begin.size()) - 1;
  const int ns = num_supernodes();
  super_of_col_.assign(n, -1);
  row_begin_.assign(ns + 1, 0);
  panel_begin_.assign(ns + 1, 0);
  rows_.clear();
  for (int s = 0; s < ns; ++s) {
    const int c0 = first_col_[s], c1 = first_col_[s + 1];
    for (int j = c0; j < c1; ++j) super_of_col_[j] = s;
    row_begin_[s] = static_cast<int64_t>(rows_.size());
    for (int j = c0; j < c1; ++j) rows_.push_back(j);
    rows_.insert(rows_.end(), col_rows.begin() + col_begin[c1 - 1],
                 col_rows.begin() + col_begin[c1]);
    const int64_t m = static_cast<int64_t>(rows_.size()) - row_begin_[s];
    panel_begin_[s + 1] = panel_begin_[s] + m * (c1 - c0);
  }
  row_begin_[ns] = static_cast<int64_t>(rows_.size());
  values_.assign(static_cast<size_t>(panel_begin_[ns]), 0.0);
  factor_nonzeros_ = 0;
  for (int s = 0; s < ns; ++s) {
    const int64_t w = first_col_[s + 1] - first_col_[s];
    const int64_t m = row_begin_[s + 1] - row_begin_[s];
    factor_nonzeros_ += w * m - w * (w - 1) / 2;
  }
}

void SupernodalCholesky::BuildScatterMap(const Eigen::SparseMatrix<double>& A) {
  const int n = static_cast<int>(A.cols());
  const int* outer = A.outerIndexPtr();
  const int* inner = A.innerIndexPtr();
  // The stored entry A(i, k), i ≤ k, is L-panel entry (row k, column i); k's position in the
  // supernode's sorted rows by binary search.
  scatter_.assign(static_cast<size_t>(A.nonZeros()), -1);
  for (int k = 0; k < n; ++k) {
    for (int p = outer[k]; p < outer[k + 1]; ++p) {
      const int i = inner[p];
      if (i > k) continue;
      const int sn = super_of_col_[i];
      const auto first = rows_.begin() + row_begin_[sn], last = rows_.begin() + row_begin_[sn + 1];
      const auto it = std::lower_bound(first, last, k);
      CHECK(it != last && *it == k) << "pattern entry outside the symbolic structure";
      const int64_t m = row_begin_[sn + 1] - row_begin_[sn];
      scatter_[p] = panel_begin_[sn] + static_cast<int64_t>(i - first_col_[sn]) * m + (it - first);
    }
  }
}

bool SupernodalCholesky::Factorize(const Eigen::SparseMatrix<double>& A) {
  CHECK(analyzed());
  CHECK_EQ(A.nonZeros(), input_nonzeros_) << "pattern changed since Analyze";
  factorized_ = false;
  std::fill(values_.begin(), values_.end(), 0.0);
  const double* a = A.valuePtr();
  for (int64_t p = 0; p < input_nonzeros_; ++p) {
    if (scatter_[p] >= 0) values_[scatter_[p]] += a[p];
  }
  const int ns = num_supernodes();
  std::fill(list_head_.begin(), list_head_.end(), -1);
  for (int s = 0; s < ns; ++s) {
    const int c0 = first_col_[s], c1 = first_col_[s + 1], w = c1 - c0;
    const int64_t rb = row_begin_[s];
    const int m = static_cast<int>(row_begin_[s + 1] - rb);
    PanelMap F(values_.data() + panel_begin_[s], m, w, Eigen::OuterStride<>(m));
    for (int r = 0; r < m; ++r) relative_[rows_[rb + r]] = r;

    // Updates from the descendants that reach s.
    for (int d = list_head_[s]; d != -1;) {
      const int next_d = next_in_list_[d];
      const int64_t drb = row_begin_[d];
      const int dm = static_cast<int>(row_begin_[d + 1] - drb);
      const int dw = first_col_[d + 1] - first_col_[d];
      const int p = position_[d];
      int q = p;
      while (q < dm && rows_[drb + q] < c1) ++q;
      const int k = q - p;    // rows of d inside s's columns
      const int mm = dm - p;  // rows of d from s's first column on
      ConstPanelMap Ld(values_.data() + panel_begin_[d], dm, dw, Eigen::OuterStride<>(dm));
      update_.resize(static_cast<size_t>(mm) * k);
      Eigen::Map<Eigen::MatrixXd> C(update_.data(), mm, k);
      C.noalias() = Ld.middleRows(p, mm) * Ld.middleRows(p, k).transpose();
      for (int j = 0; j < k; ++j) {
        const int colj = rows_[drb + p + j] - c0;
        double* dst = F.col(colj).data();
        for (int i = j; i < mm; ++i) dst[relative_[rows_[drb + p + i]]] -= C(i, j);
      }
      // Move d on to the next supernode it reaches.
      position_[d] = q;
      if (q < dm) {
        const int t = super_of_col_[rows_[drb + q]];
        next_in_list_[d] = list_head_[t];
        list_head_[t] = d;
      }
      d = next_d;
    }

    // Dense factorization of the panel.
    Eigen::Ref<Eigen::MatrixXd> top = F.topRows(w);
    Eigen::LLT<Eigen::Ref<Eigen::MatrixXd>> llt(top);
    if (llt.info() != Eigen::Success) return false;
    if (m > w) {
      auto below = F.bottomRows(m - w);
      F.topRows(w).triangularView<Eigen::Lower>().transpose().solveInPlace<Eigen::OnTheRight>(
          below);
    }
    for (int r = 0; r < m; ++r) relative_[rows_[rb + r]] = -1;
    // Link s to the first supernode below its own columns.
    position_[s] = w;
    if (m > w) {
      const int t = super_of_col_[rows_[rb + w]];
      next_in_list_[s] = list_head_[t];
      list_head_[t] = s;
    }
  }
  factorized_ = true;
  return true;
}

void SupernodalCholesky::SolveInPlace(Eigen::VectorXd* b) const {
  CHECK(factorized_);
  CHECK_EQ(b->size(), n_);
  Eigen::VectorXd& x = *b;
  const int ns = num_supernodes();
  Eigen::VectorXd tmp;
  for (int s = 0; s < ns; ++s) {  // L y = b
    const int c0 = first_col_[s], w = first_col_[s + 1] - c0;
    const int64_t rb = row_begin_[s];
    const int m = static_cast<int>(row_begin_[s + 1] - rb);
    ConstPanelMap F(values_.data() + panel_begin_[s], m, w, Eigen::OuterStride<>(m));
    F.topRows(w).triangularView<Eigen::Lower>().solveInPlace(x.segment(c0, w));
    if (m > w) {
      tmp.noalias() = F.bottomRows(m - w) * x.segment(c0, w);
      for (int r = 0; r < m - w; ++r) x[rows_[rb + w + r]] -= tmp[r];
    }
  }
  for (int s = ns - 1; s >= 0; --s) {  // Lᵀ x = y
    const int c0 = first_col_[s], w = first_col_[s + 1] - c0;
    const int64_t rb = row_begin_[s];
    const int m = static_cast<int>(row_begin_[s + 1] - rb);
    ConstPanelMap F(values_.data() + panel_begin_[s], m, w, Eigen::OuterStride<>(m));
    if (m > w) {
      tmp.resize(m - w);
      for (int r = 0; r < m - w; ++r) tmp[r] = x[rows_[rb + w + r]];
      x.segment(c0, w).noalias() -= F.bottomRows(m - w).transpose() * tmp;
    }
    F.topRows(w).transpose().triangularView<Eigen::Upper>().solveInPlace(x.segment(c0, w));
  }
}

}  // namespace vikd
