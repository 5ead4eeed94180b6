#include "vikd/vision/keyframe_selector.h"

#include <glog/logging.h>

#include <algorithm>
#include <unordered_map>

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

std::vector<bool> SelectKeyframes(const std::vector<FeatureFrame>& frames,
                                  const KeyframeOptions& options) {
  std::string why;
  CHECK(options.IsValid(&why)) << "KeyframeOptions: " << why;
  std::vector<bool> keyframe(frames.size(), false);
  std::unordered_map<int64_t, Eigen::Vector2d> at_keyframe;  // track → pixel in the keyframe
  bool have_keyframe = false;
  Timestamp t_keyframe = 0;
  for (size_t f = 0; f < frames.size(); ++f) {
    const FeatureFrame& frame = frames[f];
    const double since_s = have_keyframe ? ToSeconds(frame.t_ns - t_keyframe) : 0.0;
    const bool after_gap =
        f > 0 && ToSeconds(frame.t_ns - frames[f - 1].t_ns) >= options.max_interval_s;
    bool is_keyframe = !have_keyframe || after_gap || since_s >= options.max_interval_s;
    if (!is_keyframe && since_s >= options.min_interval_s) {
      std::vector<double> parallax;
      for (const FeatureObservation& obs : frame.features) {
        auto it = at_keyframe.find(obs.track_id);
        if (it != at_keyframe.end()) parallax.push_back((obs.uv - it->second).norm());
      }
      const double kept =
          at_keyframe.empty() ? 1.0 : static_cast<double>(parallax.size()) / at_keyframe.size();
      if (kept < options.min_tracked_fraction) is_keyframe = true;
      if (!parallax.empty()) {
        std::nth_element(parallax.begin(), parallax.begin() + parallax.size() / 2, parallax.end());
        if (parallax[parallax.size() / 2] >= options.min_parallax_px) is_keyframe = true;
      }
    }
    if (!is_keyframe || frame.features.empty()) continue;
    keyframe[f] = true;
    have_keyframe = true;
    t_keyframe = frame.t_ns;
    at_keyframe.clear();
    for (const FeatureObservation& obs : frame.features) at_keyframe[obs.track_id] = obs.uv;
  }
  return keyframe;
}

}  // namespace vikd
