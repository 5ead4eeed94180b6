#include "vikd/estimation/vision_plugin.h"

#include <ceres/loss_function.h>
#include <glog/logging.h>

#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <limits>

#include "vikd/factors/reprojection_factor.h"

namespace vikd {
namespace {

bool Fail(std::string* why, const std::string& what) {
  if (why) *why = what;
  return false;
}

// T_W_I of a pose block [p_W_I, q_W_I (x, y, z, w)].
Eigen::Isometry3d PoseOf(const double* pose) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::Quaterniond(pose[6], pose[3], pose[4], pose[5]).toRotationMatrix();
  T.translation() = Eigen::Vector3d(pose[0], pose[1], pose[2]);
  return T;
}

}  // namespace

bool VisionPluginOptions::IsValid(std::string* why) const {
  if (camera_id < 0) return Fail(why, "camera_id must be >= 0");
  if (!(huber_threshold >= 0)) return Fail(why, "huber_threshold must be >= 0");
  if (min_track_observations < 2) return Fail(why, "min_track_observations must be >= 2");
  if (!(min_parallax_deg >= 0 && min_parallax_deg < 90)) {
    return Fail(why, "min_parallax_deg must be in [0, 90)");
  }
  if (!(min_depth_m > 0 && max_depth_m > min_depth_m)) {
    return Fail(why, "need 0 < min_depth_m < max_depth_m");
  }
  if (!(insertion_gate_px > 0) || !(solve_gate_px > 0)) {
    return Fail(why, "insertion_gate_px and solve_gate_px must be > 0");
  }
  if (max_landmarks < 1) return Fail(why, "max_landmarks must be >= 1");
  if (max_track_observations != 0 && max_track_observations < min_track_observations) {
    return Fail(why, "max_track_observations must be 0 or >= min_track_observations");
  }
  if (!(max_track_span_s >= 0) || !std::isfinite(max_track_span_s)) {
    return Fail(why, "max_track_span_s must be finite and >= 0");
  }
  if (!(node_tolerance_s >= 0)) return Fail(why, "node_tolerance_s must be >= 0");
  if (!(marginalize_span_s >= 0) || !std::isfinite(marginalize_span_s)) {
    return Fail(why, "marginalize_span_s must be finite and >= 0");
  }
  return true;
}

VisionPlugin::VisionPlugin(std::shared_ptr<const ReprojectionModel> model, double pixel_sigma,
                           const VisionPluginOptions& options)
    : model_(std::move(model)), pixel_sigma_(pixel_sigma), options_(options) {
  std::string why;
  CHECK(options_.IsValid(&why)) << why;
  CHECK(model_ != nullptr);
  CHECK(pixel_sigma_ > 0 && std::isfinite(pixel_sigma_)) << "pixel_sigma " << pixel_sigma_;
}

bool VisionPlugin::OnMeasurement(const Measurement& measurement, SmootherContext& /*context*/) {
  const auto* frame = dynamic_cast<const FeatureFrame*>(&measurement);
  if (frame == nullptr || frame->camera_id != options_.camera_id) return false;
  frames_.push_back(*frame);
  return true;
}

// The buffered frame at the node's time; frames before it (no node was made for them) go.
const FeatureFrame* VisionPlugin::FrameFor(const Node& node) {
  const Timestamp tol = FromSeconds(options_.node_tolerance_s);
  while (!frames_.empty() && frames_.front().t_ns < node.t_ns - tol) {
    frames_.pop_front();
    ++frames_dropped_;
  }
  if (frames_.empty() || std::llabs(frames_.front().t_ns - node.t_ns) > tol) return nullptr;
  return &frames_.front();
}

void VisionPlugin::OnNodeAdded(Node& node, SmootherContext& context) {
  EraseMarginalizedTracks();
  // Step 4 checks the previous solve; a batch has not solved yet.
  if (!context.batch()) CheckLandmarks(context);
  const FeatureFrame* frame = FrameFor(node);
  if (frame == nullptr) {
    ForgetEndedPendingTracks(node.index);
    return;
  }
  ++frames_used_;
  for (const FeatureObservation& f : frame->features) {
    Track& track = tracks_[SegmentKey(f.track_id, node.t_ns)];
    track.last_node_index = node.index;
    if (track.culled) continue;
    AddObservation(track, node, f.uv, context);
  }
  frames_.pop_front();
  ForgetEndedPendingTracks(node.index);
}

