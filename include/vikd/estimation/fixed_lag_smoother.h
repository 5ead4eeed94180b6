// FixedLagSmoother: the paper's factor-graph estimator (FG-IK, FG-IKD, FG-VIK(D)),
// docs/estimation.md.
//
// Nodes at a fixed rate (or on an external trigger), IMU preintegration and bias random-walk
// factors between consecutive nodes, preintegrated leg odometry with velocity bias, plus any
// FactorPlugin (learned displacement, vision). One persistent Ceres problem (WindowProblem) is
// updated incrementally; nodes older than t_latest − lag leave through a Schur-complement prior
// with first-estimate Jacobians (Marginalizer). Between updates the latest node is propagated
// with the IMU (high-rate output). Divergence (non-finite values, out-of-bound speed/biases, a
// failed solve) is reported and the window re-initialized from the last good state.
//
// The class only orchestrates: bookkeeping (NodeWindow), problem (WindowProblem), solving
// (GaussNewtonWindowSolver, or ceres::Solve) and marginalization (Marginalizer) are separate
// classes.
#pragma once

#include <deque>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "vikd/estimation/estimator.h"
#include "vikd/estimation/factor_plugin.h"
#include "vikd/estimation/node_window.h"
#include "vikd/estimation/smoother_options.h"
#include "vikd/imu/imu_params.h"
#include "vikd/imu/preintegration.h"
#include "vikd/imu/propagator.h"
#include "vikd/legs/leg_odometry.h"
#include "vikd/optimization/marginalizer.h"
#include "vikd/optimization/window_problem.h"

namespace vikd {

struct SmootherStats {
  int64_t updates = 0;
  int64_t nodes = 0;
  int64_t marginalized_nodes = 0;
  int64_t imu_factors = 0;
  int64_t leg_factors = 0;
  int64_t leg_intervals_without_legs = 0;  // intervals skipped: too little leg coverage
  int64_t reinitializations = 0;
  int64_t failed_solves = 0;
  int64_t imu_repropagations = 0;
  std::vector<double> update_ms;       // wall time of each update (solve + marginalization)
  std::vector<Timestamp> update_t_ns;  // the newest node's time at each update
  std::vector<double> solve_ms;        // solver part of each update
  std::vector<double> marginalize_ms;  // marginalization part of each update
  // Sums over all updates of Ceres' own timing breakdown [s].
  double ceres_preprocessor_s = 0.0;
  double ceres_linear_solver_s = 0.0;
  double ceres_jacobian_s = 0.0;
  double ceres_residual_s = 0.0;
  double ceres_minimizer_s = 0.0;
  int64_t ceres_iterations = 0;
  // SolverBackend::kGaussNewton: sums [s] and counts over all updates.
  double gn_layout_s = 0.0;
  double gn_linearize_s = 0.0;
  double gn_analyze_s = 0.0;
  double gn_factorize_s = 0.0;
  double gn_step_s = 0.0;
  int64_t gn_iterations = 0;
  int64_t gn_rejected_steps = 0;
  int64_t gn_analyses = 0;             // structure changes (ordering and symbolic analysis redone)
  int64_t gauss_newton_fallbacks = 0;  // updates solved by Ceres after a numerical failure
  int64_t marginalization_cholesky = 0;  // priors from the Cholesky fast path (Marginalizer)
  int64_t marginalizations = 0;          // priors built (one per batch of nodes)
  // SolverOptions::incremental.
  int64_t incremental_rebuilds = 0;  // cache dropped and rebuilt (IncrementalWindowSolver)
  int64_t incremental_absorbed_marginalizations = 0;  // priors taken from the cache
  int64_t incremental_frozen_nodes = 0;               // sum over updates of the frozen nodes
  double incremental_freeze_s = 0.0;  // linearizing and eliminating newly frozen nodes
  int64_t unused_measurements = 0;    // AddMeasurement calls no plugin consumed
  // Batch mode (SmootherOptions::batch): the final Ceres solve over the whole graph.
  bool batch_converged = false;  // Ceres reported CONVERGENCE (not the iteration limit)
  int64_t batch_iterations = 0;
  double batch_initial_cost = 0.0, batch_final_cost = 0.0;
  int64_t imu_samples_rejected = 0;  // not finite, or not after the previous sample
  std::vector<std::string> events;   // human-readable warnings (divergence, resets)
};

class FixedLagSmoother : public Estimator, public SmootherContext {
 public:
  FixedLagSmoother(const SmootherOptions& options, const ImuNoiseParams& imu_params);
  ~FixedLagSmoother() override;

  void AddPlugin(std::unique_ptr<FactorPlugin> plugin);
  /// Initial values for new nodes (e.g. a previous run) instead of the IMU prediction. Returns
  /// false when it has none for a time. Used by batch reference runs.
  void SetInitialGuess(std::function<bool(Timestamp, NavState*)> guess) {
    initial_guess_ = std::move(guess);
  }

  /// Starts the window at `state` (IMU frame) with the first-node prior of options.init. Used by
  /// kGroundTruth initialization and tests; kStationary initializes itself from the IMU.
  void InitializeFromState(const NavState& state) override;
  bool initialized() const override { return initialized_; }

