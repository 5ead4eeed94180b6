#include "vikd/vision/feature_tracker.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <opencv2/imgproc.hpp>
#include <random>

#include "test_paths.h"
#include "vikd/core/error.h"
#include "vikd/io/sequence.h"

namespace vikd {
namespace {

constexpr int kWidth = 752, kHeight = 480;  // EuRoC's VI-Sensor
constexpr int kMargin = 120;                // texture beyond the image, so warps bring in texture
constexpr Timestamp kFrameNs = 50'000'000;  // 20 Hz

PinholeRadtanCamera PinholeCamera() {
  return PinholeRadtanCamera(kWidth, kHeight, 458.0, 458.0, 376.0, 240.0, Eigen::Vector4d::Zero());
}

// EuRoC cam0 intrinsics and distortion: the prediction must go through the distortion model.
PinholeRadtanCamera EurocCamera() {
  return PinholeRadtanCamera(kWidth, kHeight, 458.654, 457.296, 367.215, 248.375,
                             Eigen::Vector4d(-0.28340811, 0.07395907, 0.00019359, 1.76187114e-05));
}

cv::Mat BlurredNoise(int width, int height, double sigma, std::mt19937* rng) {
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  cv::Mat noise(height, width, CV_32F);
  for (int y = 0; y < height; ++y) {
    float* row = noise.ptr<float>(y);
    for (int x = 0; x < width; ++x) row[x] = u(*rng);
  }
  cv::Mat blurred, mean, stddev;
  cv::GaussianBlur(noise, blurred, cv::Size(), sigma);
  cv::meanStdDev(blurred, mean, stddev);
  return (blurred - mean.at<double>(0)) / stddev.at<double>(0);
}

// Smooth random texture (two scales of blurred noise), float, mean 128, std ~40, covering the
// image and kMargin around it. Smooth, so that cubic interpolation renders sub-pixel warps
// faithfully and the known warp is the truth to ~0.01 px.
cv::Mat Texture(uint32_t seed) {
  std::mt19937 rng(seed);
  const int w = kWidth + 2 * kMargin, h = kHeight + 2 * kMargin;
  cv::Mat t = BlurredNoise(w, h, 2.0, &rng) + 0.6 * BlurredNoise(w, h, 6.0, &rng);
  t = 128.0 + 35.0 * t;
  return t;
}

cv::Mat ToGray(const cv::Mat& f) {
  cv::Mat g;
  f.convertTo(g, CV_8U);  // rounds and saturates
  return g;
}

// Frame whose pixel q shows the texture at G q (G: frame → reference image coordinates, the
// reference image being Render(texture, identity)).
cv::Mat Render(const cv::Mat& texture, const Eigen::Matrix3d& G) {
  Eigen::Matrix3d to_texture = Eigen::Matrix3d::Identity();
  to_texture(0, 2) = to_texture(1, 2) = kMargin;
  const Eigen::Matrix3d M = to_texture * G;
  cv::Mat m(3, 3, CV_64F);
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) m.at<double>(r, c) = M(r, c);
  cv::Mat out;
  cv::warpPerspective(texture, out, m, cv::Size(kWidth, kHeight),
                      cv::INTER_CUBIC | cv::WARP_INVERSE_MAP, cv::BORDER_CONSTANT, 128.0);
  return out;
}

// The content of the reference frame moved by t (pixels).
cv::Mat Translated(const cv::Mat& texture, const Eigen::Vector2d& t) {
  Eigen::Matrix3d G = Eigen::Matrix3d::Identity();
  G(0, 2) = -t.x();
  G(1, 2) = -t.y();
  return Render(texture, G);
}

// The reference frame seen after rotating the camera by R_Cprev_Ccur (any scene maps by the
// infinite homography under a pure rotation), through the camera's distortion.
cv::Mat Rotated(const cv::Mat& reference, const PinholeRadtanCamera& camera,
                const Eigen::Matrix3d& R_Cprev_Ccur) {
  cv::Mat map_x(kHeight, kWidth, CV_32F), map_y(kHeight, kWidth, CV_32F);
  for (int y = 0; y < kHeight; ++y) {
    for (int x = 0; x < kWidth; ++x) {
      Eigen::Vector3d ray;
      Eigen::Vector2d uv(-1000.0, -1000.0);
      if (camera.Unproject(Eigen::Vector2d(x, y), &ray)) camera.Project(R_Cprev_Ccur * ray, &uv);
      map_x.at<float>(y, x) = static_cast<float>(uv.x());
      map_y.at<float>(y, x) = static_cast<float>(uv.y());
    }
  }
  cv::Mat out;
  cv::remap(reference, out, map_x, map_y, cv::INTER_CUBIC, cv::BORDER_CONSTANT, 128.0);
  return out;
}

// The untransformed frame of a texture.
cv::Mat Reference(uint32_t seed) {
  return ToGray(Render(Texture(seed), Eigen::Matrix3d::Identity()));
}

// A bumpy surface, 1.5 to 6 m deep, seen in frame 1 (depth as a function of the frame-1 pixel):
// enough depth variation that no second rigid motion explains the flow (a single plane would be
// explained by several, docs/vision.md "Limits").
double SurfaceDepth(const Eigen::Vector2d& q) {
  return 3.5 + 1.5 * std::sin(2.0 * M_PI * q.x() / 260.0) * std::cos(2.0 * M_PI * q.y() / 210.0) +
         1.0 * std::cos(2.0 * M_PI * q.x() / 700.0);
}

// Where the surface point seen at frame-1 pixel q was in frame 0, the camera having moved by
// (R_C0_C1, p_C0_C1) between the frames.
Eigen::Vector2d SourceInFrame0(const PinholeRadtanCamera& camera, const Eigen::Vector2d& q,
                               const Eigen::Matrix3d& R_C0_C1, const Eigen::Vector3d& p_C0_C1) {
  Eigen::Vector3d ray;
  Eigen::Vector2d p(-1000.0, -1000.0);
  if (camera.Unproject(q, &ray)) camera.Project(R_C0_C1 * (SurfaceDepth(q) * ray) + p_C0_C1, &p);
  return p;
}

// The frame-1 pixel of the surface point at frame-0 pixel p (fixed-point iteration: the map is
// close to the identity).
Eigen::Vector2d WhereInFrame1(const PinholeRadtanCamera& camera, const Eigen::Vector2d& p,
                              const Eigen::Matrix3d& R_C0_C1, const Eigen::Vector3d& p_C0_C1) {
  Eigen::Vector2d q = p;
  for (int i = 0; i < 50; ++i) q += p - SourceInFrame0(camera, q, R_C0_C1, p_C0_C1);
  return q;
}

cv::Mat Moved(const cv::Mat& reference, const PinholeRadtanCamera& camera,
              const Eigen::Matrix3d& R_C0_C1, const Eigen::Vector3d& p_C0_C1) {
  cv::Mat map_x(kHeight, kWidth, CV_32F), map_y(kHeight, kWidth, CV_32F);
  for (int y = 0; y < kHeight; ++y) {
    for (int x = 0; x < kWidth; ++x) {
      const Eigen::Vector2d p = SourceInFrame0(camera, Eigen::Vector2d(x, y), R_C0_C1, p_C0_C1);
      map_x.at<float>(y, x) = static_cast<float>(p.x());
      map_y.at<float>(y, x) = static_cast<float>(p.y());
    }
  }
  cv::Mat out;
  cv::remap(reference, out, map_x, map_y, cv::INTER_CUBIC, cv::BORDER_CONSTANT, 128.0);
  return out;
}

double Percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const size_t i = std::min(v.size() - 1, static_cast<size_t>(p * (v.size() - 1) + 0.5));
  return v[i];
}

