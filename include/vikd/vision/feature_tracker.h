// Image front-end: sparse feature tracks with persistent ids on one camera's grayscale frames
// (docs/vision.md).
//
// Per frame, FeatureTracker::Track
//  0. scales the frame to a fixed mean grey (a global exposure change would bias KLT);
//  1. tracks the previous frame's features with pyramidal KLT (cv::calcOpticalFlowPyrLK), seeded,
//     when the caller gives the inter-frame camera rotation (from the gyro), at the positions the
//     infinite homography predicts through the camera model: u' = π(R_Ccur_Cprev π⁻¹(u));
//  2. drops tracks that fail the forward-backward check (track back to the previous frame and
//     compare with where the feature was);
//  2b. aligns each track with the patch where it was first seen (affine warp, gain and bias) and
//     drops those that no longer fit it, so frame-to-frame drift does not accumulate;
//  3. drops tracks that are outliers of a RANSAC essential matrix on the undistorted,
//     normalised coordinates (PinholeRadtanCamera::Unproject);
//  4. tops up with new Shi-Tomasi (GFTT) corners on a grid of cells: each cell is refilled to its
//     target count, at least `min_distance_px` from every feature;
//  5. decides whether the frame is a keyframe (median parallax since the last keyframe, tracks
//     left of it, time since it).
// Features are returned as FeatureObservation (core), distorted pixel coordinates, so the back-end
// consumes them the same way as features.csv.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "vikd/core/types.h"
#include "vikd/vision/affine_patch.h"
#include "vikd/vision/camera_model.h"

namespace vikd {

struct FeatureTrackerOptions {
  // --- Detection (GFTT on a grid) ---
  /// Grid of detection cells over the image; each is refilled to `features_per_cell`.
  int grid_cols = 8;
  int grid_rows = 5;
  /// Target features per cell; 8 × 5 × 4 = 160 features at most.
  int features_per_cell = 4;
  /// Smallest distance between two features [px], new against new and new against tracked.
  double min_distance_px = 20.0;
  /// A corner's minimum eigenvalue must be at least this fraction of the frame's strongest
  /// (Shi-Tomasi quality level; relative to the whole frame, so flat cells stay empty instead of
  /// filling with noise).
  double quality_level = 0.01;
  /// Averaging block of the structure tensor [px].
  int block_size = 3;
  /// Features are detected and kept only this far inside the image [px] (the KLT window needs
  /// the pixels around them).
  int border_px = 10;

  // --- Exposure ---
  /// Scale every frame to a mean grey of `normalized_mean` before tracking and detection, so a
  /// camera's exposure changes do not bias KLT (the gain is clamped to [1/max, max]).
  bool normalize_exposure = true;
  double normalized_mean = 128.0;
  double max_exposure_gain = 4.0;

  // --- Tracking (pyramidal KLT) ---
  /// Side of the KLT window [px], odd.
  int klt_window_px = 21;
  /// Highest pyramid level (0: no pyramid). Each level doubles the motion KLT can follow.
  int klt_pyramid_levels = 3;
  int klt_max_iterations = 30;
  /// KLT stops when an iteration moves the window by less than this [px].
  double klt_epsilon_px = 0.01;
  /// Forward-backward check: a track is dropped when tracking it back lands further than this
  /// from where it was [px].
  double fb_threshold_px = 0.5;

  // --- Affine refinement against the track's first appearance (affine_patch.h) ---
  /// After KLT, each track is aligned with the patch where it was detected (affine warp plus
  /// gain and bias), so KLT's frame-to-frame drift under perspective change does not accumulate.
  bool affine_refinement = true;
  /// Half side of the reference patch [px] (7: 15 × 15).
  int affine_patch_half_px = 7;
  int affine_max_iterations = 10;
  /// Converged: a Gauss-Newton step moves the patch centre by less than this [px].
  double affine_min_step_px = 0.005;
  /// Pull of the warp towards the previous frame's, relative to the data's curvature (0: none).
  double affine_prior_weight = 0.1;
  /// What an alignment that does not converge in affine_max_iterations does (after the same
  /// checks as a converged one): keep KLT's position for the frame, take the last iterate, or
  /// end the track.
  enum class Unconverged { kKeepKlt, kUseIterate, kDrop };
  Unconverged affine_unconverged = Unconverged::kKeepKlt;
  /// A track is dropped when the aligned patch still differs from its reference by more than
  /// this RMS [grey levels of the normalized frame] (occlusion, a change of appearance) ...
  double affine_max_rms = 12.0;
  /// ... when the warp scales the patch by more than this factor either way ...
  double affine_max_scale_change = 2.0;
  /// ... or when the alignment moves the KLT position by more than this [px] (KLT locked onto
  /// something else).
  double affine_max_shift_px = 1.5;