  /// Measurements, in non-decreasing time order across all Add* calls.
  void AddImu(const ImuSample& sample) override;
  void AddLegVelocity(const LegVelocityMeasurement& measurement) override;
  /// Handed to the plugins (OnMeasurement); counted as unused when none consumes it.
  bool AddMeasurement(const Measurement& measurement) override;
  /// External node trigger (camera keyframe) at time t (≤ the latest IMU time + one sample).
  void RequestNode(Timestamp t_ns) override;

  /// Moves the nodes still in the window to the final trajectory.
  void Finish() override;

  /// Per-node smoothed states: each node's estimate when it left the window (and after Finish,
  /// the remaining window), IMU frame, time order.
  const std::vector<NavState>& final_trajectory() const override { return final_trajectory_; }
  /// The latest node after each update (what an online user sees at node rate).
  const std::vector<NavState>& online_trajectory() const override { return online_trajectory_; }
  /// Callback for the high-rate (IMU-rate) propagated state.
  void SetHighRateCallback(std::function<void(const NavState&)> callback) override {
    high_rate_callback_ = std::move(callback);
  }
  /// SmootherStats and the plugins' counters as named values (docs/formats.md "metrics.json").
  EstimatorStatistics Statistics() const override;
  std::vector<NavState> WindowStates() const;
  const SmootherStats& stats() const { return stats_; }
  const SmootherOptions& options() const { return options_; }

  // SmootherContext
  WindowProblem& problem() override { return *problem_; }
  NodeWindow& nodes() override { return nodes_; }
  const std::deque<ImuSample>& imu_history() const override { return imu_; }
  bool OrientationAt(Timestamp t, Eigen::Quaterniond* q_W_I) const override;
  void OrientationsAt(const std::vector<Timestamp>& times,
                      std::vector<Eigen::Quaterniond>* q_W_I) const override;
  const ImuNoiseParams& imu_params() const override { return imu_params_; }
  bool batch() const override { return options_.batch; }

 private:
  struct ImuLink {
    const Node* from = nullptr;
    std::shared_ptr<ImuPreintegrator> preintegration;
  };

  void TryStationaryInit(const ImuSample& sample);
  void AddNodeBlocks(Node& node);
  /// The first node's prior; `gyro_bias_sigma` per axis [rad/s] (tight only right after a
  /// stationary start, else init.gyro_bias_sigma).
  void AddFirstNodePrior(Node& node, const Eigen::Vector3d& gyro_bias_sigma);
  void StartAt(const NavState& state, const Eigen::Vector3d& gyro_bias_sigma);
  void CreateNode(Timestamp t_ns);
  void AddLegFactors(Node& from, Node& to);
  // The velocity to integrate over [start, end] from leg measurement k (legs_[k]).
  Eigen::Vector3d SegmentVelocity(size_t k, Timestamp start, Timestamp end) const;
  void Update();
  bool Diverged(std::string* why) const;
  void Reset(const NavState& state, const std::string& why);
  void MarginalizeOld();
  // Replaces `leaving` by a prior, from the incremental solver's cache when it can absorb it.
  bool Marginalize(const std::vector<double*>& leaving, bool* cholesky);
  void RepropagateImu();
  std::shared_ptr<ceres::ParameterBlockOrdering> TimeOrdering() const;
  /// Node blocks in time order (the Gauss-Newton solver's base order).
  std::vector<double*> NodeBlockOrder() const;
  bool SolveWithCeres(std::string* why);
  bool SolveWithGaussNewton(std::string* why);
  bool SolveIncremental(const std::vector<std::vector<double*>>& groups, int freezable,
                        IncrementalSummary* summary);
  int NodeGroups(std::vector<std::vector<double*>>* groups, int* freezable) const;
  void TrimBuffers();

  SmootherOptions options_;
  ImuNoiseParams imu_params_;
  std::unique_ptr<WindowProblem> problem_;
  Marginalizer marginalizer_;
  Marginalizer incremental_marginalizer_;  // priors taken from the incremental solver's cache
  GaussNewtonWindowSolver gauss_newton_;
  IncrementalWindowSolver incremental_;
  std::vector<std::vector<double*>> node_groups_;  // NodeGroups' storage, reused per update
  NodeWindow nodes_;
  std::vector<std::unique_ptr<FactorPlugin>> plugins_;
  std::deque<ImuSample> imu_;
  std::deque<LegVelocityMeasurement> legs_;
  std::vector<ImuLink> imu_links_;
  bool initialized_ = false;
  Timestamp next_node_t_ = 0;
  Timestamp node_period_ns_ = 0;
  std::vector<Timestamp> requested_nodes_;
  NavState last_good_;
  ImuPropagator propagator_;
  std::function<void(const NavState&)> high_rate_callback_;
  std::function<bool(Timestamp, NavState*)> initial_guess_;
  std::vector<NavState> final_trajectory_;
  std::vector<NavState> online_trajectory_;
  SmootherStats stats_;
};

}  // namespace vikd
