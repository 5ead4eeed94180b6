#include "vikd/vision/feature_tracker.h"

#include <glog/logging.h>

#include <Eigen/SVD>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

#include "vikd/core/error.h"

namespace vikd {
namespace {

using Clock = std::chrono::steady_clock;

double MsSince(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

double Median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  const auto mid = v.begin() + v.size() / 2;
  std::nth_element(v.begin(), mid, v.end());
  return *mid;
}

double Distance(const cv::Point2f& a, const cv::Point2f& b) {
  return std::hypot(static_cast<double>(a.x - b.x), static_cast<double>(a.y - b.y));
}

struct Corner {
  float response;
  cv::Point2f uv;
};

}  // namespace

bool FeatureTrackerOptions::IsValid(std::string* why) const {
  auto fail = [why](const std::string& msg) {
    if (why != nullptr) *why = msg;
    return false;
  };
  if (affine_patch_half_px < 2 || affine_max_iterations < 1 || !(affine_max_rms > 0.0) ||
      !(affine_max_scale_change > 1.0) || !(affine_max_shift_px > 0.0) ||
      !(affine_min_step_px > 0.0)) {
    return fail(
        "affine_*: expected patch half >= 2, iterations >= 1, max rms > 0, max scale "
        "change > 1, max shift > 0, min step > 0");
  }
  if (grid_cols < 1 || grid_rows < 1) return fail("grid_cols, grid_rows: expected values >= 1");
  if (features_per_cell < 1) return fail("features_per_cell: expected a value >= 1");
  if (!(normalized_mean > 0.0 && normalized_mean < 255.0)) {
    return fail("normalized_mean: expected a grey level in (0, 255)");
  }
  if (!(max_exposure_gain >= 1.0)) return fail("max_exposure_gain: expected a value >= 1");
  if (!(min_distance_px >= 0.0) || !std::isfinite(min_distance_px)) {
    return fail("min_distance_px: expected a finite value >= 0");
  }
  if (!(quality_level > 0.0 && quality_level < 1.0)) {
    return fail("quality_level: expected a value in (0, 1)");
  }
  if (block_size < 1) return fail("block_size: expected a value >= 1");
  if (border_px < 0) return fail("border_px: expected a value >= 0");
  if (klt_window_px < 3 || klt_window_px % 2 == 0) {
    return fail("klt_window_px: expected an odd value >= 3");
  }
  if (klt_pyramid_levels < 0 || klt_pyramid_levels > 8) {
    return fail("klt_pyramid_levels: expected a value in [0, 8]");
  }
  if (klt_max_iterations < 1) return fail("klt_max_iterations: expected a value >= 1");
  if (!(klt_epsilon_px > 0.0)) return fail("klt_epsilon_px: expected a value > 0");
  if (!(fb_threshold_px > 0.0) || !std::isfinite(fb_threshold_px)) {
    return fail("fb_threshold_px: expected a finite value > 0");
  }
  if (!(ransac_threshold_px > 0.0) || !std::isfinite(ransac_threshold_px)) {
    return fail("ransac_threshold_px: expected a finite value > 0");
  }
  if (!(ransac_confidence > 0.0 && ransac_confidence < 1.0)) {
    return fail("ransac_confidence: expected a value in (0, 1)");
  }
  if (ransac_min_tracks < 5) return fail("ransac_min_tracks: expected a value >= 5");
  if (ransac_max_iterations < 1) return fail("ransac_max_iterations: expected a value >= 1");
  if (!(keyframe_parallax_px > 0.0)) return fail("keyframe_parallax_px: expected a value > 0");
  if (keyframe_min_tracked < 0) return fail("keyframe_min_tracked: expected a value >= 0");
  if (!(keyframe_max_interval_s > 0.0)) {
    return fail("keyframe_max_interval_s: expected a value > 0");
  }
  return true;
}

FeatureTracker::FeatureTracker(const PinholeRadtanCamera& camera,
                               const FeatureTrackerOptions& options, int camera_id)
    : camera_(camera), options_(options), camera_id_(camera_id) {
  std::string why;
  CHECK(options_.IsValid(&why)) << why;
  CHECK_GT(camera_.width(), 2 * options_.border_px) << "border_px leaves no image";
  CHECK_GT(camera_.height(), 2 * options_.border_px) << "border_px leaves no image";
  CHECK_LE(options_.grid_cols, camera_.width()) << "more grid columns than pixels";
  CHECK_LE(options_.grid_rows, camera_.height()) << "more grid rows than pixels";
}

void FeatureTracker::Reset() {
  tracks_.clear();
  has_previous_ = false;
  previous_pyramid_.clear();
  has_keyframe_ = false;
  rotation_since_keyframe_ = false;
  R_Ckf_Ccur_.setIdentity();
  has_reference_ = false;
  exhausted_at_.clear();
  totals_ = FeatureTrackerTotals{};
}

bool FeatureTracker::Inside(const cv::Point2f& uv) const {
  const float b = static_cast<float>(options_.border_px);
  return uv.x >= b && uv.y >= b && uv.x <= camera_.width() - 1 - b &&
         uv.y <= camera_.height() - 1 - b;
}

std::vector<cv::Point2f> FeatureTracker::RotatePixels(const std::vector<cv::Point2f>& uv,
                                                      const Eigen::Matrix3d& R_Cold_Cnew) const {
  const Eigen::Matrix3d R_Cnew_Cold = R_Cold_Cnew.transpose();
  std::vector<cv::Point2f> out = uv;
  for (size_t i = 0; i < uv.size(); ++i) {
    Eigen::Vector3d ray;
    Eigen::Vector2d moved;
    if (camera_.Unproject(Eigen::Vector2d(uv[i].x, uv[i].y), &ray) &&
        camera_.Project(R_Cnew_Cold * ray, &moved)) {
      out[i] = cv::Point2f(static_cast<float>(moved.x()), static_cast<float>(moved.y()));
    }
  }
  return out;
}

TrackedFrame FeatureTracker::Track(Timestamp t_ns, const cv::Mat& image,
                                   const Eigen::Matrix3d* R_Cprev_Ccur) {
  const Clock::time_point start = Clock::now();
  if (image.type() != CV_8UC1 || image.cols != camera_.width() || image.rows != camera_.height()) {
    throw InputError("image", 0, "",
                     "expected an 8-bit single-channel " + std::to_string(camera_.width()) + "x" +
                         std::to_string(camera_.height()) + " image (camera " +
                         std::to_string(camera_id_) + "), got type " +
                         std::to_string(image.type()) + " of " + std::to_string(image.cols) + "x" +
                         std::to_string(image.rows));
  }
  if (has_previous_ && t_ns <= t_previous_ns_) {
    throw InputError("image", 0, "t_ns",
                     "expected strictly increasing image times, got " + std::to_string(t_ns) +
                         " after " + std::to_string(t_previous_ns_));
  }
  TrackedFrame frame;
  frame.t_ns = t_ns;
  FeatureTrackerFrameStats& stats = frame.stats;

  // The pyramid (with derivatives) is built once per frame and kept for the next one, so each
  // image is smoothed and differentiated once although KLT runs forward and backward on it.
  // The image is copied, never referenced: the caller may reuse its buffer.
  Clock::time_point stage = Clock::now();
  // Exposure: KLT assumes constant brightness, and a frame-to-frame gain of 1 % already biases
  // it by hundredths of a pixel per frame, which chain along a track (docs/vision.md). Scaling
  // each frame to one mean grey removes a global gain.
  cv::Mat normalized;
  const cv::Mat& input = options_.normalize_exposure ? normalized : image;
  if (options_.normalize_exposure) {
    const double mean = std::max(cv::mean(image)[0], 1e-3);
    stats.exposure_gain = std::clamp(options_.normalized_mean / mean,
                                     1.0 / options_.max_exposure_gain, options_.max_exposure_gain);
    image.convertTo(normalized, CV_8U, stats.exposure_gain);
  }
  const cv::Size window(options_.klt_window_px, options_.klt_window_px);
  cv::buildOpticalFlowPyramid(input, pyramid_, window, options_.klt_pyramid_levels, true,
                              cv::BORDER_REFLECT_101, cv::BORDER_CONSTANT, false);
  if (options_.affine_refinement) PrepareAffineImages(input);
  if (has_previous_) {
    TrackFeatures(R_Cprev_Ccur, &stats);
    stats.track_ms = MsSince(stage);
    stage = Clock::now();
    if (options_.affine_refinement) RefineAgainstReferences(&stats);
    stats.affine_ms = MsSince(stage);
    stage = Clock::now();
    RejectWithRansac(&stats);
    stats.ransac_ms = MsSince(stage);
  } else {
    stats.track_ms = MsSince(stage);
  }
  stats.tracked = static_cast<int>(tracks_.size());

  stage = Clock::now();
  DetectFeatures(t_ns, input, &stats);
  if (options_.affine_refinement) CaptureReferences();
  stats.detect_ms = MsSince(stage);

  if (has_previous_ && R_Cprev_Ccur != nullptr) {
    R_Ckf_Ccur_ = R_Ckf_Ccur_ * *R_Cprev_Ccur;
  } else if (has_previous_) {
    rotation_since_keyframe_ = false;
  }
  frame.is_keyframe = DecideKeyframe(t_ns, &stats);
  if (frame.is_keyframe) MarkKeyframe(t_ns);

  frame.features.reserve(tracks_.size());
  frame.track_lengths.reserve(tracks_.size());
  for (const TrackState& track : tracks_) {
    FeatureObservation obs;
    obs.t_ns = t_ns;
    obs.camera_id = camera_id_;
    obs.track_id = track.id;
    obs.uv = Eigen::Vector2d(track.uv.x, track.uv.y);
    frame.features.push_back(obs);
    frame.track_lengths.push_back(track.length);
  }

  std::swap(previous_pyramid_, pyramid_);
  has_previous_ = true;
  t_previous_ns_ = t_ns;

  stats.total_ms = MsSince(start);
  totals_.frames += 1;
  totals_.keyframes += frame.is_keyframe ? 1 : 0;
  totals_.new_tracks += stats.new_tracks;
  totals_.lost_klt += stats.lost_klt;
  totals_.lost_fb += stats.lost_fb;
  totals_.lost_ransac += stats.lost_ransac;
  totals_.lost_affine += stats.lost_affine;
  totals_.total_ms += stats.total_ms;
  totals_.max_ms = std::max(totals_.max_ms, stats.total_ms);
  return frame;
}

void FeatureTracker::TrackFeatures(const Eigen::Matrix3d* R_Cprev_Ccur,
                                   FeatureTrackerFrameStats* stats) {
  if (tracks_.empty()) return;
  std::vector<cv::Point2f> previous(tracks_.size());
  for (size_t i = 0; i < tracks_.size(); ++i) previous[i] = tracks_[i].uv;

  const cv::Size window(options_.klt_window_px, options_.klt_window_px);
  const cv::TermCriteria criteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS,
                                  options_.klt_max_iterations, options_.klt_epsilon_px);
  const int levels = options_.klt_pyramid_levels;
  const bool predicted = R_Cprev_Ccur != nullptr;
  stats->predicted = predicted;

