// DisplacementPlugin: the learned-displacement factors of FG-IKD / FG-VIKD (paper §5.2).
//
// For a node at t_j it builds the network input over [t_j − 1 s, t_j] from the raw IMU, aligned
// with the smoother's current orientation estimate (docs/learning.md §2), runs the network, gates
// the result against the window's own prediction of the same displacement, and adds a
// DisplacementFactor between the node at t_i = t_j − 1 s and the node at t_j. At 20 Hz nodes the
// factor skips 19 nodes, and consecutive factors overlap, as in the paper.
//
// Every measurement is recorded (DisplacementRecord); when a ground-truth callback is set, the
// record carries the true displacement too, so the network can be diagnosed on the estimator's
// own inputs. The ground truth never enters the graph unless the oracle is enabled: then the
// network's d̂ is replaced by the truth plus injected error (white, Gauss-Markov correlated,
// constant bias), keeping the network's σ — to separate the integration from the network.
#pragma once

#include <Eigen/Core>
#include <functional>
#include <limits>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "vikd/estimation/displacement_oracle.h"
#include "vikd/estimation/factor_plugin.h"
#include "vikd/learning/displacement_network.h"
#include "vikd/learning/imu_window_buffer.h"

namespace vikd {

struct DisplacementPluginOptions {
  /// Factors per second (each over the model's window).
  double rate_hz = 20.0;
  /// Huber threshold on the whitened (inflated) residual; 0 disables.
  double huber_threshold = 0.0;
  /// Covariance inflation for correlated errors: at 20 Hz with 1 s windows every instant is
  /// covered by 20 factors built largely from the same IMU data, and the network's errors are
  /// correlated for seconds beyond that, so treating the factors as independent counts the same
  /// information many times. σ_k is multiplied by √inflation_k (OverlapInflation):
  ///   overlap_inflation_xyz, when all three > 0; else overlap_inflation, when > 0; else the
  ///   model's error_correlation_s × rate_hz × correlation_inflation_factor per axis (the number
  ///   of factors whose errors are effectively one, measured on validation, docs/learning.md
  ///   §13, times the factor below), at least 1; else, for a
  ///   model without it, window_s × rate_hz (the number of overlapping windows).
  double overlap_inflation = 0.0;
  Eigen::Vector3d overlap_inflation_xyz = Eigen::Vector3d::Zero();
  /// Multiplies the model-derived inflation (error_correlation_s × rate_hz). The measured
  /// correlation time is a within-sequence, stationary figure; the network's per-sequence bias
  /// (errors correlated over the whole sequence) is not in it. 64 is the smallest of 1, 4, 16, 64
  /// at which FG-IKD lost APE on no terrain of the validation seeds (docs/learning.md §13).
  double correlation_inflation_factor = 64.0;
  /// Which residual the factor uses (docs/learning.md §10): the heading frame fixed at the
  /// heading the input was aligned with (default), or live (ψ(q_i), the paper's form); and which
  /// axes. Live, the whole window rotated by 5–43° in single updates on 600 s mine runs, even
  /// fed the true displacement; fixed, it never did, and the lab terrains were unchanged
  /// (validation seeds, docs/learning.md §13 "The heading of the factor").
  bool fixed_heading = true;
  Eigen::Vector3d axis_weight = Eigen::Vector3d::Ones();
  /// Chi-square gate: a measurement whose squared error against the window's prediction,
  /// Σ_axes e²/(σ² + σ_pred²) with the calibrated (not inflated) σ, exceeds the chi-square
  /// quantile of this probability (with as many degrees of freedom as used axes) is not added.
  /// 0 disables the gate.
  double gate_probability = 0.99;
  /// σ_pred: the uncertainty of the window's prediction H_iᵀ(p_j − p_i) at gate time [m].
  double gate_prediction_sigma_m = 0.05;
  DisplacementOracleOptions oracle;
  bool IsValid(std::string* why) const;
};

/// The per-axis variance inflation the plugin applies (see DisplacementPluginOptions).
Eigen::Vector3d OverlapInflation(const DisplacementPluginOptions& options,
                                 const DisplacementModelInfo& model, double window_s);

/// One displacement measurement, as made (t_i, t_j, the network output, the gate's verdict).
struct DisplacementRecord {
  Timestamp t_start_ns = 0;
  Timestamp t_end_ns = 0;
  Eigen::Vector3d d = Eigen::Vector3d::Zero();          // what the factor used (heading frame)
  Eigen::Vector3d d_network = Eigen::Vector3d::Zero();  // the network output
  Eigen::Vector3d sigma = Eigen::Vector3d::Zero();      // calibrated σ, before inflation
  Eigen::Vector3d predicted = Eigen::Vector3d::Zero();  // H_iᵀ(p_j − p_i) of the window
  double yaw = 0.0;                                     // ψ_i the input was aligned with
  double chi2 = 0.0;                                    // the gate's statistic
  bool accepted = false;
  bool has_truth = false;
  Eigen::Vector3d d_true = Eigen::Vector3d::Zero();  // Rz(ψ_true,i)ᵀ Δp_true (IMU frame)
  double yaw_true = 0.0;
  double yaw_rate_true = 0.0;  // (ψ_true,j − ψ_true,i) / window [rad/s]
};

/// Ground-truth IMU pose at t in any fixed world frame; false outside its span.
using GroundTruthPoseFn =
    std::function<bool(Timestamp t, Eigen::Vector3d* p_W_I, Eigen::Quaterniond* q_W_I)>;

/// Fills the record's truth (d_true, yaw_true, yaw_rate_true, has_truth) from `ground_truth` at
/// its t_start_ns and t_end_ns; leaves it without truth where the ground truth does not cover
/// both or is not set.
void FillDisplacementTruth(const GroundTruthPoseFn& ground_truth, DisplacementRecord* record);

class DisplacementPlugin : public FactorPlugin {
 public:
  DisplacementPlugin(std::unique_ptr<DisplacementNetwork> network,
                     const DisplacementPluginOptions& options);
  std::string name() const override { return "displacement"; }
  void OnImu(const ImuSample& sample) override;
  void OnNodeAdded(Node& node, SmootherContext& context) override;
  void OnReset() override;
  std::vector<std::pair<std::string, double>> Counters() const override;