// Step 4 of the header: the previous solve's estimate against every observation.
void VisionPlugin::CheckLandmarks(SmootherContext& context) {
  for (auto& [id, track] : tracks_) {
    if (!track.triangulated || track.marginalized) continue;
    Eigen::Vector3d p_W;
    const bool in_front = PointOf(track, &p_W);
    for (Observation& o : track.obs) {
      if (o.anchor) continue;
      double e = 0.0;
      if (in_front && ReprojectionError(o.pose, p_W.data(), o.uv, &e) &&
          e <= options_.solve_gate_px) {
        continue;
      }
      context.problem().RemoveFactor(o.factor);
      o.factor = -2;  // marked for erasing below
      ++rejected_after_solve_;
    }
    track.obs.erase(std::remove_if(track.obs.begin(), track.obs.end(),
                                   [](const Observation& o) { return o.factor == -2; }),
                    track.obs.end());
    if (track.obs.size() < 2 || InWindow(track) == 0) {
      RemoveLandmark(track, context);
      track.culled = true;
      ++landmarks_culled_;
    }
  }
}

void VisionPlugin::AddObservation(Track& track, Node& node, const Eigen::Vector2d& uv,
                                  SmootherContext& context) {
  Observation o;
  o.node = &node;
  o.pose = node.pose;
  o.uv = uv;
  if (track.triangulated) {
    // In a batch no solve refines the landmark between nodes: gating against its first
    // triangulation (three observations, little parallax) would throw away the later, more
    // informative observations of long tracks. Re-triangulate from all of them instead.
    Eigen::Vector3d p_W;
    if (context.batch() && Midpoint(track, &p_W, nullptr)) SetPoint(track, p_W);
    double e = 0.0;
    if (!PointOf(track, &p_W) || !ReprojectionError(node.pose, p_W.data(), uv, &e) ||
        e > options_.insertion_gate_px) {
      ++rejected_insertion_;
      return;
    }
    track.obs.push_back(o);
    AddFactor(track, track.obs.back(), context);
    return;
  }
  track.obs.push_back(o);
  if (static_cast<int>(track.obs.size()) < options_.min_track_observations) return;
  if (landmarks_ >= options_.max_landmarks) {
    ++cap_reached_;
    return;
  }
  Eigen::Vector3d p_W;
  // A wrong association among the pending observations fails the reprojection test: the worst
  // observation goes (counted as rejected) and the rest is tried again while enough remain.
  for (Triangulation t; (t = Triangulate(track, &p_W)) != Triangulation::kOk;) {
    if (t != Triangulation::kBadReprojection ||
        static_cast<int>(track.obs.size()) <= options_.min_track_observations) {
      return;
    }
    DropWorstObservation(track, p_W);
    ++rejected_insertion_;
  }
  if (options_.parametrization != VisionPluginOptions::Parametrization::kWorldPoint) {
    // The newest observation anchors: its node stays longest in the window.
    Eigen::Vector3d ray_C;
    if (!model_->camera().Unproject(track.obs.back().uv, &ray_C) || !(ray_C.z() > 0)) return;
    track.obs.back().anchor = true;
    track.bearing_Ca = ray_C / ray_C.z();  // kInverseDepth only: kAnchoredPoint takes p_W's
    if (!SetPoint(track, p_W)) {
      track.obs.back().anchor = false;
      ++triangulation_depth_;
      return;
    }
  } else {
    std::copy(p_W.data(), p_W.data() + 3, track.p_W);
  }
  track.triangulated = true;
  ++landmarks_;
  ++landmarks_triangulated_;
  max_landmarks_seen_ = std::max<int64_t>(max_landmarks_seen_, landmarks_);
  const bool inverse_depth =
      options_.parametrization == VisionPluginOptions::Parametrization::kInverseDepth;
  context.problem().AddBlock(LandmarkBlock(track), BlockSpec::Euclidean(inverse_depth ? 1 : 3));
  for (Observation& ob : track.obs) {
    if (!ob.anchor || !inverse_depth) AddFactor(track, ob, context);
  }
}

double* VisionPlugin::LandmarkBlock(Track& track) const {
  switch (options_.parametrization) {
    case VisionPluginOptions::Parametrization::kInverseDepth:
      return &track.rho;
    case VisionPluginOptions::Parametrization::kAnchoredPoint:
      return track.lambda;
    case VisionPluginOptions::Parametrization::kWorldPoint:
      break;
  }
  return track.p_W;
}