  // Forward: previous → current, started where the rotation puts each feature (or where it was).
  std::vector<cv::Point2f> current = predicted ? RotatePixels(previous, *R_Cprev_Ccur) : previous;
  std::vector<uchar> status;
  std::vector<float> error;
  cv::calcOpticalFlowPyrLK(previous_pyramid_, pyramid_, previous, current, status, error, window,
                           levels, criteria, cv::OPTFLOW_USE_INITIAL_FLOW);

  // Backward: current → previous for the survivors, started from the current positions rotated
  // back. Starting it at the known previous positions would make the check pass too easily.
  std::vector<size_t> forward_ok;
  std::vector<cv::Point2f> from;
  for (size_t i = 0; i < tracks_.size(); ++i) {
    if (status[i] != 0 && Inside(current[i])) {
      forward_ok.push_back(i);
      from.push_back(current[i]);
    }
  }
  stats->lost_klt = static_cast<int>(tracks_.size() - forward_ok.size());
  std::vector<cv::Point2f> back;
  if (!from.empty()) {
    back = predicted ? RotatePixels(from, R_Cprev_Ccur->transpose()) : from;
    cv::calcOpticalFlowPyrLK(pyramid_, previous_pyramid_, from, back, status, error, window, levels,
                             criteria, cv::OPTFLOW_USE_INITIAL_FLOW);
  }

