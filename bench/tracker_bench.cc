// Image front-end (FeatureTracker, docs/vision.md): time per 752x480 frame, on the 95 real
// EuRoC frames of ../shared/data/euroc_v1_01_micro and on a synthetic textured image moving by a
// sub-pixel shift per frame. Counters: features per frame and the stages' mean times [ms].
// Run: vikd_tracker_bench --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
// (the same rows are in vikd_bench --benchmark_filter=Tracker).
// The argument is OpenCV's thread count: 1 (sequential) or -1 (OpenCV's default).
#include <benchmark/benchmark.h>

#include <filesystem>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <random>
#include <string>
#include <vector>

#include "vikd/io/sequence.h"
#include "vikd/vision/feature_tracker.h"

namespace vikd {
namespace {

constexpr Timestamp kFrameNs = 50'000'000;  // 20 Hz

struct Frames {
  std::vector<cv::Mat> images;
  std::vector<Timestamp> t_ns;
};

// Tracks the frames in a loop (restarting the tracker at the end of the list), one frame per
// benchmark iteration.
void RunTracker(benchmark::State& state, const PinholeRadtanCamera& camera, const Frames& frames) {
  const int threads_before = cv::getNumThreads();
  cv::setNumThreads(static_cast<int>(state.range(0)));
  FeatureTracker tracker(camera);
  size_t k = 0;
  double features = 0.0, track_ms = 0.0, ransac_ms = 0.0, detect_ms = 0.0;
  for (auto _ : state) {
    if (k == frames.images.size()) {
      tracker.Reset();
      k = 0;
    }
    const TrackedFrame out = tracker.Track(frames.t_ns[k], frames.images[k]);
    benchmark::DoNotOptimize(out.features.data());
    features += static_cast<double>(out.features.size());
    track_ms += out.stats.track_ms;
    ransac_ms += out.stats.ransac_ms;
    detect_ms += out.stats.detect_ms;
    ++k;
  }
  cv::setNumThreads(threads_before);
  const double n = static_cast<double>(state.iterations());
  state.counters["features"] = features / n;
  state.counters["track_ms"] = track_ms / n;
  state.counters["ransac_ms"] = ransac_ms / n;
  state.counters["detect_ms"] = detect_ms / n;
  state.SetItemsProcessed(state.iterations());
  state.SetLabel(state.range(0) == 1 ? "1 OpenCV thread" : "OpenCV default threads");
}

void BM_TrackerEurocMicro(benchmark::State& state) {
  const std::string dir = std::string(VIKD_SHARED_DIR) + "/data/euroc_v1_01_micro";
  if (!std::filesystem::exists(dir + "/cam0/data.csv")) {
    state.SkipWithError(("real data not available: " + dir + " is absent").c_str());
    return;
  }
  static const Sequence seq = ReadSequence(dir);
  static const Frames frames = [] {
    Frames f;
    for (const CameraFrame& image : seq.images) {
      f.images.push_back(ReadGrayImage(image.image_path));
      f.t_ns.push_back(image.t_ns);
    }
    return f;
  }();
  RunTracker(state, PinholeRadtanCamera(seq.calibration.cameras.at(0)), frames);
}
BENCHMARK(BM_TrackerEurocMicro)->Arg(1)->Arg(-1)->Unit(benchmark::kMillisecond);

// Smoothed noise, moving by (0.37, 0.21) px per frame over 40 frames.
Frames SyntheticFrames() {
  constexpr int kWidth = 752, kHeight = 480, kMargin = 40, kCount = 40;
  std::mt19937 rng(1);
  std::uniform_real_distribution<float> u(0.0f, 255.0f);
  cv::Mat noise(kHeight + 2 * kMargin, kWidth + 2 * kMargin, CV_32F);
  for (int y = 0; y < noise.rows; ++y) {
    for (int x = 0; x < noise.cols; ++x) noise.at<float>(y, x) = u(rng);
  }
  cv::Mat texture;
  cv::GaussianBlur(noise, texture, cv::Size(), 2.0);
  cv::normalize(texture, texture, 0.0, 255.0, cv::NORM_MINMAX);
  Frames f;
  for (int k = 0; k < kCount; ++k) {
    const cv::Matx23d M(1.0, 0.0, kMargin - 0.37 * k, 0.0, 1.0, kMargin - 0.21 * k);
    cv::Mat frame;
    cv::warpAffine(texture, frame, M, cv::Size(kWidth, kHeight),
                   cv::INTER_CUBIC | cv::WARP_INVERSE_MAP);
    frame.convertTo(frame, CV_8U);
    f.images.push_back(frame);
    f.t_ns.push_back(k * kFrameNs);
  }
  return f;
}

void BM_TrackerSynthetic(benchmark::State& state) {
  static const Frames frames = SyntheticFrames();
  const PinholeRadtanCamera camera(752, 480, 458.654, 457.296, 367.215, 248.375,
                                   Eigen::Vector4d(-0.28340811, 0.07395907, 0.00019359, 1.76e-05));
  RunTracker(state, camera, frames);
}
BENCHMARK(BM_TrackerSynthetic)->Arg(1)->Arg(-1)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace vikd