double Median(const std::vector<double>& v) { return Percentile(v, 0.5); }

bool InRect(const Eigen::Vector2d& uv, const cv::Rect& r, double margin) {
  return uv.x() >= r.x - margin && uv.x() < r.x + r.width + margin && uv.y() >= r.y - margin &&
         uv.y() < r.y + r.height + margin;
}

bool InImage(const Eigen::Vector2d& uv, double border) {
  return uv.x() >= border && uv.y() >= border && uv.x() < kWidth - 1 - border &&
         uv.y() < kHeight - 1 - border;
}

// One feature of the first frame and, when its track survived, its position in the second.
struct Pair {
  Eigen::Vector2d uv0;
  bool tracked = false;
  Eigen::Vector2d uv1 = Eigen::Vector2d::Zero();
};

struct PairResult {
  std::vector<Pair> pairs;
  TrackedFrame second;
};

PairResult TrackPair(FeatureTracker* tracker, const cv::Mat& f0, const cv::Mat& f1,
                     const Eigen::Matrix3d* R_Cprev_Ccur = nullptr) {
  const TrackedFrame first = tracker->Track(0, f0);
  PairResult result;
  result.second = tracker->Track(kFrameNs, f1, R_Cprev_Ccur);
  std::map<int64_t, Eigen::Vector2d> second;
  for (const FeatureObservation& f : result.second.features) second[f.track_id] = f.uv;
  for (const FeatureObservation& f : first.features) {
    Pair p;
    p.uv0 = f.uv;
    const auto it = second.find(f.track_id);
    if (it != second.end()) {
      p.tracked = true;
      p.uv1 = it->second;
    }
    result.pairs.push_back(p);
  }
  return result;
}

