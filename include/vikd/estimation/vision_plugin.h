// VisionPlugin: visual landmarks in the window (FG-VIK, FG-VIKD), on the FactorPlugin contract.
//
// Input: FeatureFrame measurements of one camera (features.csv, or the image front-end), each
// attached to the node at its time (the runner puts nodes at the camera's frames). Per track:
//   1. observations are kept pending until `min_track_observations` nodes in the window saw it;
//   2. the landmark is triangulated (midpoint of the rays through the current node estimates)
//      and accepted only with enough parallax, a depth in [min_depth_m, max_depth_m] in every
//      camera and every observation within `insertion_gate_px`; then it becomes a landmark
//      block (world point or anchored inverse depth, `parametrization`) with one reprojection
//      factor (Huber loss) per observation;
//   3. later observations of a landmark are added when they reproject within
//      `insertion_gate_px` at the node's (IMU-propagated) estimate;
//   4. at every new node, before the solve, every observation is checked against the previous
//      solve's estimate: beyond `solve_gate_px` (or behind the camera) it is removed, and a
//      landmark left with fewer than two observations is removed with its factors;
//   In the full-batch reference (SmootherContext::batch) nothing is solved before the end, so
//   step 4 is skipped and step 3 gates against the landmark re-triangulated from all of its
//   observations so far.
//   5. the number of landmarks in the window is capped (`max_landmarks`): at the cap, no new
//      track is triangulated.
// A track that fails triangulation on parallax or depth stays pending and is tried again with
// each new observation; one that fails on reprojection loses its worst observation (a wrong
// association) and is tried again while it keeps `min_track_observations`. A culled landmark's
// track is ignored from then on.
//
// Leaving the window (docs/estimation.md "Landmarks in the window"), per landmark the leaving
// node saw, by `leaving_rule`:
//  - kMarginalize (default): when the track has ended and its other observations lie within
//    `marginalize_span_s` of the leaving node, the landmark is marginalized with the node, so
//    the prior keeps what it said about the nodes that saw it (the prior then links those nodes:
//    the span bounds how dense it gets). Otherwise the node's observation is dropped.
//  - kFixPose: the node's observations move to a constant copy of its final pose, as the fixed
//    keyframes of a local bundle adjustment (no information lost, but the old pose is treated
//    as known).
//  - kDrop: the node's observations are removed and their information is lost; every
//    marginalization then shifts the landmarks and the window with them.
//  - kMarginalizeOrFixPose: kMarginalize where it applies, else kFixPose.
// A landmark goes when no node in the window sees it any more, or when it has fewer than two
// observations.
#pragma once

#include <Eigen/Core>
#include <array>
#include <deque>
#include <memory>
#include <string>
#include <unordered_map>
#include <utility>
#include <vector>

#include "vikd/estimation/factor_plugin.h"
#include "vikd/vision/reprojection_model.h"

