#include "vikd/optimization/marginalizer.h"

#include <glog/logging.h>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <set>
#include <unordered_map>

namespace vikd {
namespace {

// Symmetric pseudo-inverse with a relative eigenvalue threshold.
Eigen::MatrixXd PseudoInverse(const Eigen::MatrixXd& A, double rel_threshold) {
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(0.5 * (A + A.transpose()));
  const Eigen::VectorXd& l = es.eigenvalues();
  const double lmax = std::max(l.maxCoeff(), 0.0);
  Eigen::VectorXd inv = Eigen::VectorXd::Zero(l.size());
  for (int i = 0; i < l.size(); ++i) {
    if (l[i] > rel_threshold * lmax && l[i] > 0) inv[i] = 1.0 / l[i];
  }
  return es.eigenvectors() * inv.asDiagonal() * es.eigenvectors().transpose();
}

// H* = H_kk − H_km H_mm⁻¹ H_mk and g* through a Cholesky factor of H_mm; false when H_mm is not
// positive definite. A batch of leaving nodes makes H_mm large, where this is several times
// cheaper than the eigenvalue pseudo-inverse.
bool SchurByCholesky(const Eigen::MatrixXd& H, const Eigen::VectorXd& g, int n_m, int n_k,
                     Eigen::MatrixXd* H_star, Eigen::VectorXd* g_star) {
  const Eigen::LLT<Eigen::MatrixXd> llt(H.topLeftCorner(n_m, n_m));
  if (llt.info() != Eigen::Success) return false;
  Eigen::MatrixXd X = H.topRightCorner(n_m, n_k);  // L⁻¹ H_mk
  llt.matrixL().solveInPlace(X);
  Eigen::VectorXd y = g.head(n_m);
  llt.matrixL().solveInPlace(y);
  *H_star = H.bottomRightCorner(n_k, n_k);
  H_star->noalias() -= X.transpose() * X;
  *g_star = g.tail(n_k);
  g_star->noalias() -= X.transpose() * y;
  return H_star->allFinite() && g_star->allFinite();
}

}  // namespace

bool MarginalizationOptions::IsValid(std::string* why) const {
  if (!(relative_eigenvalue_threshold > 0 && relative_eigenvalue_threshold < 1)) {
    if (why) *why = "relative_eigenvalue_threshold must be in (0, 1)";
    return false;
  }
  if (!(absolute_eigenvalue_threshold >= 0)) {
    if (why) *why = "absolute_eigenvalue_threshold must be >= 0";
    return false;
  }
  return true;
}

bool Marginalizer::CholeskySquareRoot(const Eigen::MatrixXd& H, const Eigen::VectorXd& g,
                                      const std::vector<int>& active, int n_k, Eigen::MatrixXd* J0,
                                      Eigen::VectorXd* r) const {
  if (!options_.cholesky_fast_path) return false;
  const Eigen::LLT<Eigen::MatrixXd> llt(H);
  if (llt.info() != Eigen::Success) return false;
  const int n = static_cast<int>(H.rows());
  if (options_.cholesky_without_rank_check) {
    const Eigen::MatrixXd Lt = llt.matrixU();
    *J0 = Eigen::MatrixXd::Zero(n, n_k);
    for (int a = 0; a < n; ++a) J0->col(active[a]) = Lt.col(a);
    *r = llt.matrixL().solve(g);
    return J0->allFinite() && r->allFinite();
  }
  const Eigen::MatrixXd L_inv =
      llt.matrixL().solve(Eigen::MatrixXd::Identity(n, n));  // lower triangular
  // λ_min ≥ 1 / trace(H⁻¹) = 1 / ‖L⁻¹‖²_F, λ_max ≤ max_i Σ_j |H_ij| (Gershgorin).
  const double lambda_lower = 1.0 / L_inv.squaredNorm();
  const double lambda_upper = H.cwiseAbs().rowwise().sum().maxCoeff();
  if (!(lambda_lower > options_.relative_eigenvalue_threshold * lambda_upper &&
        lambda_lower > options_.absolute_eigenvalue_threshold)) {
    return false;
  }
  // J0 = Lᵀ: J0ᵀ J0 = L Lᵀ = H; r = L⁻¹ g: J0ᵀ r = g.
  const Eigen::MatrixXd Lt = llt.matrixU();
  *J0 = Eigen::MatrixXd::Zero(n, n_k);
  for (int a = 0; a < n; ++a) J0->col(active[a]) = Lt.col(a);
  *r = L_inv * g;
  return true;
}

Marginalizer::Marginalizer(const MarginalizationOptions& options) : options_(options) {
  std::string why;
  CHECK(options_.IsValid(&why)) << why;
}

// The factors touching the leaving blocks, the kept blocks they reach (first-seen order), and
// the tangent layout: leaving blocks first, then kept.
void Marginalizer::Layout(const WindowProblem& window, const std::vector<double*>& leaving,
                          MarginalizationLayout* L) {
  const std::set<double*> leaving_set(leaving.begin(), leaving.end());
  std::set<FactorId> factor_ids;
  for (double* b : leaving) {
    for (FactorId id : window.FactorsOf(b)) factor_ids.insert(id);
  }
  L->factor_ids.assign(factor_ids.begin(), factor_ids.end());
  for (FactorId id : L->factor_ids) {
    for (double* b : window.factor(id).blocks) {
      if (!leaving_set.count(b) && std::find(L->kept.begin(), L->kept.end(), b) == L->kept.end()) {
        L->kept.push_back(b);
      }
    }
  }
  for (double* b : leaving) {
    L->offset[b] = L->n_m;
    L->n_m += window.Spec(b).tangent_size;
  }
  for (double* b : L->kept) {
    L->offset[b] = L->n_m + L->n_k;
    L->n_k += window.Spec(b).tangent_size;
  }
}

// H = Σ JᵀJ and g = Σ Jᵀr over the layout's factors, each from `source` when given, else
// linearized at the current estimate. The columns that are not identically zero (a prior's J0
// has many zero ones) are gathered into one dense matrix, so that JᵀJ is a single product
// instead of one per block pair.
bool Marginalizer::NormalEquations(const WindowProblem& window, const MarginalizationLayout& L,
                                   const LinearizationSource* source, Eigen::MatrixXd* H,
                                   Eigen::VectorXd* g) {
  const int n = L.n_m + L.n_k;
  *H = Eigen::MatrixXd::Zero(n, n);
  *g = Eigen::VectorXd::Zero(n);
  Eigen::MatrixXd Jc;
  std::vector<int> cols;                        // H coordinate of each gathered column
  std::vector<std::pair<size_t, int>> sources;  // (block, column) it came from
  auto accumulate = [&](const WindowFactor& f, const auto& r, const auto& J) {
    cols.clear();
    sources.clear();
    for (size_t a = 0; a < f.blocks.size(); ++a) {
      const auto Ja = J(a);
      const int oa = L.offset.at(f.blocks[a]);
      for (int c = 0; c < Ja.cols(); ++c) {
        if (Ja.col(c).isZero(0.0)) continue;
        cols.push_back(oa + c);
        sources.emplace_back(a, c);
      }
    }
    const int m = static_cast<int>(cols.size());
    Jc.resize(r.size(), m);
    for (int k = 0; k < m; ++k) {
      Jc.col(k) =
          J(sources[static_cast<size_t>(k)].first).col(sources[static_cast<size_t>(k)].second);
    }
    const Eigen::MatrixXd JtJ = Jc.transpose() * Jc;
    const Eigen::VectorXd Jtr = Jc.transpose() * r;
    for (int j = 0; j < m; ++j) {
      (*g)[cols[static_cast<size_t>(j)]] += Jtr[j];
      for (int i = 0; i < m; ++i)
        (*H)(cols[static_cast<size_t>(i)], cols[static_cast<size_t>(j)]) += JtJ(i, j);
    }
  };
  FactorLinearization lin;
  DenseLinearization dense;
  for (FactorId id : L.factor_ids) {
    const WindowFactor& f = window.factor(id);
    if (source != nullptr) {
      if (!(*source)(id, f, &dense)) return false;
      accumulate(f, dense.r, [&](size_t k) -> const Eigen::MatrixXd& { return dense.J[k]; });
    } else {
      if (!window.Linearize(f, &lin)) return false;
      accumulate(f, lin.r(), [&](size_t k) { return lin.J(k); });
    }
  }
  return H->allFinite();
}

// H* = H_kk − H_km H_mm⁻¹ H_mk and g* = g_k − H_km H_mm⁻¹ g_m: by Cholesky when allowed and
// H_mm is positive definite, by the eigenvalue pseudo-inverse otherwise.
void Marginalizer::Schur(const Eigen::MatrixXd& H, const Eigen::VectorXd& g, int n_m, int n_k,
                         Eigen::MatrixXd* H_star, Eigen::VectorXd* g_star) const {
  if (n_m > 0 && options_.cholesky_without_rank_check &&
      SchurByCholesky(H, g, n_m, n_k, H_star, g_star)) {
    return;  // H_mm was positive definite
  }
  if (n_m > 0) {
    const Eigen::MatrixXd Hmm_inv =
        PseudoInverse(H.topLeftCorner(n_m, n_m), options_.relative_eigenvalue_threshold);
    const Eigen::MatrixXd Hkm = H.bottomLeftCorner(n_k, n_m);
    *H_star = H.bottomRightCorner(n_k, n_k) - Hkm * Hmm_inv * Hkm.transpose();
    *g_star = g.tail(n_k) - Hkm * Hmm_inv * g.head(n_m);
  } else {
    *H_star = H.bottomRightCorner(n_k, n_k);
    *g_star = g.tail(n_k);
  }
}

// A square root J0ᵀ J0 = H*, J0ᵀ r = g* of the prior on its active coordinates: Cholesky when
// H* is well conditioned (or the rank check is off), else the eigendecomposition, with
// directions below the floor dropped or kept at the floor. False when no direction is kept.
bool Marginalizer::SquareRoot(const Eigen::MatrixXd& H_star, const Eigen::VectorXd& g_star,
                              Eigen::MatrixXd* J0, Eigen::VectorXd* r_cur,
                              MarginalizationResult* result) const {
  const int n_k = static_cast<int>(H_star.rows());
  // Coordinates no marginalized factor reached have exactly zero rows in H* (and b*): leave
  // them out of the eigendecomposition so that J0 keeps exact zero columns there. The solver
  // then drops them from the window's sparsity (TangentSparsity), and the decomposition is
  // smaller: on FG-IKD the rotations of the ~20 poses the skip factors reach.
  std::vector<int> active;
  for (int i = 0; i < n_k; ++i) {
    if (!H_star.row(i).isZero(0.0) || g_star[i] != 0.0) active.push_back(i);
  }
  const int n_a = static_cast<int>(active.size());
  if (n_a == 0) return false;  // nothing is known about the kept blocks: no prior
  Eigen::MatrixXd H_a(n_a, n_a);
  Eigen::VectorXd g_a(n_a);
  for (int i = 0; i < n_a; ++i) {
    g_a[i] = g_star[active[i]];
    for (int j = 0; j < n_a; ++j) H_a(i, j) = H_star(active[i], active[j]);
  }
  const Eigen::MatrixXd H_sym = 0.5 * (H_a + H_a.transpose());
  result->cholesky_square_root = CholeskySquareRoot(H_sym, g_a, active, n_k, J0, r_cur);
  if (result->cholesky_square_root) return true;
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(H_sym);
  const Eigen::VectorXd& lambda = es.eigenvalues();
  const double lmax = std::max(lambda.maxCoeff(), 0.0);
  const double floor = std::max(options_.relative_eigenvalue_threshold * lmax,
                                options_.absolute_eigenvalue_threshold);
  std::vector<int> keep;
  for (int i = 0; i < lambda.size(); ++i) {
    if (lambda[i] > floor || options_.floor_unresolved_directions) keep.push_back(i);
  }
  if (keep.empty()) return false;
  const auto n_keep = static_cast<Eigen::Index>(keep.size());
  *J0 = Eigen::MatrixXd::Zero(n_keep, n_k);
  r_cur->resize(n_keep);
  for (Eigen::Index i = 0; i < n_keep; ++i) {
    const double l = lambda[keep[static_cast<size_t>(i)]];
    const Eigen::VectorXd v = es.eigenvectors().col(keep[static_cast<size_t>(i)]);
    // An unresolved direction keeps only the floor's curvature, anchored where it is: its
    // eigenvalue and gradient are round-off, which 1/√λ would amplify.
    const bool resolved = l > floor;
    const double w = std::sqrt(resolved ? l : floor);
    for (int a = 0; a < n_a; ++a) (*J0)(i, active[a]) = w * v[a];
    (*r_cur)[i] = resolved ? v.dot(g_a) / w : 0.0;
    result->floored_directions += resolved ? 0 : 1;
  }
  return true;
}

bool Marginalizer::Compute(WindowProblem& window, const std::vector<double*>& leaving,
                           MarginalizationResult* result, const LinearizationSource* source) const {
  CHECK(result != nullptr);
  *result = MarginalizationResult();
  MarginalizationLayout L;
  Layout(window, leaving, &L);
  result->removed_factors = L.factor_ids;
  result->kept_blocks = L.kept;
  if (L.n_k == 0) return true;

  Eigen::MatrixXd H, H_star, J0;
  Eigen::VectorXd g, g_star, r_cur;
  if (!NormalEquations(window, L, source, &H, &g)) return false;
  Schur(H, g, L.n_m, L.n_k, &H_star, &g_star);
  result->dimension = L.n_k;
  if (!SquareRoot(H_star, g_star, &J0, &r_cur, result)) {
    result->rank = 0;
    return true;  // nothing is known about the kept blocks: no prior
  }
  result->rank = static_cast<int>(J0.rows()) - result->floored_directions;

  // Anchor at the first estimates x0 (FEJ); freeze them now for blocks that have none yet.
  std::vector<PriorBlock> blocks;
  Eigen::VectorXd delta_cur(L.n_k);
  for (double* b : L.kept) {
    window.FreezeLinearizationPoint(b);
    PriorBlock pb;
    pb.spec = window.Spec(b);
    const Eigen::VectorXd* x_lin = window.LinearizationPoint(b);
    pb.x0 = x_lin != nullptr ? *x_lin : Eigen::Map<const Eigen::VectorXd>(b, pb.spec.ambient_size);
    if (!MarginalizationPriorFactor::BlockMinus(pb, b, delta_cur.data() + L.offset.at(b) - L.n_m,
                                                nullptr)) {
      return false;
    }
    blocks.push_back(std::move(pb));
  }
  const Eigen::VectorXd r0 = r_cur - J0 * delta_cur;
  result->prior =
      std::make_unique<MarginalizationPriorFactor>(std::move(blocks), std::move(J0), r0);
  return true;
}

bool Marginalizer::MarginalizeAndReplace(WindowProblem& window, const std::vector<double*>& leaving,
                                         int* prior_rank, bool* cholesky_square_root,
                                         const LinearizationSource* source,
                                         std::vector<FactorId>* removed, FactorId* prior_id) const {
  MarginalizationResult result;
  if (!Compute(window, leaving, &result, source)) return false;
  for (double* b : leaving) window.RemoveBlock(b);
  FactorId id = -1;
  if (result.prior != nullptr) {
    id = window.AddFactor(std::move(result.prior), nullptr, result.kept_blocks, "prior");
  }
  if (removed != nullptr) *removed = result.removed_factors;
  if (prior_id != nullptr) *prior_id = id;
  if (prior_rank != nullptr) *prior_rank = result.rank;
  if (cholesky_square_root != nullptr) *cholesky_square_root = result.cholesky_square_root;
  return true;
}

}  // namespace vikd