TEST(FeatureTrackerOptionsTest, DefaultsAreValid) {
  std::string why;
  EXPECT_TRUE(FeatureTrackerOptions{}.IsValid(&why)) << why;
  EXPECT_TRUE(FeatureTrackerOptions{}.IsValid(nullptr));
}

TEST(FeatureTrackerOptionsTest, RejectsBadValuesNamingTheField) {
  struct Case {
    const char* field;
    void (*set)(FeatureTrackerOptions*);
  };
  const Case cases[] = {
      {"grid_cols", [](FeatureTrackerOptions* o) { o->grid_cols = 0; }},
      {"features_per_cell", [](FeatureTrackerOptions* o) { o->features_per_cell = 0; }},
      {"min_distance_px", [](FeatureTrackerOptions* o) { o->min_distance_px = -1.0; }},
      {"min_distance_px", [](FeatureTrackerOptions* o) { o->min_distance_px = NAN; }},
      {"quality_level", [](FeatureTrackerOptions* o) { o->quality_level = 0.0; }},
      {"quality_level", [](FeatureTrackerOptions* o) { o->quality_level = 1.5; }},
      {"block_size", [](FeatureTrackerOptions* o) { o->block_size = 0; }},
      {"border_px", [](FeatureTrackerOptions* o) { o->border_px = -1; }},
      {"klt_window_px", [](FeatureTrackerOptions* o) { o->klt_window_px = 20; }},
      {"klt_window_px", [](FeatureTrackerOptions* o) { o->klt_window_px = 1; }},
      {"klt_pyramid_levels", [](FeatureTrackerOptions* o) { o->klt_pyramid_levels = -1; }},
      {"klt_pyramid_levels", [](FeatureTrackerOptions* o) { o->klt_pyramid_levels = 9; }},
      {"klt_max_iterations", [](FeatureTrackerOptions* o) { o->klt_max_iterations = 0; }},
      {"klt_epsilon_px", [](FeatureTrackerOptions* o) { o->klt_epsilon_px = 0.0; }},
      {"fb_threshold_px", [](FeatureTrackerOptions* o) { o->fb_threshold_px = 0.0; }},
      {"fb_threshold_px", [](FeatureTrackerOptions* o) { o->fb_threshold_px = INFINITY; }},
      {"ransac_threshold_px", [](FeatureTrackerOptions* o) { o->ransac_threshold_px = -1.0; }},
      {"ransac_confidence", [](FeatureTrackerOptions* o) { o->ransac_confidence = 1.0; }},
      {"ransac_min_tracks", [](FeatureTrackerOptions* o) { o->ransac_min_tracks = 4; }},
      {"ransac_max_iterations", [](FeatureTrackerOptions* o) { o->ransac_max_iterations = 0; }},
      {"keyframe_parallax_px", [](FeatureTrackerOptions* o) { o->keyframe_parallax_px = 0.0; }},
      {"keyframe_min_tracked", [](FeatureTrackerOptions* o) { o->keyframe_min_tracked = -1; }},
      {"keyframe_max_interval_s",
       [](FeatureTrackerOptions* o) { o->keyframe_max_interval_s = 0.0; }},
  };
  for (const Case& c : cases) {
    FeatureTrackerOptions options;
    c.set(&options);
    std::string why;
    EXPECT_FALSE(options.IsValid(&why)) << c.field;
    EXPECT_NE(why.find(c.field), std::string::npos) << c.field << ": " << why;
  }
}

TEST(FeatureTrackerTest, RejectsWrongImagesAndTimes) {
  FeatureTracker tracker(PinholeCamera());
  EXPECT_THROW(tracker.Track(0, cv::Mat(kHeight, kWidth + 1, CV_8U, cv::Scalar(0))), InputError);
  EXPECT_THROW(tracker.Track(0, cv::Mat(kHeight, kWidth, CV_8UC3, cv::Scalar(0))), InputError);
  const cv::Mat frame = Reference(1);
  tracker.Track(kFrameNs, frame);
  EXPECT_THROW(tracker.Track(kFrameNs, frame), InputError);
  EXPECT_THROW(tracker.Track(0, frame), InputError);
  EXPECT_NO_THROW(tracker.Track(2 * kFrameNs, frame));
  EXPECT_THROW(ReadGrayImage("/nonexistent/vikd/image.png"), InputError);
}