  std::vector<TrackState> kept;
  kept.reserve(forward_ok.size());
  for (size_t k = 0; k < forward_ok.size(); ++k) {
    const size_t i = forward_ok[k];
    if (status[k] == 0 || Distance(back[k], previous[i]) > options_.fb_threshold_px) {
      ++stats->lost_fb;
      continue;
    }
    TrackState track = tracks_[i];
    track.uv_previous = previous[i];
    track.uv = current[i];
    track.length += 1;
    kept.push_back(track);
  }
  tracks_.swap(kept);
}

void FeatureTracker::PrepareAffineImages(const cv::Mat& image) {
  image.convertTo(image_f_, CV_32F);
  // Central differences, matching the bilinear sampling of the alignment.
  cv::Sobel(image_f_, gx_, CV_32F, 1, 0, 1, 0.5, 0.0, cv::BORDER_REPLICATE);
  cv::Sobel(image_f_, gy_, CV_32F, 0, 1, 1, 0.5, 0.0, cv::BORDER_REPLICATE);
}

void FeatureTracker::RefineAgainstReferences(FeatureTrackerFrameStats* stats) {
  const int half = options_.affine_patch_half_px;
  const double max_scale = options_.affine_max_scale_change;
  std::vector<TrackState> kept;
  kept.reserve(tracks_.size());
  for (TrackState& track : tracks_) {
    AffineAlignment a = track.affine;  // the previous frame's warp, moved to KLT's position
    const Eigen::Vector2d klt(track.uv.x, track.uv.y);
    a.t = klt;
    if (!AlignAffinePatch(image_f_, gx_, gy_, track.reference, half, options_.affine_max_iterations,
                          options_.affine_min_step_px, options_.affine_prior_weight, &a)) {
      ++stats->lost_affine;  // left the image or degenerate: nothing to measure it against
      continue;
    }
    const Eigen::Vector2d sv = Eigen::JacobiSVD<Eigen::Matrix2d>(a.A).singularValues();
    const cv::Point2f uv(static_cast<float>(a.t.x()), static_cast<float>(a.t.y()));
    // The checks apply to the last iterate also when it has not converged: a KLT position far
    // from where the reference fits is a jump onto other structure either way.
    if (a.rms > options_.affine_max_rms || (a.t - klt).norm() > options_.affine_max_shift_px ||
        sv[0] > max_scale || sv[1] < 1.0 / max_scale || !(a.gain > 0.25 && a.gain < 4.0) ||
        !Inside(uv)) {
      ++stats->lost_affine;
      continue;
    }
    using Unconverged = FeatureTrackerOptions::Unconverged;
    if (!a.converged && options_.affine_unconverged == Unconverged::kDrop) {
      ++stats->lost_affine;
      continue;
    }
    if (!a.converged && options_.affine_unconverged == Unconverged::kKeepKlt) {
      // Weak texture for the warp: keep KLT's position and the previous warp this frame.
      ++stats->affine_unconverged;
      kept.push_back(std::move(track));
      continue;
    }
    track.affine = a;
    track.uv = uv;
    kept.push_back(std::move(track));
  }
  tracks_.swap(kept);
}

