// Options of the fixed-lag smoother (docs/estimation.md). Plain structs with documented defaults.
#pragma once

#include <ceres/types.h>

#include <Eigen/Core>
#include <string>

#include "vikd/optimization/incremental_window_solver.h"
#include "vikd/optimization/marginalizer.h"
#include "vikd/optimization/window_problem.h"
#include "vikd/optimization/window_solver.h"

namespace vikd {

enum class SolverBackend {
  /// GaussNewtonWindowSolver: the same step as the Ceres setting below, with the ordering and
  /// symbolic factorization cached between updates (window_solver.h).
  kGaussNewton,
  /// ceres::Solve on the persistent problem with the Ceres fields below.
  kCeres,
};

struct SolverOptions {
  /// kGaussNewton runs FG-IK and FG-IKD 2.2x faster than kCeres with the same estimates
  /// (docs/RESULTS.md "Speed"). It falls back to a Ceres solve for an update where it fails
  /// numerically (counted in SmootherStats::gauss_newton_fallbacks).
  SolverBackend backend = SolverBackend::kGaussNewton;
  /// kGaussNewton: AMD ordering of the window's blocks (cached) instead of time order.
  bool fill_reducing_ordering = true;
  /// kGaussNewton: accept a step when actual / predicted decrease ≥ this (Ceres' default).
  /// A negative value accepts every step.
  double min_relative_decrease = 1e-3;
  /// kGaussNewton: sparse factorization of the window Hessian.
  GaussNewtonOptions::Factorization factorization = GaussNewtonOptions::Factorization::kSupernodal;
  /// kGaussNewton: keep the elimination of the nodes older than `incremental_tail_s` between
  /// updates (IncrementalWindowSolver; docs/estimation.md "Incremental solve"). Windows with
  /// blocks outside the nodes (landmarks, FG-VIK) take the full re-solve.
  bool incremental = true;
  /// Nodes younger than this are never frozen; it must exceed the longest span of a factor
  /// added at the newest node (the learned displacement's 1 s window).
  double incremental_tail_s = 1.25;
  /// A frozen factor whose block moved by more than these since it was frozen drops the
  /// cache: rotations [rad], and every other coordinate (IncrementalSolverOptions); 0:
  /// nothing is frozen (the full re-solve).
  double relinearize_threshold = 2e-3;
  double relinearize_threshold_euclidean = 1e-2;
  // The Ceres fields below apply to kCeres (and to the fallback). max_iterations, max_time_s
  // and function_tolerance apply to both backends.
  /// SPARSE_NORMAL_CHOLESKY is the fastest Ceres solver on the banded window Hessian;
  /// DENSE_SCHUR / ITERATIVE_SCHUR were 4-8x slower on this graph shape.
  ceres::LinearSolverType linear_solver = ceres::SPARSE_NORMAL_CHOLESKY;
  ceres::TrustRegionStrategyType trust_region = ceres::LEVENBERG_MARQUARDT;
  /// Warm-started from the previous window, one Gauss-Newton step (see the radius below)
  /// reaches what three reach: on flat 120 s the fixed-lag result moved by < 3 mm from 1 to 3
  /// iterations, at 2/3 less time (docs/RESULTS.md). A rejected step leaves the window as it was
  /// and the next update tries again.
  int max_iterations = 1;
  /// LM's initial trust-region radius. Ceres' default (1e4), and even 1e8, damps the weakly
  /// observable directions (yaw, position along the drift, biases): each iteration then crawls
  /// a few mm along them and the window needs 10+ iterations. At Ceres' largest radius (1e16) the
  /// first step is the Gauss-Newton step and a warm-started window converges in one iteration
  /// (docs/estimation.md, "Solver settings").
  double initial_trust_region_radius = 1e16;
  /// Wall-clock budget per solve [s]; 0 = none. (kGaussNewton checks it between iterations.)
  double max_time_s = 0.0;
  /// Ceres' threads (kCeres). The Gauss-Newton solver is single-threaded.
  int num_threads = 1;
  /// Sparse Cholesky backend for SPARSE_NORMAL_CHOLESKY. Eigen's simplicial LDLT was as fast
  /// as CHOLMOD on the FG-IK window and 1.6x faster on the FG-IKD window (skip factors widen
  /// the band), docs/RESULTS.md.
  ceres::SparseLinearAlgebraLibraryType sparse_library = ceres::EIGEN_SPARSE;
  /// Eliminate the window's blocks in time order instead of letting the library pick a
  /// fill-reducing ordering (AMD) on every solve.
  bool time_ordering = false;
  /// Ceres' column scaling of the Jacobian.
  bool jacobi_scaling = true;
  /// Stop when one step decreases the cost by less than this fraction. (Ceres also discards
  /// that last step; the Gauss-Newton solver keeps it, docs/estimation.md.)
  double function_tolerance = 1e-6;
  bool IsValid(std::string* why) const;
  /// The kGaussNewton solver's options (iterations, tolerances, time budget shared).
  GaussNewtonOptions ToGaussNewton() const;
  IncrementalSolverOptions ToIncremental() const;
};

struct InitOptions {
  enum class Mode {
    kStationary,   // gravity from the mean specific force, gyro bias from the mean rate
    kGroundTruth,  // first pose and velocity from the ground truth (evaluation)
  };
  Mode mode = Mode::kStationary;
  /// IMU span averaged by the stationary initializer [s].
  double stationary_window_s = 0.5;
  /// Stationarity test: std of the specific-force norm [m/s²] and mean gyro norm [rad/s].
  double max_accel_std = 0.5;
  double max_gyro_mean = 0.1;
  /// First-node prior (docs/estimation.md: yaw and position fixed by a prior on the first node).
  double position_sigma_m = 1e-3;
  double yaw_sigma_rad = 1e-3;
  double tilt_sigma_rad = 0.02;
  double velocity_sigma_mps = 0.05;
  double accel_bias_sigma = 0.2;  // m/s²
  double gyro_bias_sigma = 0.01;  // rad/s (restarts, ground-truth init, non-stationary start)
  /// After a stationary start the gyro bias prior is the measured uncertainty of the mean rate:
  /// σ_axis = max(stationary_gyro_bias_sigma_min, factor · std_axis / √N) over the N samples
  /// averaged (docs/estimation.md "Initialization"). With the loose gyro_bias_sigma instead, the
  /// z bias is free to absorb small inconsistencies and the heading drifts. 0 disables.
  double stationary_gyro_bias_sigma_factor = 2.0;
  double stationary_gyro_bias_sigma_min = 1e-4;  // rad/s
  /// The leg velocity bias is unobservable along directions the body does not rotate in (z
  /// on flat ground: v and b_v can shift together), so a loose prior lets z drift; see
  /// docs/estimation.md "Leg velocity bias".
  double leg_bias_sigma = 0.001;  // m/s
  /// Prior σ of the z component (of I) alone; < 0 (default): leg_bias_sigma. z is the
  /// component nothing but a vertical constraint (the learned displacement's z) observes.
  double leg_bias_sigma_z = -1.0;  // m/s
  /// The prior σ per axis of I.
  Eigen::Vector3d LegBiasSigma() const;
  /// Prior σ of the leg-odometry scale s_v (SmootherOptions::estimate_leg_scale), around 0.
  double leg_scale_sigma = 0.05;
  bool IsValid(std::string* why) const;
};

/// How the leg-odometry factor integrates point velocity measurements between samples.
enum class LegVelocityIntegration {
  kLinear,  // the straight line between consecutive measurements (trapezoid rule)
  kHold,    // each measurement held until the next (zero-order hold)
};

struct SmootherOptions {
  /// Fixed lag [s]: nodes older than t_latest − lag are marginalized.
  double lag_s = 5.0;
  /// Marginalize in batches: wait until the oldest node is older than lag + this, then
  /// marginalize every node older than the lag in one prior (the window then spans lag to
  /// lag + batch). 0: one node per update, as soon as it is older than the lag. Batches cost
  /// one dense prior per batch instead of per node (docs/estimation.md "Incremental solve").
  double marginalize_batch_s = 0.0;
  /// Fixed node rate [Hz] when no external trigger (camera keyframe) creates nodes.
  double node_rate_hz = 20.0;
  /// Create nodes only on RequestNode() (e.g. camera keyframes) instead of at node_rate_hz.
  bool external_node_trigger = false;
  /// Use the leg-odometry factors (IK presets); off for IMU-only tests.
  bool use_leg_odometry = true;
  /// Leg-odometry velocity-bias random walk [m/s/√s] (Wisth et al.).
  double leg_bias_random_walk = 1e-4;
  /// The density of the z component (of I) alone; < 0 (default): leg_bias_random_walk.
  double leg_bias_random_walk_z = -1.0;
  /// The random-walk density per axis of I.
  Eigen::Vector3d LegBiasRandomWalk() const;
  /// Estimate a leg-odometry scale s_v per node: the legs' horizontal velocity is ṽ + s_v P ṽ
  /// − b_v (LegOdometryScaleFactor). A rolling foot makes the legs read the speed short by a
  /// fixed fraction, which an additive b_v follows only while the speed stays the same. The IMU
  /// observes s_v whenever the speed changes, an absolute displacement (learned, vision) always
  /// (docs/estimation.md "Leg odometry scale").
  bool estimate_leg_scale = false;
  /// Random walk of s_v [1/√s].
  double leg_scale_random_walk = 1e-3;
  /// Added to every leg velocity covariance [m/s] (unmodelled foot compliance, timing).
  double leg_velocity_sigma_floor = 0.02;
  /// Robust loss (Huber, in whitened units) on the leg-odometry factors; 0 disables.
  double leg_huber_threshold = 2.0;
  /// kLinear against kHold (docs/estimation.md "Leg velocity integration"): FG-IK APE −4 / −11
  /// / 0 / −3 % on flat / slippery / soft / obstacle (validation seeds, geometric means), −11 /
  /// −23 % on the two iCub recordings.
  LegVelocityIntegration leg_velocity_integration = LegVelocityIntegration::kLinear;
  /// A leg velocity older than this is not held over an interval [s].
  double max_leg_hold_s = 0.1;
  /// Leg factor only when leg velocities cover at least this fraction of an interval.
  double min_leg_coverage = 0.5;
  /// Divergence: any node beyond these bounds (or a failed solve, or NaN) resets the window.
  double max_speed_mps = 15.0;
  double max_accel_bias = 3.0;  // m/s²
  double max_gyro_bias = 0.5;   // rad/s
  /// Full batch instead of fixed lag: no solve and no marginalization while running; Finish()
  /// solves the whole graph with `batch_max_iterations`. Reference for consistency tests.
  bool batch = false;
  int batch_max_iterations = 100;
  /// Emit an IMU-propagated state for every IMU sample between updates (400 Hz output).
  bool high_rate_output = true;
  InitOptions init;
  SolverOptions solver;
  MarginalizationOptions marginalization;
  WindowProblemOptions window;
  bool IsValid(std::string* why) const;
};

}  // namespace vikd
