// Camera keyframes from feature tracks: which frames of a sequence carry smoother nodes when
// vision is on (docs/vision.md "Keyframes"). Works on FeatureFrames, so features.csv and the
// image front-end are treated alike.
//
// A frame becomes a keyframe when, against the last keyframe,
//  - the median image displacement of the tracks both contain reaches `min_parallax_px`, or
//  - fewer than `min_tracked_fraction` of the last keyframe's tracks are left, or
//  - `max_interval_s` has passed,
// and at least `min_interval_s` has passed. The first frame with features is a keyframe; a frame
// after a gap in the frames (a blackout: no frame for `max_interval_s`) is one too.
#pragma once

#include <Eigen/Core>
#include <string>
#include <unordered_map>
#include <vector>

#include "vikd/core/measurement.h"

namespace vikd {

struct KeyframeOptions {
  /// Displacement includes rotation: without the gyro a turn on the spot also makes keyframes,
  /// which the smoother needs anyway (its IMU factors grow with the interval).
  double min_parallax_px = 15.0;
  double min_tracked_fraction = 0.6;
  double max_interval_s = 0.25;
  double min_interval_s = 0.0;
  bool IsValid(std::string* why) const;
};

/// The same rule one frame at a time, for a front-end that runs ahead of the smoother: Add(f)
/// depends only on the frames before f.
class KeyframeSelector {
 public:
  /// CHECK-fails on invalid options.
  explicit KeyframeSelector(const KeyframeOptions& options);
  /// Whether `frame` (later than every frame added before) is a keyframe.
  bool Add(const FeatureFrame& frame);

 private:
  KeyframeOptions options_;
  std::unordered_map<int64_t, Eigen::Vector2d> at_keyframe_;  // track → pixel in the keyframe
  bool have_keyframe_ = false;
  bool have_frame_ = false;
  Timestamp t_keyframe_ = 0;
  Timestamp t_previous_ = 0;
};

/// One flag per frame (frames in time order).
std::vector<bool> SelectKeyframes(const std::vector<FeatureFrame>& frames,
                                  const KeyframeOptions& options);

}  // namespace vikd
