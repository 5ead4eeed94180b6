// Marginalizer: Schur complement of the blocks leaving the window into a prior.
//
// All factors on the leaving blocks are linearized (tangent space, through each block's
// PlusJacobian, robust losses applied with the first-order Triggs correction), giving
// H = JᵀJ and b = Jᵀr over [leaving m | kept k]. Then
//   H* = H_kk − H_km H_mm⁺ H_mk,   b* = b_k − H_km H_mm⁺ b_m,
// with H_mm⁺ a rank-revealing pseudo-inverse. H* = V Λ Vᵀ keeps the eigenvalues above
// `relative_eigenvalue_threshold` · λ_max (and above `absolute_eigenvalue_threshold`) and floors
// the others at that threshold with no gradient (`floor_unresolved_directions`); the prior
// is r = r0 + J0 Minus(x, x0) with J0 = Λ^½ Vᵀ, r_cur = Λ^-½ Vᵀ b*, and r0 = r_cur − J0
// Minus(x_cur, x0) so that it reproduces the gradient at the current estimate while being anchored
// at x0 (FEJ).
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <unordered_map>
#include <vector>

#include "vikd/factors/marginalization_prior_factor.h"
#include "vikd/optimization/window_problem.h"

namespace vikd {

struct MarginalizationOptions {
  /// Eigenvalues of H* below this fraction of the largest are treated as unobservable and
  /// dropped (rank reveal). The eigensolver's round-off is about 1e-16 · n · λ_max, so 1e-14
  /// drops only what it cannot resolve. 1e-12 (the value until 23 December 2026) dropped the
  /// window's absolute position and yaw on 600 s mine runs once their uncertainty had grown to
  /// ~40 m (λ ≈ 6e-4 against λ_max ≈ 6e8); the window Hessian was then singular along that
  /// gauge and a Gauss-Newton step moved the whole window by up to 56 m and 31° (docs/estimation.md
  /// "Marginalization").
  double relative_eigenvalue_threshold = 1e-14;
  /// Absolute floor on kept eigenvalues (information units of the tangent coordinates).
  double absolute_eigenvalue_threshold = 1e-14;
  /// Keep the directions below the thresholds with the threshold's eigenvalue and no gradient
  /// (a weak pull towards where they are) instead of dropping them. Dropped, a direction the
  /// rest of the window does not fix either (the absolute position and yaw, once marginalized
  /// information has spread them over hundreds of metres) leaves the window Hessian singular
  /// there, and a Gauss-Newton step along it is round-off: 56 m and 31° in one update with the
  /// old 1e-12 threshold (docs/estimation.md "Marginalization").
  bool floor_unresolved_directions = true;
  /// Skip the eigendecomposition when a Cholesky factor of H* proves that it would keep every
  /// direction (λ_min ≥ 1/‖L⁻¹‖²_F and λ_max ≤ the largest absolute row sum clear both
  /// thresholds); the prior is then J0 = Lᵀ, the same Gaussian (J0ᵀJ0 = H*, J0ᵀr = b*) at about a
  /// quarter of the cost. The windows here are full rank but ill-conditioned (λ_min/λ_max ≈ 1e-9),
  /// well inside the threshold.
  bool cholesky_fast_path = true;
  /// With the fast path: use J0 = Lᵀ whenever H* has a Cholesky factor, without the
  /// eigenvalue bounds (and without forming L⁻¹). The incremental solver sets it: its cached
  /// elimination holds the exact Schur complement, and a prior that dropped directions would
  /// no longer match it.
  bool cholesky_without_rank_check = false;
  bool IsValid(std::string* why) const;
};

struct MarginalizationResult {
  std::vector<double*> kept_blocks;                   // parameter blocks of the new prior, in order
  std::unique_ptr<MarginalizationPriorFactor> prior;  // null when nothing is kept
  int rank = 0;                                       // resolved directions (above the thresholds)
  int floored_directions = 0;                         // unresolved directions kept at the floor
  int dimension = 0;
  std::vector<FactorId> removed_factors;  // factors that were linearized into the prior
  bool cholesky_square_root = false;      // the fast path built J0 (no eigendecomposition)
};

/// A factor's whitened linearization in tangent coordinates, as a plain copy: J[k] is
/// num_residuals × tangent size of block k, and Jᵀr is the factor's gradient.
struct DenseLinearization {
  Eigen::VectorXd r;
  std::vector<Eigen::MatrixXd> J;
};
/// Where the marginalizer takes a factor's linearization from, when not from
/// WindowProblem::Linearize at the current estimate (the incremental solver passes the
/// linearization its cached elimination holds, so that the prior is the Schur complement the
/// cache implies). Returns false on failure.
using LinearizationSource =
    std::function<bool(FactorId id, const WindowFactor& f, DenseLinearization* lin)>;

class Marginalizer {
 public:
  explicit Marginalizer(const MarginalizationOptions& options = {});

  /// Builds the prior for removing `leaving` blocks. Does not modify the problem except for
  /// freezing FEJ points of the kept blocks (their x0). Returns false on numerical failure.
  /// `source` (optional) replaces WindowProblem::Linearize for the factors on the leaving
  /// blocks.
  bool Compute(WindowProblem& window, const std::vector<double*>& leaving,
               MarginalizationResult* result, const LinearizationSource* source = nullptr) const;

  /// Compute, then removes the leaving blocks (and their factors) and adds the prior.
  /// `removed` and `prior_id` (optional) receive the removed factors and the new prior's id
  /// (−1 when there is none).
  bool MarginalizeAndReplace(WindowProblem& window, const std::vector<double*>& leaving,
                             int* prior_rank = nullptr, bool* cholesky_square_root = nullptr,
                             const LinearizationSource* source = nullptr,
                             std::vector<FactorId>* removed = nullptr,
                             FactorId* prior_id = nullptr) const;

 private:
  struct MarginalizationLayout {
    std::vector<FactorId> factor_ids;               // the factors on the leaving blocks, ascending
    std::vector<double*> kept;                      // the other blocks they reach, first-seen order
    std::unordered_map<const double*, int> offset;  // tangent offset: leaving, then kept
    int n_m = 0, n_k = 0;                           // leaving and kept tangent dimensions
  };
  static void Layout(const WindowProblem& window, const std::vector<double*>& leaving,
                     MarginalizationLayout* layout);
  static bool NormalEquations(const WindowProblem& window, const MarginalizationLayout& layout,
                              const LinearizationSource* source, Eigen::MatrixXd* H,
                              Eigen::VectorXd* g);
  void Schur(const Eigen::MatrixXd& H, const Eigen::VectorXd& g, int n_m, int n_k,
             Eigen::MatrixXd* H_star, Eigen::VectorXd* g_star) const;
  bool SquareRoot(const Eigen::MatrixXd& H_star, const Eigen::VectorXd& g_star, Eigen::MatrixXd* J0,
                  Eigen::VectorXd* r_cur, MarginalizationResult* result) const;
  bool CholeskySquareRoot(const Eigen::MatrixXd& H, const Eigen::VectorXd& g,
                          const std::vector<int>& active, int n_k, Eigen::MatrixXd* J0,
                          Eigen::VectorXd* r) const;
  MarginalizationOptions options_;
};

}  // namespace vikd