void FeatureTracker::CaptureReferences() {
  std::vector<TrackState> kept;
  kept.reserve(tracks_.size());
  for (TrackState& track : tracks_) {
    if (track.reference.empty()) {
      track.affine = AffineAlignment();
      track.affine.t = Eigen::Vector2d(track.uv.x, track.uv.y);
      if (!SamplePatch(image_f_, track.affine.t, options_.affine_patch_half_px, &track.reference)) {
        continue;  // too near the border for a patch: not started
      }
    }
    kept.push_back(std::move(track));
  }
  tracks_.swap(kept);
}

void FeatureTracker::RejectWithRansac(FeatureTrackerFrameStats* stats) {
  if (!options_.ransac || static_cast<int>(tracks_.size()) < options_.ransac_min_tracks) return;
  // Epipolar geometry on undistorted normalised coordinates, so the threshold is in pixels of
  // the mean focal length whatever the distortion.
  std::vector<cv::Point2d> previous, current;
  std::vector<size_t> index;
  std::vector<TrackState> kept;
  double max_flow_px = 0.0;
  for (size_t i = 0; i < tracks_.size(); ++i) {
    Eigen::Vector3d ray_previous, ray_current;
    const TrackState& t = tracks_[i];
    if (!camera_.Unproject(Eigen::Vector2d(t.uv_previous.x, t.uv_previous.y), &ray_previous) ||
        !camera_.Unproject(Eigen::Vector2d(t.uv.x, t.uv.y), &ray_current)) {
      ++stats->lost_ransac;  // outside the calibrated field of view: no geometry to check
      continue;
    }
    previous.emplace_back(ray_previous.x(), ray_previous.y());
    current.emplace_back(ray_current.x(), ray_current.y());
    index.push_back(i);
    max_flow_px = std::max(max_flow_px, Distance(t.uv, t.uv_previous));
  }
  const double focal = 0.5 * (camera_.fx() + camera_.fy());
  std::vector<uchar> inlier(index.size(), 1);
  // When no track moved by the threshold, all of them fit "no motion" (any E = [t]x with R = I)
  // and the five-point solver would only fit noise; nothing can be an outlier then.
  if (static_cast<int>(index.size()) >= options_.ransac_min_tracks &&
      max_flow_px >= options_.ransac_threshold_px) {
    cv::Mat mask;
    const cv::Mat E = cv::findEssentialMat(
        previous, current, cv::Mat::eye(3, 3, CV_64F), cv::RANSAC, options_.ransac_confidence,
        options_.ransac_threshold_px / focal, options_.ransac_max_iterations, mask);
    if (!E.empty() && mask.total() == index.size()) {
      stats->ransac_run = true;
      for (size_t k = 0; k < index.size(); ++k) inlier[k] = mask.at<uchar>(static_cast<int>(k));
    }
  }
  int inliers = 0;
  for (size_t k = 0; k < index.size(); ++k) {
    if (inlier[k] != 0) {
      kept.push_back(tracks_[index[k]]);
      ++inliers;
    } else {
      ++stats->lost_ransac;
    }
  }
  if (stats->ransac_run) {
    const int tested = static_cast<int>(tracks_.size());
    stats->inlier_ratio = static_cast<double>(inliers) / tested;
    totals_.ransac_frames += 1;
    totals_.ransac_tested += tested;
    totals_.ransac_inliers += inliers;
  }
  tracks_.swap(kept);
}