TEST(FeatureTrackerTest, DetectsOnTheGridWithMinimumDistance) {
  const FeatureTrackerOptions options;
  FeatureTracker tracker(PinholeCamera(), options);
  const TrackedFrame frame = tracker.Track(0, Reference(2));
  const int cells = options.grid_cols * options.grid_rows;
  // A rich texture fills (nearly) every cell.
  EXPECT_GE(frame.features.size(), static_cast<size_t>(0.9 * cells * options.features_per_cell));
  EXPECT_LE(frame.features.size(), static_cast<size_t>(cells * options.features_per_cell));
  EXPECT_EQ(frame.stats.new_tracks, static_cast<int>(frame.features.size()));
  EXPECT_TRUE(frame.is_keyframe);
  for (size_t i = 0; i < frame.features.size(); ++i) {
    EXPECT_EQ(frame.features[i].track_id, static_cast<int64_t>(i));
    EXPECT_EQ(frame.track_lengths[i], 1);
    EXPECT_TRUE(InImage(frame.features[i].uv, options.border_px - 1));
    for (size_t j = 0; j < i; ++j) {
      // circle rasterisation: a pixel less than the radius away may be free
      EXPECT_GE((frame.features[i].uv - frame.features[j].uv).norm(), options.min_distance_px - 1);
    }
  }
}

TEST(FeatureTrackerTest, SubPixelTranslationsOverSeveralFrames) {
  const cv::Mat texture = Texture(3);
  const std::vector<Eigen::Vector2d> shifts = {{0.0, 0.0},  {0.3, 0.2},  {1.1, -0.45},
                                               {2.35, 0.7}, {3.05, 1.6}, {4.5, 1.25}};
  const FeatureTrackerOptions options;
  FeatureTracker tracker(PinholeCamera(), options);
  std::map<int64_t, Eigen::Vector2d> first;
  std::vector<double> errors;
  size_t survivors = 0;
  for (size_t k = 0; k < shifts.size(); ++k) {
    const TrackedFrame frame =
        tracker.Track(static_cast<Timestamp>(k) * kFrameNs, ToGray(Translated(texture, shifts[k])));
    survivors = 0;
    for (const FeatureObservation& f : frame.features) {
      if (k == 0) first[f.track_id] = f.uv;
      const auto it = first.find(f.track_id);
      if (it == first.end()) continue;
      ++survivors;
      if (k > 0) errors.push_back((f.uv - it->second - shifts[k]).norm());
    }
    if (k > 0) {
      EXPECT_EQ(frame.stats.lost_ransac, 0) << "frame " << k;
      EXPECT_EQ(frame.stats.lost_fb, 0) << "frame " << k;
    }
  }
  // Every track whose feature stays inside the border survives.
  size_t expected = 0;
  for (const auto& [id, uv] : first) {
    bool inside = true;
    for (const Eigen::Vector2d& t : shifts) inside = inside && InImage(uv + t, options.border_px);
    expected += inside;
  }
  const double median = Median(errors), p95 = Percentile(errors, 0.95);
  std::printf(
      "translation: %zu of %zu tracks (%zu expected) over %zu frames, error median %.4f px, "
      "p95 %.4f px\n",
      survivors, first.size(), expected, shifts.size(), median, p95);
  EXPECT_GE(survivors, expected);
  EXPECT_GE(expected, first.size() - 8);
  EXPECT_LT(median, 0.05);
  EXPECT_LT(p95, 0.1);
}

TEST(FeatureTrackerTest, SubPixelUnderAHomography) {
  const cv::Mat texture = Texture(4);
  // Frame 1 shows the reference warped by H (a slanted plane seen after a small motion):
  // rotation 1.5°, scale 1.015, translation (2.3, −1.7) px, slight perspective.
  const double a = 1.5 * M_PI / 180.0, s = 1.015;
  Eigen::Matrix3d H;
  H << s * std::cos(a), -s * std::sin(a), 2.3, s * std::sin(a), s * std::cos(a), -1.7, 2e-5, -1e-5,
      1.0;
  // Rotate and scale about the image centre, not the corner.
  Eigen::Matrix3d C = Eigen::Matrix3d::Identity();
  C(0, 2) = kWidth / 2.0;
  C(1, 2) = kHeight / 2.0;
  H = C * H * C.inverse();
  FeatureTracker tracker(PinholeCamera());
  const PairResult r = TrackPair(&tracker, ToGray(Render(texture, Eigen::Matrix3d::Identity())),
                                 ToGray(Render(texture, H.inverse())));
  std::vector<double> errors;
  size_t expected = 0;
  for (const Pair& p : r.pairs) {
    const Eigen::Vector2d truth = (H * p.uv0.homogeneous()).hnormalized();
    if (!InImage(truth, 12.0)) continue;
    ++expected;
    if (p.tracked) errors.push_back((p.uv1 - truth).norm());
  }
  const double median = Median(errors), p95 = Percentile(errors, 0.95);
  std::printf("homography: %zu of %zu tracked, error median %.4f px, p95 %.4f px, inliers %.3f\n",
              errors.size(), expected, median, p95, r.second.stats.inlier_ratio);
  EXPECT_GE(errors.size(), 0.95 * expected);
  EXPECT_LT(median, 0.1);
  EXPECT_LT(p95, 0.25);
}