  // --- Outlier rejection (RANSAC on the essential matrix) ---
  bool ransac = true;
  /// Sampson distance threshold, in pixels of the mean focal length.
  double ransac_threshold_px = 1.0;
  double ransac_confidence = 0.999;
  /// RANSAC runs only with at least this many tracks (the five-point solver needs 5; fewer than
  /// a dozen give no reliable consensus).
  int ransac_min_tracks = 12;
  /// Upper bound of RANSAC iterations (it stops earlier once `ransac_confidence` is reached:
  /// ~15 iterations at 90 % inliers).
  int ransac_max_iterations = 1000;

  // --- Keyframes ---
  /// A frame is a keyframe when the median parallax of the tracks it shares with the last
  /// keyframe reaches this [px]. With the rotations given for every frame since that keyframe,
  /// the rotation is removed first (only translation makes parallax for triangulation).
  double keyframe_parallax_px = 10.0;
  /// ... or when fewer than this many of the last keyframe's tracks are left.
  int keyframe_min_tracked = 50;
  /// ... or when this long has passed since the last keyframe [s].
  double keyframe_max_interval_s = 0.5;

  bool IsValid(std::string* why) const;
};

/// What happened in one call of Track.
struct FeatureTrackerFrameStats {
  int tracked = 0;             // tracks continued from the previous frame (after all checks)
  int new_tracks = 0;          // tracks started in this frame
  int lost_klt = 0;            // KLT failed or the track left the image (border_px)
  int lost_fb = 0;             // dropped by the forward-backward check
  int lost_ransac = 0;         // dropped as RANSAC outliers
  int lost_affine = 0;         // dropped by the affine refinement (no fit to the reference patch)
  int affine_unconverged = 0;  // kept at KLT's position: the alignment did not converge
  bool ransac_run = false;
  double exposure_gain = 1.0;       // applied by normalize_exposure
  double inlier_ratio = 1.0;        // RANSAC inliers / tracks tested; 1 when RANSAC did not run
  bool predicted = false;           // KLT was seeded by the given rotation
  double median_parallax_px = 0.0;  // of the tracks shared with the last keyframe
  double track_ms = 0.0;            // pyramid + KLT + forward-backward check
  double affine_ms = 0.0;           // affine refinement (derivative images included)
  double ransac_ms = 0.0;
  double detect_ms = 0.0;
  double total_ms = 0.0;
  int alive() const { return tracked + new_tracks; }
};

/// Sums over all frames since construction or Reset.
struct FeatureTrackerTotals {
  int64_t frames = 0;
  int64_t keyframes = 0;
  int64_t new_tracks = 0;
  int64_t lost_klt = 0;
  int64_t lost_fb = 0;
  int64_t lost_ransac = 0;
  int64_t lost_affine = 0;
  int64_t ransac_frames = 0;  // frames where RANSAC ran
  int64_t ransac_tested = 0;  // tracks given to RANSAC (in frames where it ran)
  int64_t ransac_inliers = 0;
  double total_ms = 0.0;
  double max_ms = 0.0;
  double InlierRatio() const {
    return ransac_tested > 0 ? static_cast<double>(ransac_inliers) / ransac_tested : 1.0;
  }
  double MeanMs() const { return frames > 0 ? total_ms / frames : 0.0; }
};

/// Result of one frame.
struct TrackedFrame {
  Timestamp t_ns = 0;
  /// Every feature alive in this frame: distorted pixel coordinates, persistent track ids
  /// (increasing from 0, never reused). Continued tracks first, then the new ones.
  std::vector<FeatureObservation> features;
  /// Frames each track has been seen in, this one included (1 for a new track); parallel to
  /// `features`.
  std::vector<int> track_lengths;
  bool is_keyframe = false;
  FeatureTrackerFrameStats stats;
};

class FeatureTracker {
 public:
  /// CHECK-fails on invalid options (programmer error; validate with IsValid first).
  FeatureTracker(const PinholeRadtanCamera& camera, const FeatureTrackerOptions& options = {},
                 int camera_id = 0);

