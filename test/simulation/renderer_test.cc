#include "vikd/simulation/renderer.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <opencv2/imgcodecs.hpp>

#include "sample_quantile.h"
#include "test_paths.h"
#include "vikd/imu/gyro_integration.h"
#include "vikd/simulation/simulator.h"
#include "vikd/vision/feature_tracker.h"

namespace vikd::sim {
namespace {

PinholeRadtanCamera SimCamera() {
  const CameraSimOptions co;
  return PinholeRadtanCamera(co.width, co.height, co.fx, co.fy, co.cx, co.cy, co.distortion);
}

// A flat 8 × 6 m room, 3 m high.
Scene FlatRoom() {
  Scene scene;
  scene.has_room = true;
  scene.room_length_m = 8.0;
  scene.room_width_m = 6.0;
  scene.room_height_m = 3.0;
  return scene;
}

Eigen::Isometry3d LookingAlong(const Eigen::Vector3d& p_W, const Eigen::Vector3d& forward_W) {
  // Camera z along forward, x to the right of it (z up in W unless looking vertically).
  const Eigen::Vector3d z = forward_W.normalized();
  Eigen::Vector3d up = std::abs(z.z()) > 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d x = z.cross(up).normalized();
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear().col(0) = x;
  T.linear().col(1) = z.cross(x);
  T.linear().col(2) = z;
  T.translation() = p_W;
  return T;
}

TEST(SceneRenderer, RaysMeetTheRoomsFloorWallsAndCeilingWhereTheyAre) {
  const Scene scene = FlatRoom();
  const SceneRenderer renderer(scene, SimCamera(), 1);
  const Eigen::Vector3d o(1.0, -0.5, 0.6);
  RayHit hit;
  ASSERT_TRUE(renderer.CastRay(o, -Eigen::Vector3d::UnitZ(), &hit));
  EXPECT_NEAR(hit.range, 0.6, 1e-9);
  EXPECT_EQ(hit.surface, 0);
  EXPECT_NEAR(hit.n_W.z(), 1.0, 1e-12);
  ASSERT_TRUE(renderer.CastRay(o, Eigen::Vector3d::UnitX(), &hit));
  EXPECT_NEAR(hit.range, 3.0, 1e-9);  // wall at x = 4
  EXPECT_NEAR(hit.n_W.x(), -1.0, 1e-12);
  ASSERT_TRUE(renderer.CastRay(o, -Eigen::Vector3d::UnitY(), &hit));
  EXPECT_NEAR(hit.range, 2.5, 1e-9);  // wall at y = −3
  ASSERT_TRUE(renderer.CastRay(o, Eigen::Vector3d::UnitZ(), &hit));
  EXPECT_NEAR(hit.range, 2.4, 1e-9);
  EXPECT_EQ(hit.surface, 1);
  // Oblique: down 30° towards +x meets the floor at 0.6 / sin 30°.
  const Eigen::Vector3d d(std::cos(M_PI / 6), 0.0, -std::sin(M_PI / 6));
  ASSERT_TRUE(renderer.CastRay(o, d, &hit));
  EXPECT_NEAR(hit.range, 1.2, 1e-9);
  EXPECT_NEAR(hit.p_W.z(), 0.0, 1e-9);
}

TEST(SceneRenderer, RaysFollowTheTerrainsObstacles) {
  Scene scene = FlatRoom();
  ElevationFeature step;
  step.kind = ElevationFeature::Kind::kPlatform;
  step.origin = Eigen::Vector2d(1.0, 0.0);
  step.height = 0.25;
  step.run = 0.5;
  step.plateau_length = 1.0;
  step.half_width = 1.0;
  scene.terrain.AddFeature(step);
  const SceneRenderer renderer(scene, SimCamera(), 1);
  RayHit hit;
  // Straight down onto the plateau (u = 0.5 + 0.5 = 1.0 from the origin) and next to it.
  ASSERT_TRUE(renderer.CastRay(Eigen::Vector3d(2.0, 0.0, 0.6), -Eigen::Vector3d::UnitZ(), &hit));
  EXPECT_NEAR(hit.p_W.z(), scene.terrain.Height(Eigen::Vector2d(2.0, 0.0)), 1e-6);
  EXPECT_NEAR(hit.p_W.z(), 0.25, 1e-6);
  // Along a ray the hit lies on the terrain wherever it lands (bilinear grid of 4 cm).
  for (double angle : {0.1, 0.2, 0.3, 0.5}) {
    const Eigen::Vector3d d(std::cos(angle), 0.05, -std::sin(angle));
    ASSERT_TRUE(renderer.CastRay(Eigen::Vector3d(-1.0, 0.0, 0.6), d.normalized(), &hit));
    EXPECT_NEAR(hit.p_W.z(), scene.terrain.Height(hit.p_W.head<2>()), 0.01) << angle;
  }
}

TEST(SceneRenderer, TunnelRaysMeetTheWallsOfTheSegmentsUnion) {
  Scene scene;
  MineRoute::Segment a, b;
  a.a = Eigen::Vector2d(0, 0);
  a.b = Eigen::Vector2d(20, 0);
  a.width = 4.0;
  a.height = 3.5;
  b.a = a.b;
  b.b = Eigen::Vector2d(20, 20);  // a 90° turn left
  b.width = 4.0;
  b.height = 5.0;
  scene.route.segments = {a, b};
  scene.route.start_s = {0.0, 20.0};
  const SceneRenderer renderer(scene, SimCamera(), 2);
  RayHit hit;
  const Eigen::Vector3d o(5.0, 0.5, 0.6);
  ASSERT_TRUE(renderer.CastRay(o, Eigen::Vector3d::UnitY(), &hit));
  EXPECT_NEAR(hit.range, 1.5, 1e-9);  // left wall at y = 2
  ASSERT_TRUE(renderer.CastRay(o, -Eigen::Vector3d::UnitY(), &hit));
  EXPECT_NEAR(hit.range, 2.5, 1e-9);
  // Along +x the first segment ends at x = 22 (extended by half its width), where the second
  // continues only for |y − ...| inside it: the ray at y = 0.5 stays inside the second
  // (x in [18, 22]) and meets its far wall at x = 22.
  ASSERT_TRUE(renderer.CastRay(o, Eigen::Vector3d::UnitX(), &hit));
  EXPECT_NEAR(hit.p_W.x(), 22.0, 1e-9);
  // A ray through the turn: from the corner region up the second segment.
  ASSERT_TRUE(renderer.CastRay(Eigen::Vector3d(20.0, 0.0, 1.0), Eigen::Vector3d::UnitY(), &hit));
  EXPECT_NEAR(hit.p_W.y(), 22.0, 1e-9);
  // Ceilings: the segment's height above the (flat) floor.
  ASSERT_TRUE(renderer.CastRay(o, Eigen::Vector3d::UnitZ(), &hit));
  EXPECT_NEAR(hit.p_W.z(), 3.5, 1e-9);
  ASSERT_TRUE(renderer.CastRay(Eigen::Vector3d(20.0, 10.0, 1.0), Eigen::Vector3d::UnitZ(), &hit));
  EXPECT_NEAR(hit.p_W.z(), 5.0, 1e-9);
}

TEST(SceneRenderer, RaysMeetPillarsInFrontOfTheWallsAndFloor) {
  Scene scene = FlatRoom();
  Pillar pillar;
  pillar.center = Eigen::Vector2d(2.0, 0.0);
  pillar.radius = 0.3;
  scene.pillars = {pillar};
  const SceneRenderer renderer(scene, SimCamera(), 4);
  const Eigen::Vector3d o(0.0, 0.0, 1.0);
  RayHit hit;
  ASSERT_TRUE(renderer.CastRay(o, Eigen::Vector3d::UnitX(), &hit));
  EXPECT_NEAR(hit.range, 1.7, 1e-9);
  EXPECT_EQ(hit.surface, kFirstPillarSurface);
  EXPECT_NEAR(hit.n_W.x(), -1.0, 1e-12);
  // Grazing past it: the wall at x = 4.
  const Eigen::Vector3d past = Eigen::Vector3d(2.0, 0.31, 0.0).normalized();
  ASSERT_TRUE(renderer.CastRay(o, past, &hit));
  EXPECT_NEAR(hit.p_W.x(), 4.0, 1e-9);
  // Tangent point plus a hair inside: on the pillar, the normal radial.
  const Eigen::Vector3d inside = Eigen::Vector3d(2.0, 0.29, 0.0).normalized();
  ASSERT_TRUE(renderer.CastRay(o, inside, &hit));
  EXPECT_EQ(hit.surface, kFirstPillarSurface);
  EXPECT_NEAR((hit.p_W.head<2>() - pillar.center).norm(), 0.3, 1e-9);
  EXPECT_NEAR(hit.n_W.head<2>().dot((hit.p_W.head<2>() - pillar.center) / 0.3), 1.0, 1e-9);
  // Steeply down towards it: the floor comes first (at x = 1 from 1 m up at 45°).
  ASSERT_TRUE(renderer.CastRay(o, Eigen::Vector3d(1.0, 0.0, -1.0).normalized(), &hit));
  EXPECT_EQ(hit.surface, 0);
  // Upwards at it: the pillar reaches the ceiling, so it is hit (at x = 1.7, z = 1 + 1.7·0.5).
  ASSERT_TRUE(renderer.CastRay(o, Eigen::Vector3d(1.0, 0.0, 0.5).normalized(), &hit));
  EXPECT_EQ(hit.surface, kFirstPillarSurface);
  EXPECT_NEAR(hit.p_W.z(), 1.85, 1e-9);
  // The free functions behind it.
  EXPECT_TRUE(std::isinf(RayPillarEntry(pillar, Eigen::Vector3d(2.0, 0.1, 1.0),
                                        Eigen::Vector3d::UnitX())));  // starts inside
  EXPECT_TRUE(std::isinf(RayPillarEntry(pillar, o, -Eigen::Vector3d::UnitX())));
  EXPECT_TRUE(PillarOccludes(scene.pillars, o, Eigen::Vector3d(3.0, 0.0, 1.0)));
  EXPECT_FALSE(PillarOccludes(scene.pillars, o, Eigen::Vector3d(1.6, 0.0, 1.0)));
  // A point on the pillar's own surface, facing the camera, is not hidden by it.
  EXPECT_FALSE(PillarOccludes(scene.pillars, o, Eigen::Vector3d(1.7, 0.0, 2.5)));
  EXPECT_TRUE(PillarOccludes(scene.pillars, o, Eigen::Vector3d(2.3, 0.0, 1.0)));  // far side
}

TEST(SceneRenderer, ImagesAreDeterministicTexturedAndDarkInBlackouts) {
  const Scene scene = FlatRoom();
  RenderOptions options;
  options.threads = 2;
  const SceneRenderer renderer(scene, SimCamera(), 3, options);
  const Eigen::Isometry3d T_W_C =
      LookingAlong(Eigen::Vector3d(-2.0, 0.0, 0.6), Eigen::Vector3d(1.0, 0.0, -0.4));
  const cv::Mat a = renderer.Render(T_W_C, 1.0, 5);
  const cv::Mat b = renderer.Render(T_W_C, 1.0, 5);
  ASSERT_EQ(a.rows, 540);
  ASSERT_EQ(a.cols, 720);
  EXPECT_EQ(cv::norm(a, b, cv::NORM_INF), 0.0);
  const cv::Mat noise_only = renderer.Render(T_W_C, 1.0, 6);
  const double diff = cv::norm(a, noise_only, cv::NORM_L2) / std::sqrt(a.total());
  EXPECT_GT(diff, 0.8);  // another frame's noise (σ 1 each: √2 expected)
  EXPECT_LT(diff, 2.0);
  cv::Scalar mean, stddev;
  cv::meanStdDev(a, mean, stddev);
  EXPECT_GT(mean[0], 60.0);
  EXPECT_GT(stddev[0], 20.0);  // texture, not a flat grey
  const cv::Mat dark = renderer.Render(T_W_C, 0.03, 5);
  cv::meanStdDev(dark, mean, stddev);
  EXPECT_LT(mean[0], 6.0);
}

struct FrontEndOnRenderedImages {
  FeatureTrackerTotals totals;
  std::vector<double> errors_px;      // every continued observation against the truth
  std::vector<double> far_errors_px;  // those of points more than 3 m in front of the camera
  std::vector<int> track_lengths;
  int64_t off_surface = 0;  // first observations whose ray met no surface
  int64_t hidden = 0;       // continued observations whose surface point something hides
  int64_t on_pillars = 0;   // continued observations of points on pillars
};

// Renders a simulated sequence, runs the front-end over it with the gyro's rotations, and
// measures every track against the surface point under its first observation: that point,
// projected through the true camera poses, is where the track should be.
FrontEndOnRenderedImages RunFrontEnd(Scenario scenario, double duration_s, uint32_t seed,
                                     const FeatureTrackerOptions& tracker_options = {},
                                     int pillars = 0) {
  SimulatorOptions o;
  o.urdf = vikd::testing::SourcePath("data/robots/anymal_c_class.urdf");
  o.scenario.scenario = scenario;
  o.scenario.duration_s = duration_s;
  o.scenario.seed = seed;
  o.keep_sample_truth = false;
  o.sensors.camera.room_pillars = pillars;
  const SimulationResult r = Simulate(o);
  const std::string dir = vikd::testing::TempDir("rendered_" + std::to_string(seed));
  const std::vector<CameraFrame> frames = RenderSequenceImages(r, o, RenderOptions{}, dir);
  const CameraSimOptions& co = o.sensors.camera;
  const PinholeRadtanCamera camera(co.width, co.height, co.fx, co.fy, co.cx, co.cy, co.distortion);
  const SceneRenderer renderer(r.truth.scene, camera, seed);
  FeatureTracker tracker(camera, tracker_options);
  const Eigen::Matrix3d R_I_C = (r.truth.T_B_I.inverse() * r.truth.T_B_C).linear();
  std::map<int64_t, Eigen::Vector3d> start;  // track → surface point
  std::map<int64_t, int> length;
  FrontEndOnRenderedImages out;
  size_t cursor = 0;
  for (size_t f = 0; f < frames.size(); ++f) {
    Eigen::Matrix3d R_I, R_C;
    const bool rotation = f > 0 && GyroRotation(r.sequence.imu, frames[f - 1].t_ns, frames[f].t_ns,
                                                FromSeconds(0.05), &R_I, &cursor);
    if (rotation) R_C = R_I_C.transpose() * R_I * R_I_C;
    const TrackedFrame tracked = tracker.Track(frames[f].t_ns, ReadGrayImage(frames[f].image_path),
                                               rotation ? &R_C : nullptr);
    const Eigen::Isometry3d T_W_C = TrueCameraPose(r, ToSeconds(frames[f].t_ns));
    for (size_t i = 0; i < tracked.features.size(); ++i) {
      const FeatureObservation& obs = tracked.features[i];
      length[obs.track_id] = tracked.track_lengths[i];
      auto it = start.find(obs.track_id);
      if (it == start.end()) {
        Eigen::Vector3d p_W;
        if (renderer.SurfacePoint(T_W_C, obs.uv, &p_W)) {
          start.emplace(obs.track_id, p_W);
        } else {
          ++out.off_surface;
        }
        continue;
      }
      const Eigen::Vector3d ray_W = it->second - T_W_C.translation();
      RayHit hit;
      if (renderer.CastRay(T_W_C.translation(), ray_W.normalized(), &hit)) {
        if (hit.range < ray_W.norm() - 0.01) {
          ++out.hidden;
        } else if (hit.surface >= kFirstPillarSurface) {
          ++out.on_pillars;
        }
      }
      Eigen::Vector2d uv;
      if (camera.Project(T_W_C.inverse() * it->second, &uv)) {
        out.errors_px.push_back((uv - obs.uv).norm());
        if ((T_W_C.inverse() * it->second).z() > 3.0)
          out.far_errors_px.push_back(out.errors_px.back());
      }
    }
  }
  std::filesystem::remove_all(dir);
  for (const auto& [id, n] : length) out.track_lengths.push_back(n);
  out.totals = tracker.totals();
  return out;
}

using vikd::testing::Quantile;

// The median over observations of their track's length (long tracks count once per frame).
double ObservationMedianLength(const FrontEndOnRenderedImages& fe) {
  std::vector<double> per_observation;
  for (int n : fe.track_lengths) per_observation.insert(per_observation.end(), n, n);
  return Quantile(per_observation, 0.5);
}

void Print(const char* what, const FrontEndOnRenderedImages& fe) {
  std::vector<double> lengths(fe.track_lengths.begin(), fe.track_lengths.end());
  std::printf(
      "%s: %lld frames, %zu tracks, median length %.0f frames (by observation %.0f), inlier ratio "
      "%.3f, error against "
      "truth median %.3f px, p95 %.3f px (beyond 3 m: %.3f, %.3f px), %.1f ms per frame; lost: "
      "KLT %lld, forward-backward %lld, affine %lld, RANSAC %lld; observations of hidden points "
      "%lld, of points on pillars %lld\n",
      what, static_cast<long long>(fe.totals.frames), fe.track_lengths.size(),
      Quantile(lengths, 0.5), ObservationMedianLength(fe), fe.totals.InlierRatio(),
      Quantile(fe.errors_px, 0.5), Quantile(fe.errors_px, 0.95), Quantile(fe.far_errors_px, 0.5),
      Quantile(fe.far_errors_px, 0.95), fe.totals.MeanMs(),
      static_cast<long long>(fe.totals.lost_klt), static_cast<long long>(fe.totals.lost_fb),
      static_cast<long long>(fe.totals.lost_affine), static_cast<long long>(fe.totals.lost_ransac),
      static_cast<long long>(fe.hidden), static_cast<long long>(fe.on_pillars));
}

// Mostly standing (the walk starts after 2 s): the renderer's exposure changes. KLT alone holds
// its points only with the exposure normalization; with the affine refinement (which fits a
// gain per patch) the tracks stay on their points to hundredths of a pixel.
TEST(RenderedFrontEnd, ExposureChangesDoNotMoveTracks) {
  FeatureTrackerOptions klt_only;
  klt_only.affine_refinement = false;
  FeatureTrackerOptions klt_raw = klt_only;
  klt_raw.normalize_exposure = false;
  const FrontEndOnRenderedImages fe = RunFrontEnd(Scenario::kObstacle, 6.0, 7831);
  const FrontEndOnRenderedImages fe_klt = RunFrontEnd(Scenario::kObstacle, 6.0, 7831, klt_only);
  const FrontEndOnRenderedImages fe_raw = RunFrontEnd(Scenario::kObstacle, 6.0, 7831, klt_raw);
  Print("rendered, mostly standing", fe);
  Print("KLT only, exposure normalized", fe_klt);
  Print("KLT only, raw frames", fe_raw);
  ASSERT_GT(fe.errors_px.size(), 1000u);
  EXPECT_EQ(fe.off_surface, 0);
  EXPECT_LT(Quantile(fe.errors_px, 0.5), 0.1);      // measured 0.06
  EXPECT_LT(Quantile(fe.errors_px, 0.95), 1.0);     // 0.62
  EXPECT_LT(Quantile(fe_klt.errors_px, 0.5), 0.1);  // 0.03
  EXPECT_GT(Quantile(fe_raw.errors_px, 0.5), 3.0 * Quantile(fe_klt.errors_px, 0.5));  // 0.34
}

// Walking over obstacles for 8 s: KLT alone drifts as the floor's patches deform, most on the
// floor close to the camera; the affine refinement against the first appearance stops the drift
// (docs/vision.md "Rendered images").
TEST(RenderedFrontEnd, WalkingTracksFollowTheirSurfacePoints) {
  FeatureTrackerOptions klt_only;
  klt_only.affine_refinement = false;
  const FrontEndOnRenderedImages fe = RunFrontEnd(Scenario::kObstacle, 10.0, 7831);
  const FrontEndOnRenderedImages fe_klt = RunFrontEnd(Scenario::kObstacle, 10.0, 7831, klt_only);
  Print("rendered, walking", fe);
  Print("KLT only", fe_klt);
  ASSERT_GT(fe.errors_px.size(), 2000u);
  EXPECT_EQ(fe.off_surface, 0);
  EXPECT_LT(Quantile(fe.errors_px, 0.5), 0.25);  // measured 0.14 (KLT only 0.58)
  EXPECT_LT(Quantile(fe.errors_px, 0.95), 2.0);  // 0.95 (KLT only 6.3)
  EXPECT_LT(Quantile(fe.errors_px, 0.95), 0.5 * Quantile(fe_klt.errors_px, 0.95));
  // Observations by the length of their track: half are in tracks of at least this many frames.
  EXPECT_GE(ObservationMedianLength(fe), 50.0);  // 103 (KLT only 133)
  EXPECT_GT(fe.totals.InlierRatio(), 0.9);       // 0.99
}

// Walking past pillars: their silhouettes cross the background, so corners appear where two
// surfaces meet and tracks go behind them. A track must end (or stay on its own surface) rather
// than slide along the silhouette onto the pillar.
TEST(RenderedFrontEnd, TracksEndBehindPillarsInsteadOfSlidingOntoThem) {
  const FrontEndOnRenderedImages fe = RunFrontEnd(Scenario::kFlat, 10.0, 7841, {}, 10);
  Print("rendered, walking among pillars", fe);
  ASSERT_GT(fe.errors_px.size(), 2000u);
  EXPECT_GT(fe.on_pillars, 300);  // the pillars are in view and tracked
  EXPECT_EQ(fe.off_surface, 0);
  // Measured 0.20 / 2.09 px (the same walk without pillars 0.19 / 1.31 px): silhouette
  // corners add a tail that the back-end's gates and robust loss must handle.
  EXPECT_LT(Quantile(fe.errors_px, 0.5), 0.25);
  EXPECT_LT(Quantile(fe.errors_px, 0.95), 3.0);
  EXPECT_LT(static_cast<double>(fe.hidden), 0.01 * fe.errors_px.size());  // 48 of ~16,000
}

}  // namespace
}  // namespace vikd::sim