TEST(FeatureTrackerTest, RansacRejectsAnIndependentlyMovingPatch) {
  // The camera moves forward and sideways over a bumpy surface and turns a little; a patch right
  // of the centre moves 4 px down instead, which no rigid motion of the camera explains.
  const PinholeRadtanCamera camera = PinholeCamera();
  const Eigen::Matrix3d R_C0_C1 =
      Eigen::AngleAxisd(0.004, Eigen::Vector3d(0.2, 1.0, 0.1).normalized()).toRotationMatrix();
  const Eigen::Vector3d p_C0_C1(-0.03, 0.005, 0.08);  // epipole at (204, 269) px, left of the patch
  const cv::Mat texture = Texture(5);
  const cv::Mat reference = Render(texture, Eigen::Matrix3d::Identity());
  const Eigen::Vector2d mover(0.0, 4.0);
  const cv::Rect patch(520, 120, 200, 240);
  cv::Mat f1 = Moved(reference, camera, R_C0_C1, p_C0_C1);
  Translated(texture, mover)(patch).copyTo(f1(patch));
  FeatureTracker tracker(camera);
  const PairResult r = TrackPair(&tracker, ToGray(reference), ToGray(f1));
  // Movers: their KLT window lies inside the patch in both frames; background: nowhere near it.
  int movers = 0, movers_kept = 0, still = 0, still_kept = 0;
  std::vector<double> errors;
  for (const Pair& p : r.pairs) {
    const Eigen::Vector2d truth = WhereInFrame1(camera, p.uv0, R_C0_C1, p_C0_C1);
    if (InRect(p.uv0 + mover, patch, -12.0) && InRect(p.uv0, patch, -12.0)) {
      ++movers;
      movers_kept += p.tracked;
    } else if (!InRect(truth, patch, 12.0) && !InRect(p.uv0, patch, 12.0) && InImage(truth, 12.0)) {
      ++still;
      still_kept += p.tracked;
      if (p.tracked) errors.push_back((p.uv1 - truth).norm());
    }
  }
  const FeatureTrackerFrameStats& st = r.second.stats;
  std::printf(
      "moving patch: %d of %d movers kept, %d of %d background kept (error median %.3f px); "
      "lost klt %d fb %d ransac %d, inlier ratio %.3f\n",
      movers_kept, movers, still_kept, still, Median(errors), st.lost_klt, st.lost_fb,
      st.lost_ransac, st.inlier_ratio);
  ASSERT_GE(movers, 8);
  EXPECT_TRUE(st.ransac_run);
  EXPECT_LE(movers_kept, 0.1 * movers);
  EXPECT_GE(still_kept, 0.95 * still);
  EXPECT_GE(st.lost_ransac, 0.9 * movers);
  EXPECT_LT(Median(errors), 0.1);
}

TEST(FeatureTrackerTest, ForwardBackwardCheckDropsAnOccludedRegion) {
  const cv::Mat texture = Texture(6);
  const Eigen::Vector2d shift(1.5, 0.5);
  const cv::Rect occluder(200, 120, 260, 200);
  cv::Mat f1 = Translated(texture, shift);
  // Something else in front: a texture unrelated to the scene.
  Translated(Texture(66), {0.0, 0.0})(occluder).copyTo(f1(occluder));
  FeatureTrackerOptions options;
  options.ransac = false;  // the forward-backward check alone
  FeatureTracker tracker(PinholeCamera(), options);
  const PairResult r = TrackPair(&tracker, ToGray(Translated(texture, {0.0, 0.0})), ToGray(f1));
  int hidden = 0, hidden_kept = 0, visible = 0, visible_kept = 0;
  for (const Pair& p : r.pairs) {
    if (InRect(p.uv0 + shift, occluder, -12.0)) {
      ++hidden;
      hidden_kept += p.tracked;
    } else if (!InRect(p.uv0 + shift, occluder, 12.0) && InImage(p.uv0 + shift, 12.0)) {
      ++visible;
      visible_kept += p.tracked;
    }
  }
  const FeatureTrackerFrameStats& st = r.second.stats;
  std::printf("occlusion: %d of %d hidden kept, %d of %d visible kept; lost klt %d fb %d\n",
              hidden_kept, hidden, visible_kept, visible, st.lost_klt, st.lost_fb);
  ASSERT_GE(hidden, 10);
  EXPECT_LE(hidden_kept, 0.1 * hidden);
  EXPECT_GE(visible_kept, 0.95 * visible);
  EXPECT_GE(st.lost_fb, 0.8 * hidden);
  EXPECT_EQ(st.lost_ransac, 0);
}

