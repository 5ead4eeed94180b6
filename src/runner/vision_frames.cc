#include "vision_frames.h"

#include <algorithm>
#include <string>
#include <unordered_map>

#include "vikd/core/error.h"
#include "vikd/imu/gyro_integration.h"
#include "vikd/vision/feature_tracker.h"

namespace vikd {

const CameraCalibration& VisionCamera(const Sequence& seq, const EstimatorConfig& config) {
  for (const CameraCalibration& c : seq.calibration.cameras) {
    if (c.id == config.vision.camera_id) return c;
  }
  throw InputError(
      seq.calibration.path.empty() ? seq.dir + "/calibration.yaml" : seq.calibration.path, 0,
      "cameras",
      config.preset + " needs camera " + std::to_string(config.vision.camera_id) +
          " in calibration.yaml (vision_camera_id)");
}

// The front-end's state: the tracker, the images still to track and what the totals need.
struct VisionFrameSource::Tracking {
  Tracking(const Sequence& s, const CameraCalibration& calibration, const EstimatorConfig& config)
      : seq(s),
        R_I_C(ImuFromCamera(s.calibration.imu, calibration).linear()),
        tracker(PinholeRadtanCamera(calibration), config.frontend, config.vision.camera_id) {}
  const Sequence& seq;
  const Eigen::Matrix3d R_I_C;
  FeatureTracker tracker;
  std::vector<const CameraFrame*> images;
  size_t next = 0;
  size_t imu_cursor = 0;
  int64_t predicted = 0;
  int64_t features = 0;  // tracked, summed over frames
  std::unordered_map<int64_t, int> track_length;
};

VisionFrameSource::VisionFrameSource(const Sequence& seq, const EstimatorConfig& config) {
  if (config.vision_keyframe_nodes) keyframes_.emplace(config.vision_keyframes);
  const int cam = config.vision.camera_id;
  if (seq.HasFeatures()) {
    // features.csv: rows of a frame are consecutive (docs/formats.md).
    for (const FeatureObservation& f : seq.features) {
      if (f.camera_id != cam) continue;
      if (frames_.empty() || frames_.back().t_ns != f.t_ns) {
        frames_.emplace_back();
        frames_.back().t_ns = f.t_ns;
        frames_.back().camera_id = cam;
      }
      frames_.back().features.push_back(f);
    }
    for (const FeatureFrame& f : frames_) times_.push_back(f.t_ns);
    ready_ = frames_.size();
    return;
  }
  tracking_ = std::make_unique<Tracking>(seq, VisionCamera(seq, config), config);
  for (const CameraFrame& image : seq.images) {
    if (image.camera_id != cam) continue;
    tracking_->images.push_back(&image);
    times_.push_back(image.t_ns);
  }
  if (times_.empty()) {
    throw InputError(seq.dir, 0, "features.csv",
                     config.preset + " needs features.csv or images of camera " +
                         std::to_string(cam) + " (cam" + std::to_string(cam) + "/)");
  }
  frames_.resize(times_.size());
  if (config.frontend_thread) thread_ = std::thread([this] { RunThread(); });
}

VisionFrameSource::~VisionFrameSource() {
  if (thread_.joinable()) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      stop_ = true;
    }
    thread_.join();
  }
}

bool VisionFrameSource::TrackNext() {
  Tracking& t = *tracking_;
  if (t.next >= t.images.size()) return false;
  const size_t f = t.next++;
  const CameraFrame& image = *t.images[f];
  // KLT seeded with the gyro's rotation since the previous frame (none across IMU gaps).
  Eigen::Matrix3d R_Iprev_Icur, R_Cprev_Ccur;
  const bool rotation = f > 0 && GyroRotation(t.seq.imu, t.images[f - 1]->t_ns, image.t_ns,
                                              FromSeconds(0.05), &R_Iprev_Icur, &t.imu_cursor);
  if (rotation) R_Cprev_Ccur = t.R_I_C.transpose() * R_Iprev_Icur * t.R_I_C;
  const TrackedFrame tracked = t.tracker.Track(image.t_ns, ReadGrayImage(image.image_path),
                                               rotation ? &R_Cprev_Ccur : nullptr);
  t.predicted += tracked.stats.predicted ? 1 : 0;
  t.features += static_cast<int64_t>(tracked.features.size());
  for (size_t i = 0; i < tracked.features.size(); ++i) {
    t.track_length[tracked.features[i].track_id] = tracked.track_lengths[i];
  }
  FeatureFrame& frame = frames_[f];
  frame.t_ns = image.t_ns;
  frame.camera_id = image.camera_id;
  frame.features = tracked.features;
  return true;
}

void VisionFrameSource::RunThread() {
  try {
    for (;;) {
      {
        std::lock_guard<std::mutex> lock(mutex_);
        if (stop_) return;
      }
      const bool more = TrackNext();
      {
        std::lock_guard<std::mutex> lock(mutex_);
        if (more) ++ready_;
      }
      ready_cv_.notify_all();
      if (!more) return;
    }
  } catch (...) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      error_ = std::current_exception();
    }
    ready_cv_.notify_all();
  }
}

const FeatureFrame& VisionFrameSource::Next(size_t f, bool* node_frame) {
  if (thread_.joinable()) {
    std::unique_lock<std::mutex> lock(mutex_);
    ready_cv_.wait(lock, [&] { return ready_ > f || error_ != nullptr; });
    if (ready_ <= f) std::rethrow_exception(error_);
  } else {
    while (ready_ <= f && TrackNext()) ++ready_;
  }
  const FeatureFrame& frame = frames_[f];
  *node_frame = keyframes_ ? keyframes_->Add(frame) : true;
  node_frames_ += *node_frame ? 1 : 0;
  return frame;
}

void VisionFrameSource::AddStatistics(EstimatorStatistics* stats) {
  if (thread_.joinable()) thread_.join();
  if (tracking_ == nullptr) {
    stats->Add("vision_node_frames", static_cast<double>(node_frames_));
    return;
  }
  const FeatureTrackerTotals& totals = tracking_->tracker.totals();
  std::vector<int> lengths;
  for (const auto& [id, length] : tracking_->track_length) lengths.push_back(length);
  std::sort(lengths.begin(), lengths.end());
  stats->Add("frontend_frames", static_cast<double>(totals.frames));
  stats->Add("frontend_keyframes", static_cast<double>(totals.keyframes));
  stats->Add("frontend_predicted_frames", static_cast<double>(tracking_->predicted));
  stats->Add("frontend_tracks", static_cast<double>(lengths.size()));
  stats->Add("frontend_features_per_frame",
             totals.frames > 0 ? static_cast<double>(tracking_->features) / totals.frames : 0.0);
  stats->Add("frontend_median_track_length", lengths.empty() ? 0.0 : lengths[lengths.size() / 2]);
  stats->Add("frontend_inlier_ratio", totals.InlierRatio());
  stats->Add("frontend_lost_klt", static_cast<double>(totals.lost_klt));
  stats->Add("frontend_lost_fb", static_cast<double>(totals.lost_fb));
  stats->Add("frontend_lost_ransac", static_cast<double>(totals.lost_ransac));
  stats->Add("frontend_lost_affine", static_cast<double>(totals.lost_affine));
  stats->Add("frontend_mean_ms", totals.MeanMs());
  stats->Add("frontend_max_ms", totals.max_ms);
  stats->Add("vision_node_frames", static_cast<double>(node_frames_));
}

}  // namespace vikd