namespace vikd {

struct VisionPluginOptions {
  int camera_id = 0;
  /// Huber threshold on the whitened residual (σ units); 0: no robust loss.
  double huber_threshold = 1.5;
  /// Nodes of the window that must have seen a track before it is triangulated.
  int min_track_observations = 3;
  /// Smallest angle between two of the track's rays [deg].
  double min_parallax_deg = 1.0;
  double min_depth_m = 0.2;
  double max_depth_m = 40.0;
  /// Reprojection error bound [px] for every observation at triangulation and for a new one.
  double insertion_gate_px = 5.0;
  /// Reprojection error bound [px] after a solve; beyond, the observation is removed.
  double solve_gate_px = 5.0;
  int max_landmarks = 300;
  /// A track's observations feed one landmark for at most this many nodes; its later
  /// observations start a new landmark (triangulated afresh), and the full one ends as if its
  /// track had. For tracks whose errors are correlated along the track (the image front-end's
  /// slowly sliding patches) a long track's information does not grow with its length
  /// (docs/estimation.md "Landmarks in the window"). 0: no limit.
  int max_track_observations = 0;
  /// The same limit in time [s] from a segment's first observation (either limit starts a new
  /// segment). With keyframe nodes (4–8 per second) a count limit chosen for 20 Hz frames spans
  /// many seconds; the errors it bounds are correlated over time. 0: no limit.
  double max_track_span_s = 0.0;
  /// A frame attaches to a node within this time [s]; later frames wait, older ones are dropped.
  double node_tolerance_s = 0.002;
  /// What happens to a leaving node's observations of a landmark the window still sees (header
  /// comment): kMarginalize moves the landmark into the prior when its track has ended and its
  /// other observations lie within `marginalize_span_s` of the leaving node (else kDrop);
  /// kFixPose keeps them on a constant copy of the node's final pose; kDrop removes them.
  /// kMarginalizeOrFixPose: kMarginalize where it can, else kFixPose.
  enum class LeavingRule { kDrop, kFixPose, kMarginalize, kMarginalizeOrFixPose };
  LeavingRule leaving_rule = LeavingRule::kMarginalize;
  double marginalize_span_s = 2.0;
  /// The landmark block: a world point p_W[3] (ReprojectionFactor), or the inverse depth ρ[1]
  /// along the bearing of one observation, its anchor (InverseDepthReprojectionFactor; the
  /// anchor's own observation defines the bearing and is not a factor). The anchor is the
  /// newest observation at triangulation; when its node leaves the window and the landmark
  /// stays, the landmark is re-anchored at its newest observation in the window
  /// (docs/estimation.md "Landmarks in the window").
  /// kAnchoredPoint: the bearing is part of the block, λ = (α, β, ρ) with the point
  /// (α, β, 1)/ρ in the anchor camera (AnchoredPointReprojectionFactor), and the anchor's pixel
  /// is a factor on it (AnchorBearingFactor): every pixel weighs alike, as with a world point.
  enum class Parametrization { kWorldPoint, kInverseDepth, kAnchoredPoint };
  Parametrization parametrization = Parametrization::kWorldPoint;
  bool IsValid(std::string* why) const;
};

class VisionPlugin : public FactorPlugin {
 public:
  /// `pixel_sigma` σ [px] of every observation (calibration.yaml cameras[].pixel_noise).
  VisionPlugin(std::shared_ptr<const ReprojectionModel> model, double pixel_sigma,
               const VisionPluginOptions& options);

  std::string name() const override { return "vision"; }
  bool OnMeasurement(const Measurement& measurement, SmootherContext& context) override;
  void OnNodeAdded(Node& node, SmootherContext& context) override;
  void OnNodeLeaving(const Node& node, SmootherContext& context,
                     std::vector<double*>* marginalize) override;
  void OnReset() override;
  std::vector<std::pair<std::string, double>> Counters() const override;

  /// Landmarks in the window now, and their world points (for tests and plots).
  int num_landmarks() const;
  std::vector<Eigen::Vector3d> LandmarkPoints() const;

 private:
  struct Observation {
    Node* node = nullptr;    // null once the node left (the pose is a fixed copy)
    double* pose = nullptr;  // the pose block of the factor: node->pose or the copy
    Eigen::Vector2d uv = Eigen::Vector2d::Zero();
    FactorId factor = -1;  // -1 while pending, and for the anchor
    bool anchor = false;   // kInverseDepth: defines the bearing, not a factor (kAnchoredPoint:
                           // the AnchorBearingFactor)
  };
  struct Track {
    std::vector<Observation> obs;
    // The landmark block, p_W or rho by the parametrization (stable: tracks_ never moves its
    // values).
    double p_W[3] = {0, 0, 0};
    double rho = 0.0;
    double lambda[3] = {0, 0, 0};                          // kAnchoredPoint: (α, β, ρ)
    Eigen::Vector3d bearing_Ca = Eigen::Vector3d::Zero();  // kInverseDepth: the anchor's (x, y, 1)
    bool triangulated = false;
    bool culled = false;
    bool marginalized = false;  // its block is in this marginalization; erased afterwards
    int64_t last_node_index = -1;
  };

