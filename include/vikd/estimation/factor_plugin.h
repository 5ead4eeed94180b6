// FactorPlugin: how measurement types beyond IMU and leg odometry plug into the smoother
// without touching its core (vision landmarks, learned displacements spanning many nodes).
//
// The smoother calls the hooks in time order. A plugin adds factors to the window problem on
// blocks of nodes still in the window; the smoother marginalizes them with everything else.
#pragma once

#include <Eigen/Geometry>
#include <deque>
#include <string>
#include <utility>
#include <vector>

#include "vikd/core/types.h"
#include "vikd/estimation/node_window.h"
#include "vikd/imu/imu_params.h"
#include "vikd/optimization/window_problem.h"

namespace vikd {

/// What a plugin may read and change.
class SmootherContext {
 public:
  virtual ~SmootherContext() = default;
  virtual WindowProblem& problem() = 0;
  virtual NodeWindow& nodes() = 0;
  /// Recent raw IMU samples (at least the last lag + 1 s), oldest first.
  virtual const std::deque<ImuSample>& imu_history() const = 0;
  /// Orientation R_W_I at time t from the current window estimate: the latest node at or before
  /// t, propagated with the bias-corrected gyro. False when t is outside the window.
  virtual bool OrientationAt(Timestamp t, Eigen::Quaterniond* q_W_I) const = 0;
  virtual const ImuNoiseParams& imu_params() const = 0;
};

class FactorPlugin {
 public:
  virtual ~FactorPlugin() = default;
  virtual std::string name() const = 0;
  /// Every IMU sample, before any node it triggers is created.
  virtual void OnImu(const ImuSample& /*sample*/) {}
  /// A new node was added (its IMU and leg factors too), before the solve.
  virtual void OnNodeAdded(Node& node, SmootherContext& context) = 0;
  /// The window was reset after divergence: drop any state that refers to nodes.
  virtual void OnReset() {}
  /// Counters for metrics ("factors added", "skipped: ...").
  virtual std::string Summary() const { return ""; }
  /// The same counters as named values (metrics.json "plugins": {"<name>.<counter>": value}).
  virtual std::vector<std::pair<std::string, double>> Counters() const { return {}; }
};

}  // namespace vikd
