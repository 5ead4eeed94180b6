// DisplacementNetwork: the learned displacement model (ONNX + model.yaml) run with OpenCV dnn.
//
// Exchange format (docs/learning.md §8 "Exchange format"):
//   <name>.onnx   input `imu` [N, 6, S] float32 (S = samples + context, 400 + 0), outputs
//   `displacement`
//                 [N, 3] and `log_sigma` [N, 3], dynamic batch N; a mixture model
//                 (model.yaml `modes: K`, K ≥ 2) has [N, 3K] for both and a third output
//                 `mode_logit` [N, K] (docs/learning.md §3 "Modes")
//   model.yaml    window_s, rate_hz, samples, frame, channels, units, log_sigma_clamp, and the
//                 training record (width, parameter count, sequences, validation/test RMSE)
// Loading validates that the ONNX file declares exactly these names, element types and shapes,
// that model.yaml agrees with it (samples, window_s·rate_hz, channel order, frame), and runs a
// dummy forward pass whose outputs must have the declared shapes. Every failure throws
// InputError naming the file.
//
// Threads: OpenCV's thread count is process wide. With `num_threads` > 0 (default 1) the
// constructor calls cv::setNumThreads(num_threads), so that inference does not compete with the
// estimator's threads; 0 leaves OpenCV's setting alone.
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "vikd/learning/displacement_measurement.h"
#include "vikd/learning/imu_window_buffer.h"

namespace vikd {

/// The contents of model.yaml that inference depends on, plus the training record as text.
struct DisplacementModelInfo {
  std::string config_path;  // model.yaml actually read
  std::string model_path;   // the ONNX file
  double window_s = 1.0;
  double rate_hz = 400.0;
  int samples = 400;
  /// IMU history before the window in the input (optional `context_s` [s], default 0): the
  /// ONNX input has samples + context_s·rate_hz columns (docs/learning.md §17).
  double context_s = 0.0;
  int input_samples() const { return samples + static_cast<int>(std::lround(context_s * rate_hz)); }
  std::string frame;                  // must start with "heading"
  std::vector<std::string> channels;  // must be wx, wy, wz, ax, ay, az
  double log_sigma_min = -6.0;        // log_sigma_clamp[0]
  double log_sigma_max = 1.0;         // log_sigma_clamp[1]
  /// Post-training σ calibration per axis (optional `sigma_scale: [sx, sy, sz]`, default 1):
  /// σ = s·exp(û) before clamping, fitted on validation windows (docs/learning.md §7).
  Eigen::Vector3d sigma_scale = Eigen::Vector3d::Ones();
  /// Post-training mean-error correction per axis (optional `displacement_offset_m: [x, y, z]`
  /// [m], default 0): d = d̂_net − offset, the mean error on validation windows. A robust loss
  /// fits a location that differs from the mean where the errors are skewed, and a constant
  /// error per window is the one the estimator cannot average out (docs/learning.md §7).
  Eigen::Vector3d displacement_offset_m = Eigen::Vector3d::Zero();
  /// Integrated correlation time of the network's errors per axis on validation sequences
  /// (optional `error_correlation_s: [x, y, z]` [s], written by
  /// scripts/displacement_diagnosis.py; 0 = unknown). Sets the overlap inflation of the factors.
  Eigen::Vector3d error_correlation_s = Eigen::Vector3d::Zero();
  /// Mixture components of the output (optional `modes: K`, default 1).
  int modes = 1;
  int width = 0;           // architecture.width (0 if absent)
  int64_t parameters = 0;  // architecture.parameters (0 if absent)
};

struct DisplacementNetworkOptions {
  /// The ONNX file. Required.
  std::string model_path;
  /// model.yaml to use. Empty: "<model_path without .onnx>.yaml" if it exists, else
  /// "model.yaml" in the model's directory.
  std::string config_path;
  /// Clamp û to model.yaml's log_sigma_clamp (true) or to [log_sigma_min, log_sigma_max] below.
  bool use_model_clamp = true;
  /// Clamp range when use_model_clamp is false [log m]: σ in [2.5 mm, 2.7 m] by default.
  double log_sigma_min = -6.0;
  double log_sigma_max = 1.0;
  /// cv::setNumThreads(num_threads) at construction when > 0; 0 keeps OpenCV's setting.
  int num_threads = 1;
  bool IsValid(std::string* why) const;
};

/// Parses and validates a model.yaml on its own. Throws InputError naming the file.
DisplacementModelInfo ReadDisplacementModelYaml(const std::string& path);

class DisplacementNetwork {
 public:
  /// Loads and validates the model (see the file comment). Throws InputError.
  explicit DisplacementNetwork(const DisplacementNetworkOptions& options);
  ~DisplacementNetwork();
  DisplacementNetwork(DisplacementNetwork&&) noexcept;
  DisplacementNetwork& operator=(DisplacementNetwork&&) noexcept;
  DisplacementNetwork(const DisplacementNetwork&) = delete;
  DisplacementNetwork& operator=(const DisplacementNetwork&) = delete;

  const DisplacementModelInfo& info() const;
  /// Effective clamp range of û.
  double log_sigma_min() const;
  double log_sigma_max() const;
  /// Window options matching the model (window_s, samples); other fields at their defaults.
  ImuWindowOptions WindowOptions() const;

  /// Raw forward pass on `batch` windows laid out as the ONNX input ([batch, 6, samples],
  /// channel-major per window). Writes batch×3K displacements and unclamped log-sigmas (K =
  /// info().modes) and, when `mode_logit` is not null, batch×K mode logits (empty for K = 1).
  /// Returns false if the outputs are not finite.
  bool Forward(const float* input, int batch, std::vector<float>* displacement,
               std::vector<float>* log_sigma, std::vector<float>* mode_logit = nullptr);

  /// Runs one window and fills `out` (û calibrated and clamped; for a mixture model every mode,
  /// with the most probable one as the measurement). Returns false, with the reason in `why`
  /// (optional), when the window has the wrong number of samples or the outputs are not finite.
  bool Infer(const ImuWindow& window, DisplacementMeasurement* out, std::string* why = nullptr);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace vikd