// Result of tracking one large rotation, with or without the rotation as a prior.
struct RotationRun {
  int expected = 0;
  int tracked = 0;
  double median_error_px = 0.0;
  double median_parallax_px = 0.0;
  bool keyframe = false;
};

RotationRun TrackRotation(bool predict, int pyramid_levels) {
  const PinholeRadtanCamera camera = EurocCamera();
  // 8° about an axis mostly through y (pan) with some tilt and roll: ~60 px of image motion.
  const Eigen::Matrix3d R_Cprev_Ccur =
      Eigen::AngleAxisd(8.0 * M_PI / 180.0, Eigen::Vector3d(0.3, 1.0, 0.2).normalized())
          .toRotationMatrix();
  const cv::Mat reference = Render(Texture(7), Eigen::Matrix3d::Identity());
  FeatureTrackerOptions options;
  options.klt_pyramid_levels = pyramid_levels;
  FeatureTracker tracker(camera, options);
  const PairResult r =
      TrackPair(&tracker, ToGray(reference), ToGray(Rotated(reference, camera, R_Cprev_Ccur)),
                predict ? &R_Cprev_Ccur : nullptr);
  RotationRun run;
  std::vector<double> errors;
  for (const Pair& p : r.pairs) {
    Eigen::Vector3d ray;
    Eigen::Vector2d truth;
    if (!camera.Unproject(p.uv0, &ray) || !camera.Project(R_Cprev_Ccur.transpose() * ray, &truth) ||
        !InImage(truth, 12.0)) {
      continue;
    }
    ++run.expected;
    if (p.tracked) errors.push_back((p.uv1 - truth).norm());
  }
  run.tracked = static_cast<int>(errors.size());
  run.median_error_px = Median(errors);
  run.median_parallax_px = r.second.stats.median_parallax_px;
  run.keyframe = r.second.is_keyframe;
  std::printf(
      "rotation 8 deg, %d pyramid levels, %s: %d of %d tracked, error median %.4f px, parallax "
      "%.2f px\n",
      pyramid_levels, predict ? "predicted" : "plain", run.tracked, run.expected,
      run.median_error_px, run.median_parallax_px);
  return run;
}

TEST(FeatureTrackerTest, RotationPredictionTracksALargeRotationThatPlainKltLoses) {
  // With one pyramid level KLT follows ~20 px; the rotation moves features by ~60 px.
  const RotationRun plain = TrackRotation(false, 1);
  const RotationRun predicted = TrackRotation(true, 1);
  ASSERT_GE(plain.expected, 60);
  EXPECT_LE(plain.tracked, 0.2 * plain.expected);
  EXPECT_GE(predicted.tracked, 0.95 * predicted.expected);
  EXPECT_LT(predicted.median_error_px, 0.1);
  // Even without a pyramid, the prediction leaves KLT only the sub-pixel rest.
  const RotationRun flat = TrackRotation(true, 0);
  EXPECT_GE(flat.tracked, 0.95 * flat.expected);
  EXPECT_LT(flat.median_error_px, 0.1);
  // The keyframe parallax has the rotation taken out: a pure rotation gives none.
  EXPECT_LT(predicted.median_parallax_px, 0.5);
  EXPECT_FALSE(predicted.keyframe);
}

TEST(FeatureTrackerTest, KeyframesOnParallaxAndTime) {
  const cv::Mat texture = Texture(8);
  FeatureTrackerOptions options;
  options.keyframe_parallax_px = 5.0;
  options.keyframe_max_interval_s = 0.5;
  FeatureTracker tracker(PinholeCamera(), options);
  // 1.2 px per frame: parallax 6 px after 5 frames (> 5 px, 4.8 after 4).
  std::vector<int> keyframes;
  for (int k = 0; k < 12; ++k) {
    const TrackedFrame f =
        tracker.Track(k * kFrameNs, ToGray(Translated(texture, Eigen::Vector2d(1.2 * k, 0.0))));
    if (f.is_keyframe) keyframes.push_back(k);
  }
  EXPECT_EQ(keyframes, (std::vector<int>{0, 5, 10}));
  // Standing still at 20 Hz: a keyframe every 0.5 s, i.e. every 10th frame.
  tracker.Reset();
  keyframes.clear();
  const cv::Mat still = ToGray(Translated(texture, {0.0, 0.0}));
  for (int k = 0; k < 25; ++k) {
    const TrackedFrame f = tracker.Track(k * kFrameNs, still);
    if (f.is_keyframe) keyframes.push_back(k);
    if (k > 0) {
      EXPECT_EQ(f.stats.new_tracks, 0);
    }
  }
  EXPECT_EQ(keyframes, (std::vector<int>{0, 10, 20}));
  EXPECT_EQ(tracker.totals().frames, 25);
  EXPECT_EQ(tracker.totals().keyframes, 3);
}

