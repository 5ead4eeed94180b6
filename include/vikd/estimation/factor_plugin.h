// FactorPlugin: how measurement types beyond IMU and leg odometry plug into the smoother
// without touching its core (vision landmarks, learned displacements spanning many nodes).
//
// The smoother calls the hooks in time order. A plugin adds factors to the window problem on
// blocks of nodes still in the window, and may own blocks of its own (landmarks): it keeps their
// storage, adds them with problem().AddBlock(block, spec) and decides what happens to them when
// the nodes that see them leave (OnNodeLeaving: marginalize them with the node, drop them, or
// keep them). Blocks that belong to no node are eliminated first by both solvers. The smoother
// marginalizes every factor on a leaving block, the plugin's included.
#pragma once

#include <glog/logging.h>

#include <Eigen/Geometry>
#include <deque>
#include <string>
#include <utility>
#include <vector>

#include "vikd/core/measurement.h"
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
  /// OrientationAt for ascending `times` (q_W_I->size() == times.size()), leaving an entry
  /// unchanged where OrientationAt returns false. The default calls OrientationAt per time; a
  /// context may answer in one pass, with the same values.
  virtual void OrientationsAt(const std::vector<Timestamp>& times,
                              std::vector<Eigen::Quaterniond>* q_W_I) const {
    CHECK_EQ(times.size(), q_W_I->size());
    for (size_t k = 0; k < times.size(); ++k) OrientationAt(times[k], &(*q_W_I)[k]);
  }
  virtual const ImuNoiseParams& imu_params() const = 0;
  /// True for the full-batch reference (SmootherOptions::batch): nothing is solved before
  /// Finish, so every estimate a plugin sees while the graph grows is an initial guess.
  virtual bool batch() const { return false; }
};

class FactorPlugin {
 public:
  virtual ~FactorPlugin() = default;
  virtual std::string name() const = 0;
  /// Every IMU sample, before any node it triggers is created.
  virtual void OnImu(const ImuSample& /*sample*/) {}
  /// A measurement of a kind the smoother does not handle (Estimator::AddMeasurement), in time
  /// order with the IMU. Returns true when the plugin consumed it.
  virtual bool OnMeasurement(const Measurement& /*measurement*/, SmootherContext& /*context*/) {
    return false;
  }
  /// A new node was added (its IMU and leg factors too), before the solve.
  virtual void OnNodeAdded(Node& node, SmootherContext& context) = 0;
  /// `node` is about to be marginalized (it is the oldest in the window). Append to
  /// `marginalize` the plugin's own blocks that should leave with it: their information stays
  /// in the prior. A block the plugin wants gone without a trace it removes itself
  /// (context.problem().RemoveBlock, which removes its factors). Blocks still seen by later
  /// nodes can stay; they join the prior's Markov blanket, so keep that set small.
  virtual void OnNodeLeaving(const Node& /*node*/, SmootherContext& /*context*/,
                             std::vector<double*>* /*marginalize*/) {}
  /// The window was reset after divergence (a new, empty problem): drop any state that refers
  /// to nodes or to blocks of the old problem.
  virtual void OnReset() {}
  /// Counters as named values (metrics.json "plugins": {"<name>.<counter>": value}).
  virtual std::vector<std::pair<std::string, double>> Counters() const { return {}; }
};

}  // namespace vikd