cv::Rect FeatureTracker::Cell(int index) const {
  const int width = camera_.width(), height = camera_.height();
  const int cols = options_.grid_cols, rows = options_.grid_rows, b = options_.border_px;
  const int c = index % cols, r = index / cols;
  const int x0 = std::max(b, c * width / cols), x1 = std::min(width - b, (c + 1) * width / cols);
  const int y0 = std::max(b, r * height / rows), y1 = std::min(height - b, (r + 1) * height / rows);
  return cv::Rect(x0, y0, std::max(0, x1 - x0), std::max(0, y1 - y0));
}

void FeatureTracker::DetectFeatures(Timestamp t_ns, const cv::Mat& image,
                                    FeatureTrackerFrameStats* stats) {
  const int width = camera_.width(), height = camera_.height();
  const int cols = options_.grid_cols, rows = options_.grid_rows;
  // Free pixels: at least min_distance_px from every tracked feature.
  free_.create(height, width, CV_8U);
  free_.setTo(cv::Scalar(255));
  const int radius = static_cast<int>(std::ceil(options_.min_distance_px));
  std::vector<int> count(cols * rows, 0);
  for (const TrackState& track : tracks_) {
    const int c = std::clamp(static_cast<int>(track.uv.x) * cols / width, 0, cols - 1);
    const int r = std::clamp(static_cast<int>(track.uv.y) * rows / height, 0, rows - 1);
    ++count[r * cols + c];
    if (radius > 0) {
      cv::circle(free_, cv::Point(cvRound(track.uv.x), cvRound(track.uv.y)), radius, cv::Scalar(0),
                 cv::FILLED);
    }
  }
  // A cell that ran out of corners at its last detection (flat, or all taken) is skipped until
  // it loses a track or a keyframe clears the mark: on a still or slow camera nothing new can
  // have appeared there, and re-detecting it every frame is most of the cost.
  exhausted_at_.resize(count.size(), -1);
  std::vector<int> needy;
  for (int i = 0; i < cols * rows; ++i) {
    if (count[i] >= options_.features_per_cell || Cell(i).empty()) continue;
    if (exhausted_at_[i] >= 0 && count[i] >= exhausted_at_[i]) continue;
    needy.push_back(i);
  }
  if (needy.empty()) return;

  // The quality threshold is relative to the frame's strongest Shi-Tomasi response, but the
  // response of a whole frame costs more than tracking; so the strongest response is remembered
  // and only the cells that need features are computed. A whole frame refreshes it when there is
  // none, when it is older than keyframe_max_interval_s, or when half the cells need features
  // anyway. A stale, too high reference (the image got darker) detects less, loses tracks, and
  // so triggers the refresh itself.
  const bool whole = !has_reference_ || 2 * needy.size() >= count.size() ||
                     DeltaSeconds(t_reference_ns_, t_ns) >= options_.keyframe_max_interval_s;
  cv::Mat response, dilated;
  if (whole) {
    cv::cornerMinEigenVal(image, response, options_.block_size, 3);
    cv::dilate(response, dilated, cv::Mat());  // 3x3 maxima for the non-maximum suppression
    cv::minMaxLoc(response, nullptr, &reference_response_);
    has_reference_ = true;
    t_reference_ns_ = t_ns;
    needy.clear();  // the response is there for all cells: try the exhausted ones too
    for (int i = 0; i < cols * rows; ++i) {
      if (count[i] < options_.features_per_cell && !Cell(i).empty()) needy.push_back(i);
    }
  }
  if (!(reference_response_ > 0.0)) return;  // a flat (dark) frame has no corners at all
  const float threshold = static_cast<float>(options_.quality_level * reference_response_);
  const cv::Rect image_rect(0, 0, width, height);
  for (int i : needy) {
    const cv::Rect cell = Cell(i);
    if (whole) {
      SelectCorners(cell, response, dilated, cv::Point(0, 0), threshold, radius, &count[i], stats);
    } else {
      // One pixel around the cell, so that the 3x3 maxima at its edge are right.
      const cv::Rect grown = (cell + cv::Size(2, 2) - cv::Point(1, 1)) & image_rect;
      cv::Mat cell_response, cell_dilated;
      cv::cornerMinEigenVal(image(grown), cell_response, options_.block_size, 3);
      cv::dilate(cell_response, cell_dilated, cv::Mat());
      SelectCorners(cell, cell_response, cell_dilated, grown.tl(), threshold, radius, &count[i],
                    stats);
    }
    exhausted_at_[i] = count[i] < options_.features_per_cell ? count[i] : -1;
  }
}