TEST(FeatureTrackerTest, IdsStayUniqueAcrossReset) {
  const cv::Mat frame = Reference(9);
  FeatureTracker tracker(PinholeCamera());
  const TrackedFrame a = tracker.Track(0, frame);
  tracker.Reset();
  const TrackedFrame b = tracker.Track(0, frame);
  ASSERT_FALSE(a.features.empty());
  ASSERT_EQ(a.features.size(), b.features.size());
  EXPECT_GT(b.features.front().track_id, a.features.back().track_id);
  EXPECT_EQ(b.features[0].uv, a.features[0].uv);
}

TEST(FeatureTrackerTest, DarkFrameLosesTracksAndRecovers) {
  // A blackout (the mine's): a black frame has no corners, so every track ends and none starts;
  // it is no keyframe either (a keyframe then would anchor nothing). The next lit frame starts
  // new tracks with new ids.
  const cv::Mat texture = Texture(10);
  FeatureTracker tracker(PinholeCamera());
  const TrackedFrame lit = tracker.Track(0, ToGray(Translated(texture, {0.0, 0.0})));
  const TrackedFrame dark = tracker.Track(kFrameNs, cv::Mat(kHeight, kWidth, CV_8U, cv::Scalar(0)));
  EXPECT_TRUE(dark.features.empty());
  EXPECT_EQ(dark.stats.lost_klt + dark.stats.lost_fb + dark.stats.lost_ransac,
            static_cast<int>(lit.features.size()));
  EXPECT_FALSE(dark.is_keyframe);
  const TrackedFrame again = tracker.Track(2 * kFrameNs, ToGray(Translated(texture, {0.5, 0.0})));
  ASSERT_FALSE(again.features.empty());
  EXPECT_EQ(again.stats.tracked, 0);
  EXPECT_EQ(again.stats.new_tracks, static_cast<int>(again.features.size()));
  EXPECT_GT(again.features.front().track_id, lit.features.back().track_id);
  EXPECT_TRUE(again.is_keyframe);
}

TEST(FeatureTrackerTest, DeterministicOnTheSameInput) {
  const cv::Mat texture = Texture(11);
  std::vector<cv::Mat> frames;
  for (int k = 0; k < 5; ++k) {
    frames.push_back(ToGray(Translated(texture, Eigen::Vector2d(1.3 * k, -0.7 * k))));
  }
  std::vector<FeatureObservation> runs[2];
  for (auto& run : runs) {
    FeatureTracker tracker(PinholeCamera());
    for (int k = 0; k < 5; ++k) {
      const TrackedFrame f = tracker.Track(k * kFrameNs, frames[k]);
      run.insert(run.end(), f.features.begin(), f.features.end());
    }
  }
  ASSERT_EQ(runs[0].size(), runs[1].size());
  for (size_t i = 0; i < runs[0].size(); ++i) {
    EXPECT_EQ(runs[0][i].track_id, runs[1][i].track_id);
    EXPECT_EQ(runs[0][i].uv, runs[1][i].uv);
  }
}

using FrameTracks = std::map<int64_t, Eigen::Vector2d>;  // track id -> uv

Eigen::Vector3d Bearing(const PinholeRadtanCamera& camera, const Eigen::Vector2d& uv) {
  Eigen::Vector3d ray;
  EXPECT_TRUE(camera.Unproject(uv, &ray));
  return ray.normalized();
}

