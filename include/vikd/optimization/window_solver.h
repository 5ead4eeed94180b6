// GaussNewtonWindowSolver: the smoother's own solve path on a WindowProblem.
//
// ceres::Solve rebuilds on every call what a sliding window keeps from one update to the next:
// the reduced program, the fill-reducing ordering, the JᵀJ sparsity and the symbolic
// factorization; it also evaluates a Jacobian at the accepted point that a one-iteration solve
// never uses. On FG-IK that was two thirds of an update (docs/RESULTS.md). This solver linearizes
// the window's factors itself (WindowProblem::Linearize: the same tangent-space Jacobians, FEJ
// points and robust-loss corrections as Ceres), accumulates H = JᵀJ and g = Jᵀr directly into a
// sparse matrix whose layout is fixed per structure, and solves H δ = −g with a sparse Cholesky
// (SupernodalCholesky, or Eigen's SimplicialLDLT). The unit ordering (AMD), the matrix layout and
// the symbolic analysis are cached and recomputed only when the window's structure is not
// contained in the cached one. The structure is compared in window-relative unit indices, so in
// a fixed-lag window's steady state (one node in, one node out, the same factors per node) it
// repeats and only the numeric factorization runs. Units: poses and IMU biases split into units
// of 3 coordinates; factors drop the couplings of coordinates they declare unused
// (TangentSparsity). docs/estimation.md "The window solver" has the details and measurements.
//
// The step is the Gauss-Newton step: Ceres' Levenberg-Marquardt step in the limit of an infinite
// trust region (the smoother's Ceres setting uses radius 1e16, where the two agree to rounding,
// test/estimation/window_solver_test.cc). It is accepted as Ceres accepts a step: when the
// actual cost decrease is at least `min_relative_decrease` of the decrease the linear model
// predicts. A rejected step leaves the window unchanged and ends the solve, like a rejected
// one-iteration Ceres solve; the next update starts again from there.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "vikd/optimization/window_problem.h"

namespace vikd {

struct GaussNewtonOptions {
  /// Gauss-Newton iterations per Solve; each costs one linearization and one factorization.
  int max_iterations = 1;
  /// Accept a step when actual / predicted cost decrease ≥ this (Ceres' min_relative_decrease).
  /// Negative: accept every step (the cost is still evaluated for the summary).
  double min_relative_decrease = 1e-3;
  /// Stop iterating when a step decreases the cost by less than this fraction.
  double function_tolerance = 1e-6;
  /// Wall-clock budget [s], checked between iterations; 0 = none.
  double max_time_s = 0.0;
  /// Block elimination order: approximate minimum degree on the block graph (true) or the order
  /// passed to Solve (false). A time-ordered FG-IK window is banded, so both are near optimal
  /// there; the skip factors of FG-IKD make AMD the better choice (docs/RESULTS.md).
  bool fill_reducing_ordering = true;
  enum class Factorization {
    kSupernodal,  // SupernodalCholesky: dense kernels on supernodes (default, faster)
    kSimplicial,  // Eigen's SimplicialLDLT (reference)
  };
  Factorization factorization = Factorization::kSupernodal;
  bool IsValid(std::string* why) const;
};

struct GaussNewtonSummary {
  bool success = false;  // false: numerical failure; the window keeps its values
  std::string message;
  int iterations = 0;
  int accepted_steps = 0;
  bool reanalyzed = false;      // structure changed: ordering, layout and symbolic analysis redone
  int dimension = 0;            // tangent dimension of the variable blocks
  int64_t factor_nonzeros = 0;  // nonzeros of L (lower triangle incl. the diagonal)
  double initial_cost = 0.0;
  double final_cost = 0.0;
  // Wall time of the parts [s].
  double layout_s = 0.0;     // blocks, units and the structure key (every solve)
  double linearize_s = 0.0;  // factor evaluation and assembly of H and g
  double analyze_s = 0.0;    // ordering, layout and symbolic factorization (when reanalyzed)
  double factorize_s = 0.0;  // numeric factorization and triangular solves
  double step_s = 0.0;       // applying the step and evaluating the new cost
};

class GaussNewtonWindowSolver {
 public:
  explicit GaussNewtonWindowSolver(const GaussNewtonOptions& options = {});
  ~GaussNewtonWindowSolver();
  GaussNewtonWindowSolver(const GaussNewtonWindowSolver&) = delete;
  GaussNewtonWindowSolver& operator=(const GaussNewtonWindowSolver&) = delete;

  /// Runs up to max_iterations Gauss-Newton steps on the non-constant blocks of `window` that
  /// carry at least one factor. `order` lists blocks in a preferred elimination order (the
  /// smoother passes its nodes' blocks in time order); blocks with factors that it does not list
  /// (plugin blocks such as landmarks) come first, in the order their factors were added. The
  /// result is deterministic for a given window: nothing depends on block addresses.
  /// Returns summary->success.
  bool Solve(WindowProblem& window, const std::vector<double*>& order, GaussNewtonSummary* summary);

  /// Number of structure analyses so far (the cache misses).
  int64_t analyses() const;

 private:
  struct Impl;
  GaussNewtonOptions options_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace vikd
