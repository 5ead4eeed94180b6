// ImuWindowBuffer: the input of the displacement network (docs/learning.md §2 "Network input").
//
// The buffer keeps the most recent IMU samples together with the estimator's orientation
// R_W_I at each sample (from the propagated estimate). For a window end t_j it builds the
// network input over [t_i, t_j], t_i = t_j − window_s:
//
//   sample times   t_k = t_j − (N − 1 − k)·Δ,  Δ = window_s / N,  k = 0..N−1
//                  (the N samples after t_i up to and including t_j; with a 400 Hz IMU and t_j
//                  on an IMU sample these are exactly the IMU samples, no interpolation)
//   ω(t_k), a(t_k) linear interpolation between the two bracketing IMU samples
//   R_W_I(t_k)     slerp between the orientations stored with those samples
//   H_i            Rz(ψ_i), ψ_i = yaw(R_W_I(t_i)) = atan2(R10, R00), R_W_I(t_i) interpolated too
//   channel 0..2   H_iᵀ R_W_I(t_k) (ω(t_k) − b_g)
//   channel 3..5   H_iᵀ R_W_I(t_k) (a(t_k) − b_a)      (specific force: gravity NOT subtracted)
//
// With context_s = c > 0 the input also holds the C = c·N/window_s sample times before t_i:
// t_k = t_j − (N + C − 1 − k)·Δ, k = 0..N+C−1, still aligned with H_i of the window start t_i
// (the displacement stays that of [t_i, t_j]); the last N columns are the window without
// context. A second of gait before the window tells the network the speed at t_i
// (docs/learning.md §17).
//
// b_g, b_a are the estimator's current bias estimates, constant over the window. The output is
// channel-major float32, data[c·N + k], which is the memory layout of one [6, N] slice of the
// ONNX input `imu` [batch, 6, N]. The Python dataset (apps/train/dataset.py) builds the same
// tensor; apps/vikd_export_windows and test/python cross-check the two.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <deque>
#include <string>
#include <vector>

#include "vikd/core/types.h"

namespace vikd {

struct ImuWindowOptions {
  /// Window length t_j − t_i [s]; must match the model (model.yaml window_s).
  double window_s = 1.0;
  /// Samples per window N (model.yaml samples); Δ = window_s / N.
  int samples = 400;
  /// IMU history before t_i in the input [s] (model.yaml context_s, default 0); a multiple of Δ.
  double context_s = 0.0;
  /// Largest accepted gap between two consecutive buffered samples inside a window [s]. A window
  /// over a longer gap is not built (BuildWindow returns false), since interpolating across a
  /// dropout invents data. Default: 10 samples at 400 Hz.
  double max_gap_s = 0.025;
  /// History kept by AddSample [s]; samples older than newest − buffer_s are dropped. Must be
  /// ≥ window_s + context_s; larger values let windows end in the past (e.g. at a delayed node).
  double buffer_s = 2.0;
  bool IsValid(std::string* why) const;
  /// Context samples C = context_s · samples / window_s, rounded.
  int context_samples() const;
};

/// One network input with the alignment that produced it.
struct ImuWindow {
  Timestamp t_start_ns = 0;  // t_i
  Timestamp t_end_ns = 0;    // t_j
  int samples = 0;           // input columns N + C
  int context_samples = 0;   // C, the columns before t_i
  /// R_W_I(t_i) used for alignment, and its heading H_i = Rz(yaw).
  Eigen::Quaterniond q_W_I_start = Eigen::Quaterniond::Identity();
  double yaw = 0.0;
  Eigen::Matrix3d H = Eigen::Matrix3d::Identity();
  /// 6 × (N + C), channel-major: data[c * samples + k]; channels wx, wy, wz, ax, ay, az in H_i.
  std::vector<float> data;

  float at(int channel, int k) const { return data[static_cast<size_t>(channel) * samples + k]; }
};

class ImuWindowBuffer {
 public:
  /// Throws InputError (file "ImuWindowOptions") when the options are invalid.
  explicit ImuWindowBuffer(const ImuWindowOptions& options = ImuWindowOptions());

  /// Appends one IMU sample with the estimator's orientation at its time. Returns false and
  /// ignores the sample when its time is not strictly after the newest buffered sample, or when
  /// a value is not finite or the quaternion has zero norm (it is normalised otherwise). Drops
  /// samples older than newest − buffer_s.
  bool AddSample(const ImuSample& sample, const Eigen::Quaterniond& q_W_I);

  /// Replaces the stored orientations from time `t_from_ns` on with those given by `q_of_t`
  /// (e.g. after a smoother update re-propagates the estimate). `q_of_t` is called with each
  /// buffered sample time ≥ t_from_ns.
  template <typename Fn>
  void UpdateOrientations(Timestamp t_from_ns, Fn&& q_of_t) {
    for (auto& e : entries_) {
      if (e.sample.t_ns >= t_from_ns)
        e.q_W_I = Eigen::Quaterniond(q_of_t(e.sample.t_ns)).normalized();
    }
  }

  /// Times of the buffered samples at or after `t_from_ns`, oldest first.
  std::vector<Timestamp> SampleTimesFrom(Timestamp t_from_ns) const;
  /// Replaces the orientations of the samples at or after `t_from_ns`, in order, with `q`
  /// (normalised; q.size() must be their number, as SampleTimesFrom returns them).
  void SetOrientationsFrom(Timestamp t_from_ns, const std::vector<Eigen::Quaterniond>& q);

  /// Whether the buffer covers [t_end_ns − window_s − context_s, t_end_ns].
  bool Covers(Timestamp t_end_ns) const;

  /// Builds the window ending at `t_end_ns` (see the file comment). Returns false, with the
  /// reason in `why` (optional), when the buffer does not cover the window or a gap inside it is
  /// longer than max_gap_s, or the biases are not finite.
  bool BuildWindow(Timestamp t_end_ns, const Eigen::Vector3d& b_g, const Eigen::Vector3d& b_a,
                   ImuWindow* window, std::string* why = nullptr) const;

  void Clear() { entries_.clear(); }
  size_t size() const { return entries_.size(); }
  bool empty() const { return entries_.empty(); }
  Timestamp oldest_ns() const { return entries_.front().sample.t_ns; }
  Timestamp newest_ns() const { return entries_.back().sample.t_ns; }
  const ImuWindowOptions& options() const { return options_; }
  /// Window length in ns (window_s rounded to ns).
  Timestamp window_ns() const { return window_ns_; }

 private:
  struct Entry {
    ImuSample sample;
    Eigen::Quaterniond q_W_I;
  };
  // Interpolated sample at t (requires oldest ≤ t ≤ newest); `hint` is an index at or before
  // the bracketing pair, advanced in place (the window times are increasing).
  void Interpolate(Timestamp t, size_t* hint, Eigen::Vector3d* gyro, Eigen::Vector3d* accel,
                   Eigen::Quaterniond* q) const;

  ImuWindowOptions options_;
  Timestamp window_ns_ = 0;
  Timestamp context_ns_ = 0;
  std::deque<Entry> entries_;
};

}  // namespace vikd
