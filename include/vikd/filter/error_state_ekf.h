// ErrorStateEkf: the filter family of the paper's Table 1 (EKF-IK, Pronto-like: IMU propagation
// and leg-odometry velocity updates; EKF-IKD and EKF-ID add the learned displacement, TLIO-like,
// through an EkfUpdater, filter/ekf_displacement.h), on the Estimator interface.
//
// State R_W_I, p_W_I, v_W_I, b_a, b_g with the 15-dimensional error state of
// filter/ekf_models.h, optionally the leg-odometry velocity bias b_v (3 more, a random walk, the
// smoother's model: docs/estimation.md "Leg velocity bias"), together the core; augmented by
// stochastic clones: copies (R_W_I, p_W_I) of the pose at past times, each with its
// 6-dimensional error [δθ, δp], that relative measurements (the learned displacement from t_i to
// now) refer to. The covariance is over [core, clone 0, clone 1, …], oldest clone first. Every
// IMU sample propagates the mean and the covariance (P_ii ← Φ P_ii Φᵀ + Q on the IMU block,
// P_iX ← Φ P_iX for everything else: b_v and the clones do not move; b_v's variance grows by
// its random walk), the inputs averaged over the sample interval; every leg-odometry velocity
// (legs/, the same measurements and covariances the smoother uses, plus the same σ floor) is an
// update of h = R_W_Iᵀ v_W_I + b_v (LegVelocityFactor's model). Every update is gated at
// `gate_probability` by
// the χ² of its innovation and applied in Joseph form. The covariance is symmetrized after every
// step and checked positive definite in debug builds. The start is the smoother's (stationary or
// a given state, InitOptions sigmas).
//
// Outputs: final and online trajectories are the filtered state at `output_rate_hz` (the
// filter does not smooth, so both are the same); the IMU-rate state goes to the high-rate
// callback.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "vikd/estimation/estimator.h"
#include "vikd/estimation/smoother_options.h"
#include "vikd/filter/ekf_models.h"
#include "vikd/imu/imu_params.h"

namespace vikd {

struct EkfOptions {
  InitOptions init;
  bool use_leg_odometry = true;
  /// Added in quadrature to every leg velocity's σ [m/s] (the smoother's
  /// leg_velocity_sigma_floor: unmodelled effects the per-leg model misses).
  double leg_velocity_sigma_floor = 0.02;
  /// The floor's correlation time [s]. The floor stands for errors correlated over an interval,
  /// but a filter that updates at every leg sample (400 Hz) treats it as white and averages it
  /// away. With τ > 0 each update's floor variance is multiplied by max(1, τ / Δt_k), Δt_k the
  /// time since the previous leg measurement, so that over τ it weighs like one measurement of
  /// σ_floor (the smoother's floor over a node interval: docs/estimation.md "Graph"). 0: white.
  double leg_floor_correlation_s = 0.0;
  /// Estimate the leg velocity bias b_v (prior σ init.leg_bias_sigma, random walk below). Off
  /// by default: it makes the filter more consistent but less accurate (docs/estimation.md "The
  /// filter", "Leg velocity bias").
  bool estimate_leg_bias = false;
  double leg_bias_random_walk = 1e-4;  // m/s/√s, the smoother's leg_bias_random_walk
  /// Estimate the leg-odometry scale s_v (one more core coordinate after b_v; prior σ
  /// init.leg_scale_sigma, random walk below): the leg update becomes h = R_W_Iᵀ v_W_I + b_v −
  /// s_v P ṽ, the smoother's LegOdometryScaleFactor model (docs/estimation.md "Leg odometry
  /// scale"). Off by default.
  bool estimate_leg_scale = false;
  double leg_scale_random_walk = 1e-3;  // 1/√s, the smoother's leg_scale_random_walk
  /// Updates whose innovation χ² exceeds this quantile are rejected (and counted).
  double gate_probability = 0.99;
  /// Gate lockout recovery [s]: once every leg update for this long has been rejected by the
  /// gate, the velocity covariance is inflated until the next one passes (counted as
  /// `leg_gate_recoveries`). Without it, a velocity pushed outside the gate (an IMU glitch, a
  /// slide of the whole robot that the legs miss) with a covariance that the legs had made
  /// small rejects the legs for good, and the filter dead-reckons on the IMU alone. 0 disables.
  double gate_recovery_s = 0.5;
  double output_rate_hz = 20.0;
  bool IsValid(std::string* why) const;
};

/// A stochastic clone: the pose at t_ns, estimated jointly with the current state.
struct EkfClone {
  Timestamp t_ns = 0;
  Eigen::Quaterniond q_W_I = Eigen::Quaterniond::Identity();
  Eigen::Vector3d p_W_I = Eigen::Vector3d::Zero();
};
constexpr int kEkfCloneDim = 6;  // [δθ, δp]
constexpr int kEkfBv = kEkfDim;  // b_v's error block follows the IMU's, when estimated

/// The uncertainty of one output state: position covariance in W and the variance of yaw (the
/// rotation error about W's z axis), for consistency (NEES) checks against ground truth.
struct EkfOutputCovariance {
  Timestamp t_ns = 0;
  Eigen::Matrix3d P_pp = Eigen::Matrix3d::Zero();
  double var_yaw = 0.0;
};

class ErrorStateEkf;

/// An extra measurement source of the filter (the learned displacement), the filter's
/// counterpart of the smoother's FactorPlugin.
class EkfUpdater {
 public:
  virtual ~EkfUpdater() = default;
  virtual std::string name() const = 0;
  /// After each IMU sample has been propagated and the leg updates due at it applied.
  virtual void OnImu(const ImuSample& sample, ErrorStateEkf& filter) = 0;
  /// Named counters, reported as "updaters/<name>.<key>" in Statistics().
  virtual std::vector<std::pair<std::string, double>> Counters() const { return {}; }
};

class ErrorStateEkf : public Estimator {
 public:
  ErrorStateEkf(const EkfOptions& options, const ImuNoiseParams& imu_params);