const VisionPlugin::Observation* VisionPlugin::Anchor(const Track& track) const {
  auto it = std::find_if(track.obs.begin(), track.obs.end(),
                         [](const Observation& o) { return o.anchor; });
  return it == track.obs.end() ? nullptr : &*it;
}

bool VisionPlugin::PointOf(const Track& track, Eigen::Vector3d* p_W) const {
  if (options_.parametrization == VisionPluginOptions::Parametrization::kWorldPoint) {
    *p_W = Eigen::Vector3d(track.p_W[0], track.p_W[1], track.p_W[2]);
    return true;
  }
  const Observation* a = Anchor(track);
  if (a == nullptr) return false;
  if (options_.parametrization == VisionPluginOptions::Parametrization::kAnchoredPoint) {
    const Eigen::Vector3d b(track.lambda[0], track.lambda[1], 1.0);
    return model_->InverseDepthToWorld(b, a->pose, track.lambda[2], p_W);
  }
  return model_->InverseDepthToWorld(track.bearing_Ca, a->pose, track.rho, p_W);
}

bool VisionPlugin::SetPoint(Track& track, const Eigen::Vector3d& p_W) const {
  if (options_.parametrization == VisionPluginOptions::Parametrization::kWorldPoint) {
    std::copy(p_W.data(), p_W.data() + 3, track.p_W);
    return true;
  }
  const Observation* a = Anchor(track);
  if (a == nullptr) return false;
  const Eigen::Vector3d p_C = (PoseOf(a->pose) * model_->T_I_C()).inverse() * p_W;
  if (options_.parametrization == VisionPluginOptions::Parametrization::kAnchoredPoint) {
    if (!(p_C.z() > model_->min_depth()) || !p_C.allFinite()) return false;
    track.lambda[0] = p_C.x() / p_C.z();
    track.lambda[1] = p_C.y() / p_C.z();
    track.lambda[2] = 1.0 / p_C.z();
    return true;
  }
  // The depth along the anchor's bearing of the point on that ray nearest to p_W.
  const Eigen::Vector3d& b = track.bearing_Ca;
  const double depth = b.dot(p_C) / b.squaredNorm();
  if (!(depth > model_->min_depth()) || !std::isfinite(depth)) return false;
  track.rho = 1.0 / depth;
  return true;
}

bool VisionPlugin::Reanchor(Track& track, const Node& leaving, SmootherContext& context) {
  Eigen::Vector3d p_W;
  if (!PointOf(track, &p_W)) return false;
  // The newest observer stays longest: one re-anchoring per landmark, not one per leaving node.
  auto next = std::find_if(track.obs.rbegin(), track.obs.rend(), [&](const Observation& o) {
    return o.node != nullptr && o.node != &leaving && o.factor >= 0;
  });
  Eigen::Vector3d ray_C;
  if (next == track.obs.rend() || !model_->camera().Unproject(next->uv, &ray_C) ||
      !(ray_C.z() > 0)) {
    return false;
  }
  WindowProblem& problem = context.problem();
  for (Observation& o : track.obs) {
    if (o.factor >= 0) problem.RemoveFactor(o.factor);
    o.factor = -1;
    o.anchor = false;
  }
  next->anchor = true;
  track.bearing_Ca = ray_C / ray_C.z();
  if (!SetPoint(track, p_W)) return false;
  const bool bearing_factor =
      options_.parametrization == VisionPluginOptions::Parametrization::kAnchoredPoint;
  for (Observation& o : track.obs) {
    if (o.anchor && !bearing_factor) continue;
    AddFactor(track, o, context);
    --observations_added_;  // rebuilt, not added
  }
  ++reanchored_;
  return true;
}

// Midpoint triangulation: the point nearest (in least squares) to every ray c_k + s d_k.
bool VisionPlugin::Midpoint(const Track& track, Eigen::Vector3d* p_W, double* parallax_deg) const {
  const Eigen::Isometry3d& T_I_C = model_->T_I_C();
  std::vector<Eigen::Vector3d> d_W;
  Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  for (const Observation& o : track.obs) {
    Eigen::Vector3d ray_C;
    if (!model_->camera().Unproject(o.uv, &ray_C)) continue;
    const Eigen::Isometry3d T_W_C = PoseOf(o.pose) * T_I_C;
    d_W.push_back((T_W_C.linear() * ray_C).normalized());
    const Eigen::Matrix3d P = Eigen::Matrix3d::Identity() - d_W.back() * d_W.back().transpose();
    A += P;
    b += P * T_W_C.translation();
  }
  if (parallax_deg != nullptr) {
    double max_cos = 1.0;
    for (size_t i = 0; i < d_W.size(); ++i) {
      for (size_t j = i + 1; j < d_W.size(); ++j) max_cos = std::min(max_cos, d_W[i].dot(d_W[j]));
    }
    *parallax_deg = std::acos(std::clamp(max_cos, -1.0, 1.0)) * 180.0 / M_PI;
  }
  if (d_W.size() < 2) return false;
  *p_W = A.ldlt().solve(b);
  return p_W->allFinite();
}