  /// Processes the next frame: 8-bit single-channel, the camera's size, t_ns strictly increasing.
  /// `R_Cprev_Ccur` (optional): the rotation of the current camera frame in the previous one
  /// (p_Cprev = R p_Ccur, e.g. R_I_C^T Exp(∫ω dt) R_I_C from the gyro); it seeds KLT and takes
  /// the rotation out of the keyframe parallax. Throws InputError on a wrong image or timestamp.
  TrackedFrame Track(Timestamp t_ns, const cv::Mat& image,
                     const Eigen::Matrix3d* R_Cprev_Ccur = nullptr);

  /// Forgets all tracks and the keyframe (ids keep increasing); totals restart.
  void Reset();

  const FeatureTrackerOptions& options() const { return options_; }
  const PinholeRadtanCamera& camera() const { return camera_; }
  const FeatureTrackerTotals& totals() const { return totals_; }

 private:
  struct TrackState {
    int64_t id = 0;
    cv::Point2f uv;
    cv::Point2f uv_previous;  // in the previous frame (continued tracks)
    int length = 1;
    bool at_keyframe = false;      // seen in the last keyframe
    cv::Point2f uv_keyframe;       // where, then
    std::vector<float> reference;  // affine refinement: the patch where it was detected
    AffineAlignment affine;        // and its current alignment
  };

  void TrackFeatures(const Eigen::Matrix3d* R_Cprev_Ccur, FeatureTrackerFrameStats* stats);
  void RejectWithRansac(FeatureTrackerFrameStats* stats);
  /// Float copy and derivatives of the current (normalized) frame for the affine refinement.
  void PrepareAffineImages(const cv::Mat& image);
  void RefineAgainstReferences(FeatureTrackerFrameStats* stats);
  /// Reference patches of the tracks started in this frame (dropping those too near the border).
  void CaptureReferences();
  void DetectFeatures(Timestamp t_ns, const cv::Mat& image, FeatureTrackerFrameStats* stats);
  /// Detection cell `index` (row-major) less the border.
  cv::Rect Cell(int index) const;
  /// Starts tracks at the strongest free 3x3 maxima of `response` (whose pixel (0, 0) is image
  /// pixel `origin`) in `cell`, until the cell holds features_per_cell.
  void SelectCorners(const cv::Rect& cell, const cv::Mat& response, const cv::Mat& dilated,
                     const cv::Point& origin, float threshold, int radius, int* count,
                     FeatureTrackerFrameStats* stats);
  bool DecideKeyframe(Timestamp t_ns, FeatureTrackerFrameStats* stats) const;
  void MarkKeyframe(Timestamp t_ns);
  /// Pixel positions of `uv` seen after rotating the camera by R_Cold_Cnew (points at infinity);
  /// a point that does not unproject or project keeps its position.
  std::vector<cv::Point2f> RotatePixels(const std::vector<cv::Point2f>& uv,
                                        const Eigen::Matrix3d& R_Cold_Cnew) const;
  bool Inside(const cv::Point2f& uv) const;

  PinholeRadtanCamera camera_;
  FeatureTrackerOptions options_;
  int camera_id_ = 0;

  std::vector<TrackState> tracks_;
  int64_t next_id_ = 0;
  bool has_previous_ = false;
  Timestamp t_previous_ns_ = 0;
  std::vector<cv::Mat> previous_pyramid_;
  cv::Mat image_f_, gx_, gy_;
  std::vector<cv::Mat> pyramid_;

  bool has_keyframe_ = false;
  Timestamp t_keyframe_ns_ = 0;
  /// Rotation of the current camera frame in the last keyframe's; valid while every frame since
  /// that keyframe came with its rotation.
  Eigen::Matrix3d R_Ckf_Ccur_ = Eigen::Matrix3d::Identity();
  bool rotation_since_keyframe_ = false;

  /// Strongest Shi-Tomasi response of the last whole-frame detection, the quality reference.
  bool has_reference_ = false;
  double reference_response_ = 0.0;
  Timestamp t_reference_ns_ = 0;
  cv::Mat free_;  // detection mask: 0 within min_distance_px of a feature
  /// Per cell: the feature count at which its last detection ran out of corners, −1 if it did not.
  std::vector<int> exhausted_at_;

  FeatureTrackerTotals totals_;
};

/// Reads an image file as 8-bit grayscale (colour images are converted). Throws InputError
/// (file named) when it cannot be read.
cv::Mat ReadGrayImage(const std::string& path);

}  // namespace vikd
