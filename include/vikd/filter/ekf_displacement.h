// EkfDisplacementUpdater: the learned-displacement update of EKF-IKD and EKF-ID (the paper's
// §5.1 filter, TLIO's stochastic cloning), an EkfUpdater of ErrorStateEkf.
//
// At every tick of `rate_hz` (on the IMU sample at or after it, time t_j):
//  1. measure: the network input over [t_j − window, t_j] is the raw IMU gravity aligned with
//     the filter's own orientation at each sample (stored as it propagated) and its current
//     biases (learning/imu_window_buffer.h); the network gives d̂ and σ in the heading frame of
//     t_i = t_j − window.
//  2. update: the clone nearest t_i (within 20 ms) and the current position enter
//     z = d̂ = Rz(ψ(R_i))ᵀ (p_j − p_i) + n,  n ~ N(0, inflation · diag(σ²))
//     (filter/ekf_models.h PredictCloneDisplacement), through the filter's gated update.
//  3. clone the current pose, and retire the clones that no later tick will use (older than
//     t_j + 1/rate − window − ½/rate): exactly window·rate clones live between ticks.
//
// `inflation` scales σ² because consecutive windows overlap (19 of 20 share most of their IMU
// data at 20 Hz) and the network's errors are correlated beyond that, which a filter treating
// the updates as independent would count many times over (docs/estimation.md "The filter").
//
// With the oracle on (`oracle.enabled`, estimation/displacement_oracle.h), d̂ is the true
// displacement plus the oracle's injected error, as in the smoother's plugin: the ground truth
// then enters the update, for diagnosis only.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "vikd/estimation/displacement_oracle.h"
#include "vikd/estimation/displacement_plugin.h"
#include "vikd/filter/error_state_ekf.h"
#include "vikd/learning/displacement_network.h"
#include "vikd/learning/imu_window_buffer.h"

namespace vikd {

struct EkfDisplacementOptions {
  /// Network runs (and clones) per second.
  double rate_hz = 20.0;
  /// Multiplier of the network's calibrated variance σ² per axis of the heading frame.
  Eigen::Vector3d inflation = Eigen::Vector3d::Ones();
  /// Mixture models: the σ of the filter's own prediction in the mode choice
  /// (SelectDisplacementMode) [m]; the smoother uses its gate's prediction σ, the same value.
  double mode_prediction_sigma_m = 0.05;
  /// The truth plus injected error instead of the network (diagnosis; needs SetGroundTruth).
  DisplacementOracleOptions oracle;
  bool IsValid(std::string* why) const;
};

class EkfDisplacementUpdater : public EkfUpdater {
 public:
  EkfDisplacementUpdater(std::unique_ptr<DisplacementNetwork> network,
                         const EkfDisplacementOptions& options);
  std::string name() const override { return "displacement"; }
  void OnImu(const ImuSample& sample, ErrorStateEkf& filter) override;
  std::vector<std::pair<std::string, double>> Counters() const override;

  /// Ground truth for the records (used by the update only when the oracle is on).
  void SetGroundTruth(GroundTruthPoseFn ground_truth) { ground_truth_ = std::move(ground_truth); }
  /// One record per measurement (accepted or gated), as the smoother's plugin writes them.
  const std::vector<DisplacementRecord>& records() const { return records_; }

 private:
  bool Measure(const ErrorStateEkf& filter, Timestamp t_j, DisplacementMeasurement* m);
  void UpdateFromClone(int clone, DisplacementMeasurement m, ErrorStateEkf& filter);

  std::unique_ptr<DisplacementNetwork> network_;
  EkfDisplacementOptions options_;
  ImuWindowBuffer buffer_;
  GroundTruthPoseFn ground_truth_;
  DisplacementOracle oracle_;
  Timestamp period_ns_ = 0;
  Timestamp next_tick_ns_ = 0;
  bool started_ = false;
  std::vector<DisplacementRecord> records_;
  int64_t accepted_ = 0, rejected_ = 0, no_clone_ = 0, skipped_window_ = 0;
  int64_t modes_overridden_ = 0;  // mixture model: the filter chose another than the top mode
  int64_t skipped_inference_ = 0, heading_undefined_ = 0, skipped_no_truth_ = 0;
  double inference_s_ = 0.0, update_s_ = 0.0;
};

}  // namespace vikd
