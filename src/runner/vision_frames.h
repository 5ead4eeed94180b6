// The camera frames of a vision preset, in the order the smoother consumes them (runner
// internal). From features.csv every frame exists up front. From images the front-end tracks
// them, by default on its own thread running ahead of the smoother (EstimatorConfig::
// frontend_thread), the usual split of a visual-inertial system into a front-end and a back-end
// thread. Either way the frames, their keyframe flags and so the estimates are the same: the
// front-end depends only on the images and the IMU, never on the smoother.
#pragma once

#include <condition_variable>
#include <cstddef>
#include <exception>
#include <memory>
#include <mutex>
#include <optional>
#include <thread>
#include <vector>

#include "vikd/core/measurement.h"
#include "vikd/io/sequence.h"
#include "vikd/runner/estimator_runner.h"
#include "vikd/vision/keyframe_selector.h"

namespace vikd {

/// The calibration of the vision preset's camera (vision_camera_id); throws InputError when
/// calibration.yaml does not have it.
const CameraCalibration& VisionCamera(const Sequence& seq, const EstimatorConfig& config);

class VisionFrameSource {
 public:
  /// Throws InputError when the sequence has neither features.csv nor images of the camera.
  VisionFrameSource(const Sequence& seq, const EstimatorConfig& config);
  /// Stops and joins the front-end thread (also when the smoother threw).
  ~VisionFrameSource();
  VisionFrameSource(const VisionFrameSource&) = delete;
  VisionFrameSource& operator=(const VisionFrameSource&) = delete;

  /// Number of camera frames and their times, known before any is tracked.
  size_t size() const { return times_.size(); }
  Timestamp time(size_t f) const { return times_[f]; }
  /// Frame f (f in increasing order, each once), waiting for the front-end if it is behind;
  /// rethrows what the front-end threw. *node_frame: whether it carries a node.
  const FeatureFrame& Next(size_t f, bool* node_frame);
  /// The front-end's frontend_* totals and vision_node_frames; call after the last frame.
  void AddStatistics(EstimatorStatistics* stats);

 private:
  struct Tracking;
  /// Tracks the next image into frames_; false when all are done.
  bool TrackNext();
  void RunThread();

  std::vector<Timestamp> times_;
  std::vector<FeatureFrame> frames_;
  std::unique_ptr<Tracking> tracking_;         // null for features.csv
  std::optional<KeyframeSelector> keyframes_;  // vision_nodes: keyframes
  int64_t node_frames_ = 0;
  // Shared with the front-end thread.
  std::mutex mutex_;
  std::condition_variable ready_cv_;
  size_t ready_ = 0;  // frames_[0 .. ready_) are complete
  bool stop_ = false;
  std::exception_ptr error_;
  std::thread thread_;
};

}  // namespace vikd