void FeatureTracker::SelectCorners(const cv::Rect& cell, const cv::Mat& response,
                                   const cv::Mat& dilated, const cv::Point& origin, float threshold,
                                   int radius, int* count, FeatureTrackerFrameStats* stats) {
  std::vector<Corner> corners;
  for (int y = cell.y; y < cell.y + cell.height; ++y) {
    const float* e = response.ptr<float>(y - origin.y);
    const float* d = dilated.ptr<float>(y - origin.y);
    const uchar* f = free_.ptr<uchar>(y);
    for (int x = cell.x; x < cell.x + cell.width; ++x) {
      // Local maxima (3x3) above the threshold, on free pixels.
      const float v = e[x - origin.x];
      if (v >= threshold && v >= d[x - origin.x] && f[x] != 0) {
        corners.push_back({v, cv::Point2f(static_cast<float>(x), static_cast<float>(y))});
      }
    }
  }
  std::sort(corners.begin(), corners.end(),
            [](const Corner& a, const Corner& b) { return a.response > b.response; });
  for (const Corner& corner : corners) {
    if (*count >= options_.features_per_cell) break;
    const cv::Point p(cvRound(corner.uv.x), cvRound(corner.uv.y));
    if (free_.at<uchar>(p) == 0) continue;  // taken by a stronger corner of this pass
    TrackState track;
    track.id = next_id_++;
    track.uv = corner.uv;
    track.uv_previous = corner.uv;
    tracks_.push_back(track);
    if (radius > 0) cv::circle(free_, p, radius, cv::Scalar(0), cv::FILLED);
    ++*count;
    ++stats->new_tracks;
  }
}