  /// Ground truth for the records (and for the oracle, which needs it).
  void SetGroundTruth(GroundTruthPoseFn ground_truth) { ground_truth_ = std::move(ground_truth); }
  const std::vector<DisplacementRecord>& records() const { return records_; }
  int64_t factors_added() const { return added_; }
  int64_t gated() const { return gated_; }
  const Eigen::Vector3d& inflation() const { return inflation_; }

 private:
  Node* FindStartNode(const Node& node, SmootherContext& context) const;
  bool Measure(const Node& start, Timestamp t_j, SmootherContext& context,
               DisplacementMeasurement* m);
  Eigen::Vector3d Predicted(const Node& start, const Node& node, double measured_yaw) const;
  void Gate(const Eigen::Vector3d& predicted, DisplacementRecord* record) const;

  std::unique_ptr<DisplacementNetwork> network_;
  DisplacementPluginOptions options_;
  ImuWindowBuffer buffer_;
  GroundTruthPoseFn ground_truth_;
  Eigen::Vector3d inflation_ = Eigen::Vector3d::Ones();
  double gate_threshold_ = std::numeric_limits<double>::infinity();  // χ² quantile; ∞: no gate
  DisplacementOracle oracle_;
  std::vector<DisplacementRecord> records_;
  Timestamp last_factor_t_ = 0;
  bool have_last_ = false;
  int64_t added_ = 0;
  int64_t gated_ = 0;
  int64_t skipped_no_start_node_ = 0;
  int64_t skipped_window_ = 0;
  int64_t skipped_inference_ = 0;
  int64_t skipped_no_truth_ = 0;
  int64_t modes_overridden_ = 0;  // mixture model: the window chose another than the top mode
  double inference_ms_total_ = 0.0;
};

}  // namespace vikd
