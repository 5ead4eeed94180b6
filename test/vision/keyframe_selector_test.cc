#include "vikd/vision/keyframe_selector.h"

#include <gtest/gtest.h>

namespace vikd {
namespace {

// Frames at 20 Hz whose `n` tracks (ids first_id ..) all move by `step_px` per frame in u.
std::vector<FeatureFrame> MovingTracks(int frames, int n, double step_px, int first_id = 0) {
  std::vector<FeatureFrame> out;
  for (int f = 0; f < frames; ++f) {
    FeatureFrame frame;
    frame.t_ns = FromSeconds(0.05 * f);
    for (int i = 0; i < n; ++i) {
      FeatureObservation obs;
      obs.t_ns = frame.t_ns;
      obs.track_id = first_id + i;
      obs.uv = Eigen::Vector2d(100.0 + f * step_px, 10.0 * i);
      frame.features.push_back(obs);
    }
    out.push_back(frame);
  }
  return out;
}

std::vector<int> Indices(const std::vector<bool>& flags) {
  std::vector<int> out;
  for (size_t i = 0; i < flags.size(); ++i) {
    if (flags[i]) out.push_back(static_cast<int>(i));
  }
  return out;
}

TEST(KeyframeSelector, ParallaxMakesKeyframes) {
  KeyframeOptions o;
  o.min_parallax_px = 15.0;
  o.max_interval_s = 10.0;
  // 4 px per frame: 16 px after 4 frames.
  EXPECT_EQ(Indices(SelectKeyframes(MovingTracks(13, 20, 4.0), o)),
            (std::vector<int>{0, 4, 8, 12}));
}

TEST(KeyframeSelector, AStillCameraGetsKeyframesAtTheMaximumInterval) {
  KeyframeOptions o;
  o.max_interval_s = 0.25;
  EXPECT_EQ(Indices(SelectKeyframes(MovingTracks(12, 20, 0.0), o)), (std::vector<int>{0, 5, 10}));
}

TEST(KeyframeSelector, LosingTracksMakesAKeyframe) {
  KeyframeOptions o;
  o.max_interval_s = 10.0;
  o.min_tracked_fraction = 0.6;
  std::vector<FeatureFrame> frames = MovingTracks(6, 20, 0.0);
  // From frame 3 on, only 11 of the 20 keyframe tracks are left (plus new ones).
  for (int f = 3; f < 6; ++f) {
    frames[f].features.resize(11);
    for (int i = 0; i < 9; ++i) {
      FeatureObservation obs;
      obs.track_id = 100 + i;
      frames[f].features.push_back(obs);
    }
  }
  EXPECT_EQ(Indices(SelectKeyframes(frames, o)), (std::vector<int>{0, 3}));
}

TEST(KeyframeSelector, MinimumIntervalAndGapsAndEmptyFrames) {
  KeyframeOptions o;
  o.min_parallax_px = 1.0;
  o.min_interval_s = 0.1;
  o.max_interval_s = 0.3;
  // Parallax every frame, but keyframes at most every 0.1 s.
  EXPECT_EQ(Indices(SelectKeyframes(MovingTracks(7, 10, 5.0), o)), (std::vector<int>{0, 2, 4, 6}));
  // A frame after a 0.4 s gap (a blackout) is a keyframe; an empty frame never is.
  std::vector<FeatureFrame> frames = MovingTracks(3, 10, 0.0);
  FeatureFrame empty;
  empty.t_ns = FromSeconds(0.5);
  frames.push_back(empty);
  std::vector<FeatureFrame> after = MovingTracks(1, 10, 0.0, 50);
  after[0].t_ns = FromSeconds(0.9);
  frames.push_back(after[0]);
  EXPECT_EQ(Indices(SelectKeyframes(frames, o)), (std::vector<int>{0, 4}));
}

TEST(KeyframeSelector, OptionsAreValidated) {
  KeyframeOptions o;
  std::string why;
  EXPECT_TRUE(o.IsValid(&why));
  o.min_interval_s = o.max_interval_s;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_NE(why.find("min_interval_s"), std::string::npos);
  o = KeyframeOptions();
  o.min_tracked_fraction = 1.5;
  EXPECT_FALSE(o.IsValid(&why));
}

}  // namespace
}  // namespace vikd