bool FeatureTracker::DecideKeyframe(Timestamp t_ns, FeatureTrackerFrameStats* stats) const {
  if (!has_keyframe_) return true;
  std::vector<cv::Point2f> at_keyframe;
  std::vector<cv::Point2f> now;
  for (const TrackState& track : tracks_) {
    if (!track.at_keyframe) continue;
    at_keyframe.push_back(track.uv_keyframe);
    now.push_back(track.uv);
  }
  // Only translation gives parallax to triangulate with: take the rotation out when it is known.
  if (rotation_since_keyframe_) at_keyframe = RotatePixels(at_keyframe, R_Ckf_Ccur_);
  std::vector<double> parallax(now.size());
  for (size_t i = 0; i < now.size(); ++i) parallax[i] = Distance(now[i], at_keyframe[i]);
  stats->median_parallax_px = Median(parallax);

  const int shared = static_cast<int>(now.size());
  if (!parallax.empty() && stats->median_parallax_px >= options_.keyframe_parallax_px) return true;
  // The keyframe's tracks are running out: a new one anchors their replacements, so only when
  // there are replacements (not in a dark frame without features).
  if (shared < options_.keyframe_min_tracked && stats->alive() > shared) return true;
  return DeltaSeconds(t_keyframe_ns_, t_ns) >= options_.keyframe_max_interval_s;
}

void FeatureTracker::MarkKeyframe(Timestamp t_ns) {
  has_keyframe_ = true;
  t_keyframe_ns_ = t_ns;
  R_Ckf_Ccur_.setIdentity();
  rotation_since_keyframe_ = true;
  exhausted_at_.assign(exhausted_at_.size(), -1);  // a new view: look at every cell again
  for (TrackState& track : tracks_) {
    track.at_keyframe = true;
    track.uv_keyframe = track.uv;
  }
}

cv::Mat ReadGrayImage(const std::string& path) {
  cv::Mat image = cv::imread(path, cv::IMREAD_GRAYSCALE);
  if (image.empty()) {
    throw InputError(path, 0, "",
                     "cannot read the image (missing, or not a format OpenCV decodes)");
  }
  return image;
}

}  // namespace vikd