  const FeatureFrame* FrameFor(const Node& node);
  void CheckLandmarks(SmootherContext& context);
  void AddObservation(Track& track, Node& node, const Eigen::Vector2d& uv,
                      SmootherContext& context);
  enum class Triangulation { kOk, kLowParallax, kBadDepth, kBadReprojection };
  /// The midpoint estimate goes to *p_W whenever the rays allow one (also on kBadDepth and
  /// kBadReprojection).
  Triangulation Triangulate(const Track& track, Eigen::Vector3d* p_W);
  /// The least-squares point nearest to the rays of the track's observations; false when fewer
  /// than two rays. `parallax_deg` (optional) receives the widest angle between two rays.
  bool Midpoint(const Track& track, Eigen::Vector3d* p_W, double* parallax_deg) const;
  void DropWorstObservation(Track& track, const Eigen::Vector3d& p_W);
  double* LandmarkBlock(Track& track) const;
  /// The landmark's world point at the current estimate (false: the inverse depth is not
  /// positive).
  bool PointOf(const Track& track, Eigen::Vector3d* p_W) const;
  /// Sets the landmark block to represent p_W (kInverseDepth: depth along the anchor's bearing;
  /// false when p_W is behind the anchor camera).
  bool SetPoint(Track& track, const Eigen::Vector3d& p_W) const;
  const Observation* Anchor(const Track& track) const;
  /// kInverseDepth: moves the anchor off `leaving` to the newest observation in the window and
  /// rebuilds the landmark's factors (the leaving node's observation becomes an
  /// ordinary factor, for the leaving rule to keep or drop). False when that leaves the
  /// landmark without an anchor and a factor.
  bool Reanchor(Track& track, const Node& leaving, SmootherContext& context);
  bool ReprojectionError(const double* pose, const double* p_W, const Eigen::Vector2d& uv,
                         double* error_px) const;
  /// Observations whose node is still in the window.
  static int InWindow(const Track& track);
  /// Applies `leaving_rule` to the landmarks `node` saw (naming the marginalized ones in
  /// `marginalize`); then retires landmarks the window no longer sees.
  void ReleaseNode(const Node& node, SmootherContext& context, std::vector<double*>* marginalize);
  void RemoveUnusedFixedPoses(SmootherContext& context);
  /// kMarginalize: whether `track` can leave with `node` (ended, observers within the span).
  bool CanMarginalize(const Track& track, const Node& node, SmootherContext& context) const;
  void EraseMarginalizedTracks();
  void AddFactor(Track& track, Observation& o, SmootherContext& context);
  void RemoveLandmark(Track& track, SmootherContext& context);
  void ForgetEndedPendingTracks(int64_t node_index);
  /// The key in tracks_ of the front-end track's current segment (max_track_observations,
  /// max_track_span_s), for its observation at `t_ns`.
  int64_t SegmentKey(int64_t track_id, Timestamp t_ns);

  std::shared_ptr<const ReprojectionModel> model_;
  double pixel_sigma_;
  VisionPluginOptions options_;
  std::deque<FeatureFrame> frames_;
  std::unordered_map<int64_t, Track> tracks_;
  struct Segment {
    int64_t key = 0;
    int observations = 0;
    Timestamp start_ns = 0;
  };
  std::unordered_map<int64_t, Segment> segments_;  // front-end track id → current segment
  int64_t next_segment_key_ = 0;
  std::deque<std::unique_ptr<std::array<double, 7>>> fixed_poses_;  // constant pose blocks
  int landmarks_ = 0;
  // Counters.
  int64_t frames_used_ = 0, frames_dropped_ = 0, observations_added_ = 0;
  int64_t landmarks_triangulated_ = 0, landmarks_culled_ = 0, landmarks_dropped_leaving_ = 0;
  int64_t rejected_insertion_ = 0, rejected_after_solve_ = 0, observations_dropped_leaving_ = 0;
  int64_t triangulation_parallax_ = 0, triangulation_depth_ = 0, triangulation_error_ = 0;
  int64_t cap_reached_ = 0, max_landmarks_seen_ = 0, observations_kept_leaving_ = 0;
  int64_t landmarks_marginalized_ = 0, tracks_split_ = 0, reanchored_ = 0;
};

}  // namespace vikd