  void InitializeFromState(const NavState& state) override;
  bool initialized() const override { return initialized_; }
  void AddImu(const ImuSample& sample) override;
  void AddLegVelocity(const LegVelocityMeasurement& measurement) override;
  bool AddMeasurement(const Measurement& measurement) override;
  /// The filter has no nodes; a requested time is ignored.
  void RequestNode(Timestamp /*t_ns*/) override {}
  void Finish() override;
  const std::vector<NavState>& final_trajectory() const override { return trajectory_; }
  const std::vector<NavState>& online_trajectory() const override { return trajectory_; }
  void SetHighRateCallback(std::function<void(const NavState&)> callback) override {
    high_rate_callback_ = std::move(callback);
  }
  EstimatorStatistics Statistics() const override;

  /// Runs after every propagated IMU sample, in the order added; owned by the filter.
  void AddUpdater(std::unique_ptr<EkfUpdater> updater);

  const NavState& state() const { return x_; }
  /// The covariance over the core error state (IMU, then b_v if estimated) and the clones
  /// (dim() × dim()).
  const Eigen::MatrixXd& covariance() const { return P_; }
  int dim() const { return static_cast<int>(P_.rows()); }
  /// 15, plus 3 with the leg velocity bias, plus 1 with the leg scale.
  int core_dim() const { return core_dim_; }
  /// The error coordinate of s_v, or −1 when it is not estimated.
  int scale_index() const { return scale_index_; }
  /// A generic update: residual r = z − h(x̂), Jacobian H of h in the error state (dim()
  /// columns, clones included), noise R_n. Returns false (state unchanged) when the innovation
  /// χ² exceeds the gate or the innovation covariance is not positive definite (counted).
  /// `chi2` (optional) receives the innovation's χ².
  bool Update(const Eigen::VectorXd& r, const Eigen::MatrixXd& H, const Eigen::MatrixXd& R_n,
              double* chi2 = nullptr);

  /// Clones the current pose (R_W_I, p_W_I at state().t_ns), with its covariance and its
  /// cross-covariance with everything else.
  void AddClone();
  /// Removes the clones older than t_ns (marginalizing them: their rows and columns go).
  void RetireClonesBefore(Timestamp t_ns);
  const std::deque<EkfClone>& clones() const { return clones_; }
  /// One per output state (final_trajectory()), same order.
  const std::vector<EkfOutputCovariance>& output_covariances() const { return output_cov_; }
  /// The first column of clone k's error block in the covariance.
  int CloneOffset(int k) const { return core_dim_ + kEkfCloneDim * k; }
  /// The index of the clone nearest t_ns within `tolerance_ns`, or −1.
  int FindClone(Timestamp t_ns, Timestamp tolerance_ns) const;

 private:
  void Start(const NavState& state, const Eigen::Vector3d& gyro_bias_sigma);
  void Propagate(const ImuSample& sample);
  void ApplyLegUpdates(Timestamp t_ns);
  void ApplyCorrection(const Eigen::VectorXd& dx);
  void Output();
  bool HasLegBias() const { return options_.use_leg_odometry && options_.estimate_leg_bias; }

  EkfOptions options_;
  ImuNoiseParams imu_params_;
  int core_dim_ = kEkfDim;
  int scale_index_ = -1;
  bool initialized_ = false;
  NavState x_;
  Eigen::MatrixXd P_ = Eigen::MatrixXd::Identity(kEkfDim, kEkfDim);
  std::deque<EkfClone> clones_;
  std::vector<std::unique_ptr<EkfUpdater>> updaters_;
  std::deque<ImuSample> imu_;  // before the start: the stationary window; after: the last one
  std::deque<LegVelocityMeasurement> legs_;
  Timestamp next_output_t_ = 0;
  Timestamp output_period_ns_ = 0;
  std::vector<NavState> trajectory_;
  std::vector<EkfOutputCovariance> output_cov_;
  std::function<void(const NavState&)> high_rate_callback_;
  std::vector<std::string> events_;
  std::vector<double> update_ms_;
  std::vector<Timestamp> update_t_ns_;
  std::map<int, double> gate_thresholds_;  // χ² quantile per measurement dimension
  int64_t propagations_ = 0, leg_accepted_ = 0, leg_rejected_ = 0, leg_late_ = 0;
  int64_t leg_gate_recoveries_ = 0;
  Timestamp last_leg_pass_ns_ = 0;  // the last leg update inside the gate (or the start)
  Timestamp last_leg_t_ns_ = 0;     // the previous leg measurement (or the start)
  int64_t unused_measurements_ = 0, rejected_numerical_ = 0;
  int64_t max_clones_ = 0, imu_rejected_ = 0;
  double propagate_s_ = 0.0, leg_update_s_ = 0.0;  // wall time in each step, for the report
};

}  // namespace vikd
