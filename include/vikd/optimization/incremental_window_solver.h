// IncrementalWindowSolver: Gauss-Newton on a sliding window that keeps the elimination of its
// old part from one update to the next, so that an update costs what the recent end costs.
//
// The window's variables are split by time into a frozen prefix F (nodes older than the tail
// the caller names) and the trailing part T. Every factor that touches a frozen node has a
// frozen linearization: its whitened tangent Jacobians are computed once, when its oldest node
// is frozen, and reused; its residual is still evaluated at the current estimate every
// iteration, so the gradient is current. With H = [H_FF H_FT; H_TF H_TT] = L Lᵀ in time order,
// the columns of L for F then never change, and the solver caches them node by node (a dense
// right-looking elimination: each frozen node's block of L and the rows it reaches) together
// with the Schur update D they leave on the first nodes of T. An update then
//   - freezes the nodes that left the tail (one per update in steady state): linearize their
//     new frozen factors, eliminate the node from the dense front, update D;
//   - linearizes the factors of T only, assembles S = H_TT + D and factors it (UnitSystem);
//   - solves H δ = −g by forward substitution through the cached columns, the trailing
//     factorization, and back substitution, and applies δ to every block, F included.
// Marginalizing the oldest node fits the scheme at no cost: it is the first node eliminated,
// so the Cholesky factor of the Schur complement it leaves is the cache without its columns,
// provided the marginalization prior is computed from the same linearizations
// (FrozenLinearization) — the smoother passes them to the Marginalizer.
//
// The cache is dropped, and rebuilt in the next solve (`max_newly_frozen_per_solve` can spread
// that over several), when it no longer describes the window: a frozen block moved by more than
// `relinearize_threshold` in a tangent coordinate since it was frozen (two thresholds: rotations,
// everything else), a factor on a frozen node was added or removed other than by marginalizing
// the oldest node, the nodes changed, or a block belongs to no node (landmarks: the solve then
// runs with nothing frozen). With
// `relinearize_threshold` = 0 nothing is ever frozen and every update is the full re-solve.
// docs/estimation.md "Incremental solve" has the cost model and measurements.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "vikd/optimization/marginalizer.h"
#include "vikd/optimization/window_problem.h"
#include "vikd/optimization/window_solver.h"

namespace vikd {

struct IncrementalSolverOptions {
  /// Iterations, step acceptance and factorization of the trailing system (the ordering flag
  /// applies to the trailing system only; frozen nodes are eliminated in time order).
  GaussNewtonOptions gauss_newton;
  /// A block of a frozen factor whose rotation coordinates (pose blocks) moved by more than this
  /// [rad] since the factor was frozen drops the cache. 0: never freeze.
  double relinearize_threshold = 2e-3;
  /// The same for every other coordinate (positions [m], velocities [m/s], biases [m/s²,
  /// rad/s]). The factors here are linear or nearly so in them (an IMU factor is linear in the
  /// biases to first order, positions and velocities enter through rotated differences), so
  /// their Jacobians tolerate larger moves. 0: never freeze.
  double relinearize_threshold_euclidean = 1e-2;
  /// At most this many nodes are frozen per solve; 0: no limit (the default). A limit spreads
  /// the regrowth of the cache after a rebuild over several updates, but each of them then
  /// solves a large tail, so the slow updates multiply: on the validation runs a limit of 12
  /// gave p99 / median up to 4.4 against 2.5 without (docs/estimation.md). A limit must be ≥ 2
  /// to catch up (one node leaves the tail per update).
  int max_newly_frozen_per_solve = 0;
  bool IsValid(std::string* why) const;
};

struct IncrementalSummary {
  GaussNewtonSummary gauss_newton;  // iterations, costs and part times of the solve
  int frozen_nodes = 0;             // nodes in the cached elimination after the solve
  int newly_frozen_nodes = 0;       // nodes eliminated into the cache in this solve
  bool rebuilt = false;             // the cache was dropped and rebuilt in this solve
  std::string rebuild_reason;       // why (empty when not rebuilt)
  int trailing_dimension = 0;       // tangent dimension of the trailing system
  double freeze_s = 0.0;            // linearizing and eliminating newly frozen nodes
};

class IncrementalWindowSolver {
 public:
  explicit IncrementalWindowSolver(const IncrementalSolverOptions& options = {});
  ~IncrementalWindowSolver();
  IncrementalWindowSolver(const IncrementalWindowSolver&) = delete;
  IncrementalWindowSolver& operator=(const IncrementalWindowSolver&) = delete;

  /// Runs up to max_iterations Gauss-Newton steps on the non-constant blocks of `window`.
  /// `nodes`: the blocks of each node, oldest first; the oldest `num_freezable` nodes may be
  /// frozen (the caller keeps every factor that may still be added to a node out of that
  /// range). Returns summary->success; on failure the window keeps its values and the cache is
  /// dropped.
  bool Solve(WindowProblem& window, const std::vector<std::vector<double*>>& nodes,
             int num_freezable, IncrementalSummary* summary);

  /// How many of the oldest frozen nodes marginalizing `leaving` removes, when the cache can
  /// absorb it (`leaving` is exactly their blocks and their factors are within the thresholds);
  /// 0 when it cannot, with the reason in `why` (optional).
  int CanAbsorbMarginalization(const WindowProblem& window, const std::vector<double*>& leaving,
                               std::string* why = nullptr) const;
  /// The cached linearization of frozen factor `id` with the residual at the current estimate
  /// (Jᵀr is the gradient), for Marginalizer::Compute. False for a factor that is not frozen.
  bool FrozenLinearization(FactorId id, const WindowFactor& f, DenseLinearization* lin) const;
  /// After the factors `removed` of the oldest `num_nodes` frozen nodes were replaced by
  /// `prior` (−1: none): drops the nodes' columns from the cache and keeps the prior as a
  /// frozen factor.
  void AbsorbMarginalization(const WindowProblem& window, int num_nodes,
                             const std::vector<FactorId>& removed, FactorId prior);
  /// Drops the cache (counted as a rebuild, with `why` reported by the next Solve).
  void Invalidate(const std::string& why);

  int frozen_nodes() const;
  int64_t rebuilds() const;  // rebuilds after the first build
  int64_t analyses() const;  // symbolic analyses of the trailing system

 private:
  struct Impl;
  IncrementalSolverOptions options_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace vikd
