// DisplacementPlugin: the learned-displacement factors of FG-IKD / FG-VIKD (paper §5.2).
//
// For a node at t_j it builds the network input over [t_j − 1 s, t_j] from the raw IMU, aligned
// with the smoother's current orientation estimate (DESIGN §6), runs the network, and adds a
// DisplacementFactor between the node at t_i = t_j − 1 s and the node at t_j. At 20 Hz nodes the
// factor skips 19 nodes, and consecutive factors overlap, as in the paper.
#pragma once

#include <memory>
#include <string>

#include "vikd/estimation/factor_plugin.h"
#include "vikd/learning/displacement_network.h"
#include "vikd/learning/imu_window_buffer.h"

namespace vikd {

struct DisplacementPluginOptions {
  /// Factors per second (each over the model's window).
  double rate_hz = 20.0;
  /// Huber threshold on the whitened residual; 0 disables.
  double huber_threshold = 0.0;
  /// Covariance inflation for overlapping windows: at 20 Hz with 1 s windows every instant is
  /// covered by 20 factors whose errors are strongly correlated (largely the same IMU data), so
  /// treating them as independent counts the same information ~20 times. σ is multiplied by
  /// √overlap_inflation; 0 means "window_s × rate_hz" (the number of overlapping factors).
  double overlap_inflation = 0.0;
  bool IsValid(std::string* why) const;
};

class DisplacementPlugin : public FactorPlugin {
 public:
  DisplacementPlugin(std::unique_ptr<DisplacementNetwork> network,
                     const DisplacementPluginOptions& options);
  std::string name() const override { return "displacement"; }
  void OnImu(const ImuSample& sample) override;
  void OnNodeAdded(Node& node, SmootherContext& context) override;
  void OnReset() override;
  std::string Summary() const override;

  int64_t factors_added() const { return added_; }

 private:
  std::unique_ptr<DisplacementNetwork> network_;
  DisplacementPluginOptions options_;
  ImuWindowBuffer buffer_;
  Timestamp last_factor_t_ = 0;
  bool have_last_ = false;
  int64_t added_ = 0;
  int64_t skipped_no_start_node_ = 0;
  int64_t skipped_window_ = 0;
  int64_t skipped_inference_ = 0;
  double inference_ms_total_ = 0.0;
};

}  // namespace vikd