// R_Ck_C0: the rotation that best maps frame 0's bearings onto frame k's (Kabsch), over the
// tracks both frames share.
Eigen::Matrix3d FitRotation(const PinholeRadtanCamera& camera, const FrameTracks& f0,
                            const FrameTracks& fk) {
  Eigen::Matrix3d H = Eigen::Matrix3d::Zero();
  for (const auto& [id, uv] : fk) {
    const auto it = f0.find(id);
    if (it != f0.end()) H += Bearing(camera, it->second) * Bearing(camera, uv).transpose();
  }
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(H, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
  D(2, 2) = (svd.matrixV() * svd.matrixU().transpose()).determinant() < 0 ? -1.0 : 1.0;
  return svd.matrixV() * D * svd.matrixU().transpose();
}

// The 95 real EuRoC V1_01 frames: the MAV stands on the floor, so the tracks should stay where
// they were first seen. The camera does turn a little (0.1-0.2 deg, ~1.7 px over the last
// 1.5 s), so besides the raw distance from the first position the test measures the distance
// from where the best-fitting camera rotation puts the feature: KLT's accumulated error on real
// noise and texture (plus the parallax of any translation, which is tiny here).
TEST(FeatureTrackerRealTest, EurocMicroTracksSurviveAndStayPut) {
  VIKD_REQUIRE_SHARED("data/euroc_v1_01_micro/cam0/data.csv");
  const Sequence seq = ReadSequence(vikd::testing::SharedPath("data/euroc_v1_01_micro"));
  ASSERT_EQ(seq.images.size(), 95u);
  const PinholeRadtanCamera camera(seq.calibration.cameras.at(0));
  FeatureTracker tracker(camera);
  std::vector<FrameTracks> frames;
  size_t features = 0;
  for (const CameraFrame& image : seq.images) {
    const TrackedFrame frame = tracker.Track(image.t_ns, ReadGrayImage(image.image_path));
    frames.emplace_back();
    for (const FeatureObservation& f : frame.features) frames.back()[f.track_id] = f.uv;
    features += frame.features.size();
  }
  const size_t n = frames.size();
  std::vector<Eigen::Matrix3d> R_Ck_C0(n);
  for (size_t k = 0; k < n; ++k) R_Ck_C0[k] = FitRotation(camera, frames[0], frames[k]);

  // Per track of the first frame that lives through all frames: the largest distance from its
  // first position, raw and from where the rotation puts it.
  std::vector<double> drift, residual;
  for (const auto& [id, uv0] : frames[0]) {
    double d = 0.0, r = 0.0;
    bool alive = true;
    for (size_t k = 1; k < n && alive; ++k) {
      const auto it = frames[k].find(id);
      alive = it != frames[k].end();
      if (!alive) break;
      Eigen::Vector2d predicted;
      ASSERT_TRUE(camera.Project(R_Ck_C0[k] * Bearing(camera, uv0), &predicted));
      d = std::max(d, (it->second - uv0).norm());
      r = std::max(r, (it->second - predicted).norm());
    }
    if (!alive) continue;
    drift.push_back(d);
    residual.push_back(r);
  }
  const FeatureTrackerTotals& t = tracker.totals();
  const double survival = static_cast<double>(drift.size()) / frames[0].size();
  const double angle_deg = Eigen::AngleAxisd(R_Ck_C0.back()).angle() * 180.0 / M_PI;
  std::printf(
      "EuRoC micro: %zu first-frame tracks, %zu (%.1f %%) survive all %zu frames; %.1f "
      "features/frame; lost klt %lld fb %lld ransac %lld; RANSAC in %lld frames, inlier ratio "
      "%.4f; %lld keyframes; "
      "%.2f ms/frame mean, %.2f max\n",
      frames[0].size(), drift.size(), 100.0 * survival, n, static_cast<double>(features) / n,
      static_cast<long long>(t.lost_klt), static_cast<long long>(t.lost_fb),
      static_cast<long long>(t.lost_ransac), static_cast<long long>(t.ransac_frames),
      t.InlierRatio(), static_cast<long long>(t.keyframes), t.MeanMs(), t.max_ms);
  std::printf(
      "EuRoC micro: camera rotation at the last frame %.3f deg; largest distance of a surviving "
      "track from its first position: median %.3f px, p95 %.3f px; from the rotated first "
      "position: median %.3f px, p95 %.3f px\n",
      angle_deg, Median(drift), Percentile(drift, 0.95), Median(residual),
      Percentile(residual, 0.95));
  // Bounds: measured (docs/vision.md) plus margin.
  EXPECT_GE(frames[0].size(), 80u);                    // 95
  EXPECT_GE(static_cast<double>(features) / n, 80.0);  // 97.6
  EXPECT_GE(survival, 0.9);                            // 0.989
  EXPECT_LT(Median(drift), 2.5);                       // 1.73 (the camera turns)
  EXPECT_LT(Percentile(drift, 0.95), 3.0);             // 2.06
  EXPECT_LT(Median(residual), 0.3);                    // 0.158
  EXPECT_LT(Percentile(residual, 0.95), 0.6);          // 0.378
  EXPECT_LE(t.lost_fb + t.lost_ransac, 10);            // 0
}

}  // namespace
}  // namespace vikd