VisionPlugin::Triangulation VisionPlugin::Triangulate(const Track& track, Eigen::Vector3d* p_W) {
  double parallax_deg = 0.0;
  if (!Midpoint(track, p_W, &parallax_deg) || parallax_deg < options_.min_parallax_deg) {
    ++triangulation_parallax_;
    return Triangulation::kLowParallax;
  }
  const Eigen::Isometry3d& T_I_C = model_->T_I_C();
  for (const Observation& o : track.obs) {
    const double z = ((PoseOf(o.pose) * T_I_C).inverse() * *p_W).z();
    if (!(z >= options_.min_depth_m && z <= options_.max_depth_m)) {
      ++triangulation_depth_;
      return Triangulation::kBadDepth;
    }
  }
  for (const Observation& o : track.obs) {
    double e = 0.0;
    if (!ReprojectionError(o.pose, p_W->data(), o.uv, &e) || e > options_.insertion_gate_px) {
      ++triangulation_error_;
      return Triangulation::kBadReprojection;
    }
  }
  return Triangulation::kOk;
}

void VisionPlugin::DropWorstObservation(Track& track, const Eigen::Vector3d& p_W) {
  double worst = -1.0;
  size_t worst_k = 0;
  for (size_t k = 0; k < track.obs.size(); ++k) {
    double e = 0.0;
    if (!ReprojectionError(track.obs[k].pose, p_W.data(), track.obs[k].uv, &e)) {
      e = std::numeric_limits<double>::infinity();
    }
    if (e > worst) {
      worst = e;
      worst_k = k;
    }
  }
  track.obs.erase(track.obs.begin() + static_cast<std::ptrdiff_t>(worst_k));
}

bool VisionPlugin::ReprojectionError(const double* pose, const double* p_W,
                                     const Eigen::Vector2d& uv, double* error_px) const {
  Eigen::Vector2d predicted;
  if (model_->ProjectWorldPoint(pose, p_W, &predicted) != ReprojectionStatus::kOk) {
    return false;
  }
  *error_px = (predicted - uv).norm();
  return true;
}

void VisionPlugin::AddFactor(Track& track, Observation& o, SmootherContext& context) {
  ceres::LossFunction* loss =
      options_.huber_threshold > 0 ? new ceres::HuberLoss(options_.huber_threshold) : nullptr;
  if (options_.parametrization == VisionPluginOptions::Parametrization::kAnchoredPoint) {
    const Observation* a = Anchor(track);
    CHECK(a != nullptr) << "an anchored point needs an anchor";
    if (a == &o) {
      o.factor = context.problem().AddFactor(
          std::make_unique<AnchorBearingFactor>(model_, o.uv, pixel_sigma_), loss, {track.lambda},
          "reprojection");
    } else {
      o.factor = context.problem().AddFactor(
          std::make_unique<AnchoredPointReprojectionFactor>(model_, o.uv, pixel_sigma_), loss,
          {a->pose, o.pose, track.lambda}, "reprojection");
    }
  } else if (options_.parametrization == VisionPluginOptions::Parametrization::kInverseDepth) {
    const Observation* a = Anchor(track);
    CHECK(a != nullptr && a != &o) << "an inverse-depth factor needs an anchor besides itself";
    o.factor = context.problem().AddFactor(std::make_unique<InverseDepthReprojectionFactor>(
                                               model_, track.bearing_Ca, o.uv, pixel_sigma_),
                                           loss, {a->pose, o.pose, &track.rho}, "reprojection");
  } else {
    o.factor = context.problem().AddFactor(
        std::make_unique<ReprojectionFactor>(model_, o.uv, pixel_sigma_), loss, {o.pose, track.p_W},
        "reprojection");
  }
  ++observations_added_;
}

