#include "vikd/vision/keyframe_selector.h"

#include <glog/logging.h>

#include <algorithm>

namespace vikd {

bool KeyframeOptions::IsValid(std::string* why) const {
  auto fail = [why](const std::string& m) {
    if (why != nullptr) *why = m;
    return false;
  };
  if (!(min_parallax_px > 0.0)) return fail("min_parallax_px: expected a value > 0");
  if (!(min_tracked_fraction >= 0.0 && min_tracked_fraction <= 1.0)) {
    return fail("min_tracked_fraction: expected a value in [0, 1]");
  }
  if (!(max_interval_s > 0.0)) return fail("max_interval_s: expected a value > 0");
  if (!(min_interval_s >= 0.0 && min_interval_s < max_interval_s)) {
    return fail("min_interval_s: expected a value in [0, max_interval_s)");
  }
  return true;
}

KeyframeSelector::KeyframeSelector(const KeyframeOptions& options) : options_(options) {
  std::string why;
  CHECK(options.IsValid(&why)) << "KeyframeOptions: " << why;
}

bool KeyframeSelector::Add(const FeatureFrame& frame) {
  const double since_s = have_keyframe_ ? ToSeconds(frame.t_ns - t_keyframe_) : 0.0;
  const bool after_gap =
      have_frame_ && ToSeconds(frame.t_ns - t_previous_) >= options_.max_interval_s;
  have_frame_ = true;
  t_previous_ = frame.t_ns;
  bool is_keyframe = !have_keyframe_ || after_gap || since_s >= options_.max_interval_s;
  if (!is_keyframe && since_s >= options_.min_interval_s) {
    std::vector<double> parallax;
    for (const FeatureObservation& obs : frame.features) {
      auto it = at_keyframe_.find(obs.track_id);
      if (it != at_keyframe_.end()) parallax.push_back((obs.uv - it->second).norm());
    }
    const double kept =
        at_keyframe_.empty() ? 1.0 : static_cast<double>(parallax.size()) / at_keyframe_.size();
    if (kept < options_.min_tracked_fraction) is_keyframe = true;
    if (!parallax.empty()) {
      std::nth_element(parallax.begin(), parallax.begin() + parallax.size() / 2, parallax.end());
      if (parallax[parallax.size() / 2] >= options_.min_parallax_px) is_keyframe = true;
    }
  }
  if (!is_keyframe || frame.features.empty()) return false;
  have_keyframe_ = true;
  t_keyframe_ = frame.t_ns;
  at_keyframe_.clear();
  for (const FeatureObservation& obs : frame.features) at_keyframe_[obs.track_id] = obs.uv;
  return true;
}

std::vector<bool> SelectKeyframes(const std::vector<FeatureFrame>& frames,
                                  const KeyframeOptions& options) {
  KeyframeSelector selector(options);
  std::vector<bool> keyframe(frames.size(), false);
  for (size_t f = 0; f < frames.size(); ++f) keyframe[f] = selector.Add(frames[f]);
  return keyframe;
}

}  // namespace vikd
