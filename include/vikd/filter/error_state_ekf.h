// ErrorStateEkf: the filter family of the paper's Table 1 (EKF-IK, Pronto-like: IMU propagation
// and leg-odometry velocity updates), on the Estimator interface.
//
// State R_W_I, p_W_I, v_W_I, b_a, b_g with the 15-dimensional error state of
// filter/ekf_models.h. Every IMU sample propagates the mean and the covariance (P ← Φ P Φᵀ + Q,
// the inputs averaged over the sample interval); every leg-odometry velocity (legs/, the same
// measurements and covariances the smoother uses, plus the same σ floor) is an update of
// h = R_W_Iᵀ v_W_I, gated at `gate_probability` by the χ² of its innovation, in Joseph form.
// The covariance is symmetrized after every step and checked positive definite in debug
// builds. The start is the smoother's (stationary or a given state, InitOptions sigmas).
//
// Outputs: final and online trajectories are the filtered state at `output_rate_hz` (the
// filter does not smooth, so both are the same); the IMU-rate state goes to the high-rate
// callback.
#pragma once

#include <deque>
#include <functional>
#include <map>
#include <string>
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
  /// Updates whose innovation χ² exceeds this quantile are rejected (and counted).
  double gate_probability = 0.99;
  double output_rate_hz = 20.0;
  bool IsValid(std::string* why) const;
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

  const NavState& state() const { return x_; }
  const EkfMatrix& covariance() const { return P_; }
  /// A generic update: residual r = z − h(x̂), Jacobian H of h in the error state, noise R_n.
  /// Returns false (state unchanged, counted as rejected) when the innovation χ² exceeds the
  /// gate or the innovation covariance is not positive definite.
  bool Update(const Eigen::VectorXd& r, const Eigen::MatrixXd& H, const Eigen::MatrixXd& R_n);

 private:
  void Start(const NavState& state, const Eigen::Vector3d& gyro_bias_sigma);
  void Propagate(const ImuSample& sample);
  void ApplyLegUpdates(Timestamp t_ns);

  EkfOptions options_;
  ImuNoiseParams imu_params_;
  bool initialized_ = false;
  NavState x_;
  EkfMatrix P_ = EkfMatrix::Identity();
  std::deque<ImuSample> imu_;  // before the start: the stationary window; after: the last one
  std::deque<LegVelocityMeasurement> legs_;
  Timestamp next_output_t_ = 0;
  Timestamp output_period_ns_ = 0;
  std::vector<NavState> trajectory_;
  std::function<void(const NavState&)> high_rate_callback_;
  std::vector<std::string> events_;
  std::vector<double> update_ms_;
  std::map<int, double> gate_thresholds_;  // χ² quantile per measurement dimension
  int64_t propagations_ = 0, leg_accepted_ = 0, leg_rejected_ = 0, leg_late_ = 0;
  int64_t unused_measurements_ = 0, rejected_numerical_ = 0;
};

}  // namespace vikd