void VisionPlugin::RemoveLandmark(Track& track, SmootherContext& context) {
  if (!track.triangulated) return;
  context.problem().RemoveBlock(LandmarkBlock(track));  // and its factors
  track.triangulated = false;
  track.obs.clear();
  --landmarks_;
}

// Tracks not seen at this node have ended (track ids are not reused): pending ones can no longer
// reach a triangulation, culled ones need no marker.
int64_t VisionPlugin::SegmentKey(int64_t track_id, Timestamp t_ns) {
  const int max_obs = options_.max_track_observations;
  const Timestamp max_span = FromSeconds(options_.max_track_span_s);
  if (max_obs <= 0 && max_span <= 0) return track_id;
  // Later segments take keys far below any front-end track id (those are >= 0 in practice).
  constexpr int64_t kSegmentKeys = std::numeric_limits<int64_t>::min() / 2;
  auto [it, inserted] = segments_.try_emplace(track_id, Segment{track_id, 0, t_ns});
  Segment& s = it->second;
  if ((max_obs > 0 && s.observations >= max_obs) ||
      (max_span > 0 && t_ns - s.start_ns > max_span)) {
    s.key = kSegmentKeys + next_segment_key_++;
    s.observations = 0;
    s.start_ns = t_ns;
    ++tracks_split_;
  }
  ++s.observations;
  return s.key;
}

void VisionPlugin::ForgetEndedPendingTracks(int64_t node_index) {
  for (auto it = tracks_.begin(); it != tracks_.end();) {
    const Track& t = it->second;
    if (!t.triangulated && t.last_node_index < node_index) {
      it = tracks_.erase(it);
    } else {
      ++it;
    }
  }
  // Segments of tracks that no longer exist; a track id seen again starts afresh.
  for (auto it = segments_.begin(); it != segments_.end();) {
    it = tracks_.count(it->second.key) ? std::next(it) : segments_.erase(it);
  }
}

void VisionPlugin::OnNodeLeaving(const Node& node, SmootherContext& context,
                                 std::vector<double*>* marginalize) {
  ReleaseNode(node, context, marginalize);
  RemoveUnusedFixedPoses(context);
}

// Tracks whose landmark left with an earlier node, once the marginalizer has removed the block
// (not before: the block's memory is the track's).
void VisionPlugin::EraseMarginalizedTracks() {
  for (auto it = tracks_.begin(); it != tracks_.end();) {
    if (it->second.marginalized) {
      it = tracks_.erase(it);
    } else {
      ++it;
    }
  }
}

bool VisionPlugin::CanMarginalize(const Track& track, const Node& node,
                                  SmootherContext& context) const {
  if (track.last_node_index >= context.nodes().back().index) return false;  // may be seen again
  const Timestamp span = FromSeconds(options_.marginalize_span_s);
  for (const Observation& o : track.obs) {
    if (o.node == nullptr || (o.factor < 0 && !o.anchor) || o.node->t_ns - node.t_ns > span) {
      return false;
    }
  }
  return true;
}

int VisionPlugin::InWindow(const Track& track) {
  return static_cast<int>(std::count_if(track.obs.begin(), track.obs.end(),
                                        [](const Observation& o) { return o.node != nullptr; }));
}

