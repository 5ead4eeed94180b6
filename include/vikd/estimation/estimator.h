// Estimator: what the batch runner (and an online user) needs from any state estimator —
// measurements in, in time order; an optional node trigger; Finish; trajectories out;
// statistics as named values. FixedLagSmoother (FG-* presets) implements it; the filter family
// (EKF-*) is the next.
#pragma once

#include <functional>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "vikd/core/measurement.h"
#include "vikd/core/types.h"
#include "vikd/legs/leg_odometry.h"

namespace vikd {

/// Run statistics as named values, so that a runner can write them without knowing the
/// estimator. A name may carry a group path ("timing/solve_ms_median", "plugins/x.y"): the
/// runner writes groups as nested JSON objects. Order is kept.
struct EstimatorStatistics {
  std::vector<std::pair<std::string, double>> values;
  /// Wall time of each update [ms] (the runner reports quantiles and the real-time factor).
  std::vector<double> update_ms;
  /// Sequence time of each update (the node time, or the IMU sample for a filter); empty, or
  /// as long as update_ms.
  std::vector<Timestamp> update_t_ns;
  /// Human-readable warnings (divergence, resets, dropped measurements).
  std::vector<std::string> events;

  void Add(const std::string& name, double value) { values.emplace_back(name, value); }
  /// The value of `name`, or `fallback` (NaN: fails every comparison) when absent.
  double Get(const std::string& name,
             double fallback = std::numeric_limits<double>::quiet_NaN()) const;
};

class Estimator {
 public:
  virtual ~Estimator() = default;

  /// Starts at a known state (IMU frame). Estimators that initialize themselves from the data
  /// (a stationary start) need not be told.
  virtual void InitializeFromState(const NavState& state) = 0;
  virtual bool initialized() const = 0;

  /// Measurements, in non-decreasing time order across all Add* calls. IMU samples that are not
  /// finite or not after the previous one are dropped and counted (`imu_samples_rejected`).
  virtual void AddImu(const ImuSample& sample) = 0;
  virtual void AddLegVelocity(const LegVelocityMeasurement& measurement) = 0;
  /// Any other measurement kind (Measurement). Returns false when nothing consumed it.
  virtual bool AddMeasurement(const Measurement& measurement) = 0;
  /// A state at time t is wanted (camera keyframe); estimators without nodes may ignore it.
  virtual void RequestNode(Timestamp t_ns) = 0;
  /// No more measurements: moves every remaining estimate to the final trajectory.
  virtual void Finish() = 0;

  /// The best estimate of each state (smoothed where the estimator smooths), IMU frame, time
  /// order. Complete after Finish.
  virtual const std::vector<NavState>& final_trajectory() const = 0;
  /// The latest state after each update: what an online user sees at node/update rate.
  virtual const std::vector<NavState>& online_trajectory() const = 0;
  /// Called with the IMU-rate propagated state.
  virtual void SetHighRateCallback(std::function<void(const NavState&)> callback) = 0;

  virtual EstimatorStatistics Statistics() const = 0;
};

}  // namespace vikd