void VisionPlugin::ReleaseNode(const Node& node, SmootherContext& context,
                               std::vector<double*>* marginalize) {
  using Rule = VisionPluginOptions::LeavingRule;
  const Rule rule = options_.leaving_rule;
  const bool may_marginalize = rule == Rule::kMarginalize || rule == Rule::kMarginalizeOrFixPose;
  const bool may_fix = rule == Rule::kFixPose || rule == Rule::kMarginalizeOrFixPose;
  WindowProblem& problem = context.problem();
  double* fixed = nullptr;  // the constant copy of the node's pose, made on first use
  for (auto it = tracks_.begin(); it != tracks_.end();) {
    Track& track = it->second;
    if (track.marginalized) {  // leaving with an earlier node of this batch
      ++it;
      continue;
    }
    auto seen = std::find_if(track.obs.begin(), track.obs.end(),
                             [&](const Observation& o) { return o.node == &node; });
    const bool in_graph = seen != track.obs.end() && (seen->factor >= 0 || seen->anchor);
    if (in_graph && may_marginalize && track.triangulated && InWindow(track) >= 2 &&
        CanMarginalize(track, node, context)) {
      // The marginalizer removes the block and every factor on it.
      marginalize->push_back(LandmarkBlock(track));
      track.marginalized = true;
      track.culled = true;
      --landmarks_;
      ++landmarks_marginalized_;
      ++it;
      continue;
    }
    if (seen != track.obs.end() && seen->anchor && !Reanchor(track, node, context)) {
      RemoveLandmark(track, context);
      ++landmarks_dropped_leaving_;
      it = tracks_.erase(it);
      continue;
    }
    if (seen != track.obs.end()) {
      // Kept only while someone in the window still sees the landmark.
      const bool keep = may_fix && seen->factor >= 0 && InWindow(track) >= 2;
      if (seen->factor >= 0) problem.RemoveFactor(seen->factor);
      if (keep) {
        if (fixed == nullptr) {
          fixed_poses_.push_back(std::make_unique<std::array<double, 7>>());
          fixed = fixed_poses_.back()->data();
          std::copy(node.pose, node.pose + 7, fixed);
          problem.AddBlock(fixed, BlockSpec::Pose());
          problem.SetBlockConstant(fixed, true);
        }
        seen->node = nullptr;
        seen->pose = fixed;
        AddFactor(track, *seen, context);
        --observations_added_;  // moved, not added
        ++observations_kept_leaving_;
      } else {
        if (seen->factor >= 0) ++observations_dropped_leaving_;
        track.obs.erase(seen);
      }
    }
    if (track.triangulated && (track.obs.size() < 2 || InWindow(track) == 0)) {
      RemoveLandmark(track, context);
      ++landmarks_dropped_leaving_;
      it = tracks_.erase(it);
    } else if (!track.triangulated && track.obs.empty()) {
      it = tracks_.erase(it);
    } else {
      ++it;
    }
  }
}

// Fixed poses whose landmarks are all gone.
void VisionPlugin::RemoveUnusedFixedPoses(SmootherContext& context) {
  WindowProblem& problem = context.problem();
  for (auto it = fixed_poses_.begin(); it != fixed_poses_.end();) {
    double* block = (*it)->data();
    if (problem.FactorsOf(block).empty()) {
      problem.RemoveBlock(block);
      it = fixed_poses_.erase(it);
    } else {
      ++it;
    }
  }
}

void VisionPlugin::OnReset() {
  // The problem was replaced: its blocks and factors are gone with it.
  tracks_.clear();
  segments_.clear();
  frames_.clear();
  fixed_poses_.clear();
  landmarks_ = 0;
}

int VisionPlugin::num_landmarks() const { return landmarks_; }

std::vector<Eigen::Vector3d> VisionPlugin::LandmarkPoints() const {
  std::vector<Eigen::Vector3d> out;
  for (const auto& [id, t] : tracks_) {
    Eigen::Vector3d p_W;
    if (t.triangulated && !t.marginalized && PointOf(t, &p_W)) out.push_back(p_W);
  }
  return out;
}

std::vector<std::pair<std::string, double>> VisionPlugin::Counters() const {
  return {{"frames", static_cast<double>(frames_used_)},
          {"frames_without_node", static_cast<double>(frames_dropped_)},
          {"observations_added", static_cast<double>(observations_added_)},
          {"landmarks_triangulated", static_cast<double>(landmarks_triangulated_)},
          {"landmarks_max", static_cast<double>(max_landmarks_seen_)},
          {"landmarks_culled", static_cast<double>(landmarks_culled_)},
          {"landmarks_left_with_window", static_cast<double>(landmarks_dropped_leaving_)},
          {"observations_rejected_at_insertion", static_cast<double>(rejected_insertion_)},
          {"observations_rejected_after_solve", static_cast<double>(rejected_after_solve_)},
          {"observations_dropped_leaving", static_cast<double>(observations_dropped_leaving_)},
          {"observations_kept_leaving", static_cast<double>(observations_kept_leaving_)},
          {"landmarks_marginalized", static_cast<double>(landmarks_marginalized_)},
          {"tracks_split", static_cast<double>(tracks_split_)},
          {"landmarks_reanchored", static_cast<double>(reanchored_)},
          {"triangulation_low_parallax", static_cast<double>(triangulation_parallax_)},
          {"triangulation_bad_depth", static_cast<double>(triangulation_depth_)},
          {"triangulation_bad_reprojection", static_cast<double>(triangulation_error_)},
          {"landmark_cap_reached", static_cast<double>(cap_reached_)}};
}

}  // namespace vikd
