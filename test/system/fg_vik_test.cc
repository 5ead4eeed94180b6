// FG-VIK: the simulator's camera tracks, the reprojection model and the smoother together.
// Seeds 7611–7614, 7862–7864 are used by no other test, training run or table.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include "preset_runs.h"
#include "test_paths.h"
#include "vikd/evaluation/evaluate.h"
#include "vikd/runner/presets.h"
#include "vikd/simulation/simulator.h"
#include "vikd/vision/reprojection_model.h"

namespace vikd {
namespace {

namespace ev = evaluation;

sim::SimulationResult Simulate(sim::Scenario scenario, double duration_s, uint64_t seed,
                               bool noise) {
  sim::SimulatorOptions o;
  o.urdf = testing::SourcePath("data/robots/anymal_c_class.urdf");
  o.scenario.scenario = scenario;
  o.scenario.duration_s = duration_s;
  o.scenario.seed = seed;
  if (!noise) o.sensors = sim::SensorOptions::NoiseFree();
  return sim::Simulate(o);
}

// The true landmark seen from the true IMU pose through calibration.yaml's camera and
// extrinsics lands on the simulator's noise-free pixel: the model and the simulator agree.
TEST(FgVik, SimulatedTracksAreTheReprojectionModelOfTheTruth) {
  const sim::SimulationResult r = Simulate(sim::Scenario::kFlat, 6.0, 7611, false);
  const Sequence& seq = r.sequence;
  ASSERT_FALSE(seq.features.empty());
  const ReprojectionModel model(seq.calibration.imu, seq.calibration.cameras.at(0));
  const Eigen::Isometry3d T_I_G = ImuToGroundTruthFrame(seq.calibration);
  size_t g = 0;
  std::vector<double> errors;
  for (size_t k = 0; k < seq.features.size(); ++k) {
    const FeatureObservation& f = seq.features[k];
    while (g + 1 < seq.groundtruth.size() && seq.groundtruth[g].t_ns < f.t_ns) ++g;
    const GroundTruthState& gt = seq.groundtruth[g];
    if (gt.t_ns != f.t_ns) continue;  // frames fall on ground-truth samples
    Eigen::Isometry3d T_W_G = Eigen::Isometry3d::Identity();
    T_W_G.linear() = gt.q_W.toRotationMatrix();
    T_W_G.translation() = gt.p_W;
    const Eigen::Isometry3d T_W_I = T_W_G * T_I_G.inverse();
    const Eigen::Quaterniond q(T_W_I.linear());
    const double pose[7] = {T_W_I.translation().x(),
                            T_W_I.translation().y(),
                            T_W_I.translation().z(),
                            q.x(),
                            q.y(),
                            q.z(),
                            q.w()};
    const Eigen::Vector3d& p_W = r.truth.scene.landmarks.at(r.truth.features[k].landmark).p_W;
    Eigen::Vector2d uv;
    ASSERT_EQ(model.ProjectWorldPoint(pose, p_W.data(), &uv), ReprojectionStatus::kOk);
    errors.push_back((uv - f.uv).norm());
  }
  ASSERT_GT(errors.size(), 1000u);
  std::sort(errors.begin(), errors.end());
  // 0.007 px today: the ground truth is stored to 1e-9 m / 1e-9 rad; 1 mm of extrinsic error
  // at 5 m would be 0.1 px.
  EXPECT_LT(errors.back(), 0.02) << "median " << errors[errors.size() / 2];
}

using testing::Ape;
using testing::RunPreset;

// The window with landmarks on the simulator's noisy tracks (0.8 px, 2 % wrong associations):
// landmarks are triangulated, capped, gated and leave with the window; the estimate is finite
// and close to the truth.
TEST(FgVik, NoisyTracksBuildLandmarksAndRejectOutliers) {
  const sim::SimulationResult r = Simulate(sim::Scenario::kFlat, 20.0, 7612, true);
  const RunResult vik = RunPreset(r.sequence, "FG-VIK");
  const EstimatorStatistics& st = vik.statistics;
  int64_t outliers = 0;
  for (const sim::FeatureTruth& f : r.truth.features) outliers += f.outlier ? 1 : 0;
  ASSERT_GT(outliers, 100);
  EXPECT_GT(st.Get("plugins/vision.landmarks_triangulated"), 300);
  EXPECT_GT(st.Get("plugins/vision.observations_added"), 8000);
  EXPECT_LE(st.Get("plugins/vision.landmarks_max"), VisionPluginOptions().max_landmarks);
  EXPECT_GT(st.Get("plugins/vision.landmarks_left_with_window") +
                st.Get("plugins/vision.landmarks_marginalized"),
            200);
  // Wrong associations are mostly caught before they reach the window or right after.
  const double rejected = st.Get("plugins/vision.observations_rejected_at_insertion") +
                          st.Get("plugins/vision.observations_rejected_after_solve") +
                          st.Get("plugins/vision.triangulation_bad_reprojection");
  EXPECT_GT(st.Get("plugins/vision.observations_rejected_at_insertion"),
            0.6 * static_cast<double>(outliers));
  std::printf(
      "outliers %lld, rejected %.0f (insertion %.0f, after solve %.0f, triangulation %.0f)\n",
      static_cast<long long>(outliers), rejected,
      st.Get("plugins/vision.observations_rejected_at_insertion"),
      st.Get("plugins/vision.observations_rejected_after_solve"),
      st.Get("plugins/vision.triangulation_bad_reprojection"));
  for (const PoseSample& p : vik.final_G) ASSERT_TRUE(p.p.allFinite());
  EXPECT_LT(Ape(r.sequence, vik), 0.03);
}

// With every sensor noise-free and the tracks stated at 0.01 px, vision must not pull the window
// off the truth. FG-IK is at 0.04 mm here; FG-VIK at 0.2 mm with the `drop` rule and 0.64 mm
// with the default `marginalize`, whose landmark priors are linearizations of the projection
// (docs/estimation.md "Landmarks in the window"). A wrong extrinsic or time stamp would cost
// centimetres: 1 mm of camera offset is 0.1 px at 5 m, ten times the stated σ.
TEST(FgVik, ExactTracksKeepTheWindowOnTheTruth) {
  const sim::SimulationResult r = Simulate(sim::Scenario::kFlat, 20.0, 7613, false);
  const double ik = Ape(r.sequence, RunPreset(r.sequence, "FG-IK"));
  const double vik = Ape(r.sequence, RunPreset(r.sequence, "FG-VIK"));
  EXPECT_LT(ik, 2e-4);
  EXPECT_LT(vik, 1e-3) << "FG-IK " << ik << " FG-VIK " << vik;
}

// Anchored inverse depth (vision_landmarks: inverse_depth): on exact tracks the anchor's bearing
// is exact, so the window must stay on the truth as with world points; on noisy tracks every
// landmark whose anchor leaves while the window still sees it is re-anchored (not lost), and
// the estimate stays close to the truth (it is 3x the world point's APE here: the anchor's
// pixel noise is not modelled, docs/estimation.md "Landmarks in the window").
TEST(FgVik, AnchoredLandmarksAreReanchoredAndKeepTheWindowOnTheTruth) {
  EstimatorConfig c;
  std::string why;
  ASSERT_TRUE(MakePreset("FG-VIK", &c, &why)) << why;
  c.vision.parametrization = VisionPluginOptions::Parametrization::kInverseDepth;
  const sim::SimulationResult exact = Simulate(sim::Scenario::kFlat, 20.0, 7613, false);
  const RunResult e = RunEstimator(exact.sequence, c);
  EXPECT_LT(Ape(exact.sequence, e), 1e-3);
  EXPECT_GT(e.statistics.Get("plugins/vision.landmarks_triangulated"), 300);

  const sim::SimulationResult noisy = Simulate(sim::Scenario::kSlippery, 20.0, 7864, true);
  const RunResult id = RunEstimator(noisy.sequence, c);
  const RunResult wp = RunPreset(noisy.sequence, "FG-VIK");
  const EstimatorStatistics& st = id.statistics;
  std::printf(
      "inverse depth: %.0f landmarks, %.0f re-anchored, %.0f marginalized; APE %.4f m "
      "(world points %.4f m)\n",
      st.Get("plugins/vision.landmarks_triangulated"),
      st.Get("plugins/vision.landmarks_reanchored"),
      st.Get("plugins/vision.landmarks_marginalized"), Ape(noisy.sequence, id),
      Ape(noisy.sequence, wp));
  EXPECT_GT(st.Get("plugins/vision.landmarks_reanchored"), 10);
  EXPECT_GT(st.Get("plugins/vision.landmarks_marginalized"), 100);
  EXPECT_EQ(wp.statistics.Get("plugins/vision.landmarks_reanchored"), 0);
  for (const PoseSample& p : id.final_G) ASSERT_TRUE(p.p.allFinite());
  EXPECT_LT(Ape(noisy.sequence, id), 0.03);

  // The anchored point (α, β, ρ) weighs the anchor's pixel like every other: it is the world
  // point's model in other coordinates, so it must track it closely, on exact and noisy tracks.
  c.vision.parametrization = VisionPluginOptions::Parametrization::kAnchoredPoint;
  EXPECT_LT(Ape(exact.sequence, RunEstimator(exact.sequence, c)), 1e-3);
  const RunResult ap = RunEstimator(noisy.sequence, c);
  const double ape_ap = Ape(noisy.sequence, ap), ape_wp = Ape(noisy.sequence, wp);
  std::printf("anchored point: %.0f re-anchored; APE %.4f m\n",
              ap.statistics.Get("plugins/vision.landmarks_reanchored"), ape_ap);
  EXPECT_GT(ap.statistics.Get("plugins/vision.landmarks_reanchored"), 10);
  EXPECT_LT(std::abs(ape_ap - ape_wp), 0.2 * ape_wp + 5e-4);
}

RunResult RunVik(const Sequence& seq, VisionPluginOptions::LeavingRule rule, double span_s) {
  EstimatorConfig c;
  std::string why;
  EXPECT_TRUE(MakePreset("FG-VIK", &c, &why)) << why;
  c.vision.leaving_rule = rule;
  c.vision.marginalize_span_s = span_s;
  return RunEstimator(seq, c);
}

// Landmarks leave the window through the prior (the default rule) instead of losing the
// observations of every node that leaves: on slippery ground, where the legs drift, that is what
// makes vision help (before the rule FG-VIK was no better than FG-IK there, docs/estimation.md
// "Landmarks in the window").
TEST(FgVik, LandmarksLeavingThroughThePriorBeatDroppingTheirObservations) {
  const sim::SimulationResult r = Simulate(sim::Scenario::kSlippery, 30.0, 7614, true);
  using Rule = VisionPluginOptions::LeavingRule;
  const VisionPluginOptions defaults;
  const RunResult kept = RunVik(r.sequence, defaults.leaving_rule, defaults.marginalize_span_s);
  const RunResult dropped = RunVik(r.sequence, Rule::kDrop, defaults.marginalize_span_s);
  const double ik = Ape(r.sequence, RunPreset(r.sequence, "FG-IK"));
  const double vik = Ape(r.sequence, kept);
  const double vik_drop = Ape(r.sequence, dropped);
  std::printf("APE FG-IK %.4f, FG-VIK %.4f, FG-VIK dropping observations %.4f m\n", ik, vik,
              vik_drop);
  EXPECT_GT(kept.statistics.Get("plugins/vision.landmarks_marginalized"), 100);
  EXPECT_EQ(dropped.statistics.Get("plugins/vision.landmarks_marginalized"), 0);
  EXPECT_LT(vik, 0.8 * vik_drop);
  EXPECT_LT(vik, ik);
  // With a zero span no landmark qualifies: the rule falls back to dropping.
  const RunResult none = RunVik(r.sequence, Rule::kMarginalize, 0.0);
  EXPECT_EQ(none.statistics.Get("plugins/vision.landmarks_marginalized"), 0);
  EXPECT_EQ(Ape(r.sequence, none), vik_drop);
}

// vision_max_track_observations: a track feeds one landmark for at most N nodes (or
// vision_max_track_span_s seconds), then a new
// landmark is triangulated from its later observations (docs/estimation.md "Landmarks in the
// window"). The simulated tracks run up to 100 frames, so with N = 10 many are split, and each
// split adds a landmark; N = 0 splits none.
TEST(FgVik, LongTracksFeedLandmarksOfBoundedLength) {
  const sim::SimulationResult r = Simulate(sim::Scenario::kFlat, 15.0, 7862, true);
  EstimatorConfig c;
  std::string why;
  ASSERT_TRUE(MakePreset("FG-VIK", &c, &why)) << why;
  c.vision.max_track_observations = 10;
  const RunResult split = RunEstimator(r.sequence, c);
  c.vision.max_track_observations = 0;
  const RunResult whole = RunEstimator(r.sequence, c);
  const EstimatorStatistics& a = split.statistics;
  const EstimatorStatistics& b = whole.statistics;
  EXPECT_GT(a.Get("plugins/vision.tracks_split"), 200);
  EXPECT_EQ(b.Get("plugins/vision.tracks_split"), 0);
  // Every split starts a landmark that needs its own triangulation.
  EXPECT_GT(a.Get("plugins/vision.landmarks_triangulated"),
            b.Get("plugins/vision.landmarks_triangulated") + 100);
  // Observations per landmark: at most 10 (the first triangulation needs 3 of them).
  EXPECT_LE(a.Get("plugins/vision.observations_added"),
            10.0 * a.Get("plugins/vision.landmarks_triangulated"));
  std::printf(
      "split %.0f tracks: %.0f landmarks (%.0f without), %.0f observations; APE %.4f m "
      "(%.4f without)\n",
      a.Get("plugins/vision.tracks_split"), a.Get("plugins/vision.landmarks_triangulated"),
      b.Get("plugins/vision.landmarks_triangulated"), a.Get("plugins/vision.observations_added"),
      Ape(r.sequence, split), Ape(r.sequence, whole));
  for (const PoseSample& p : split.final_G) ASSERT_TRUE(p.p.allFinite());
  EXPECT_LT(Ape(r.sequence, split), 0.03);
  // The same bound in time: 0.5 s at 20 Hz frames is at most 11 node observations.
  c.vision.max_track_span_s = 0.5;
  const RunResult timed = RunEstimator(r.sequence, c);
  const EstimatorStatistics& t = timed.statistics;
  EXPECT_GT(t.Get("plugins/vision.tracks_split"), 200);
  EXPECT_LE(t.Get("plugins/vision.observations_added"),
            11.0 * t.Get("plugins/vision.landmarks_triangulated"));
  EXPECT_LT(Ape(r.sequence, timed), 0.03);
  c.vision.max_track_span_s = -1.0;
  EXPECT_FALSE(c.IsValid(&why));
  c.vision.max_track_span_s = 0.0;
  c.vision.max_track_observations = 2;  // below min_track_observations (3)
  EXPECT_FALSE(c.IsValid(&why));
}

// The fixed-lag window with landmarks leaving through the prior against the full batch of the
// same graph (every node, landmark and observation kept, solved to convergence from the
// fixed-lag result), as FgIk.FixedLagStaysCloseToFullBatch does without vision. Measured
// (24 December 2026): RMS difference 0.0029 m, final 0.0017 m; APE fixed-lag 0.0026 m, batch
// 0.0029 m, FG-IK 0.0073 m. Before the batch re-triangulated its landmarks for the insertion
// gate it gated against their first triangulation, threw away 18 % of the observations (the
// later ones of long tracks) and ended at 0.0080 m, 0.011 m from the window (docs/estimation.md
// "Landmarks in the window"); the bounds sit between the two.
TEST(FgVik, FixedLagStaysCloseToFullBatch) {
  const sim::SimulationResult r = Simulate(sim::Scenario::kSlippery, 30.0, 7863, true);
  const Sequence& seq = r.sequence;
  EstimatorConfig fixed_lag;
  std::string why;
  ASSERT_TRUE(MakePreset("FG-VIK", &fixed_lag, &why)) << why;
  const RunResult fl = RunEstimator(seq, fixed_lag);
  EstimatorConfig batch = fixed_lag;
  batch.smoother.batch = true;
  batch.smoother.batch_max_iterations = 100;
  batch.initial_guess = fl.final_I;
  // Nothing leaves a batch, so the window's landmark cap would stop triangulation early.
  batch.vision.max_landmarks = 1000000;
  const RunResult full = RunEstimator(seq, batch);
  EXPECT_EQ(full.statistics.Get("batch/converged"), 1) << "batch reference did not converge";
  EXPECT_LT(full.statistics.Get("batch/final_cost"), full.statistics.Get("batch/initial_cost"));
  EXPECT_GT(full.statistics.Get("plugins/vision.landmarks_triangulated"),
            0.8 * fl.statistics.Get("plugins/vision.landmarks_triangulated"));
  const testing::TrajectoryDifference diff = testing::CompareNodeTrajectories(fl, full);
  const double rms = diff.rms, final_diff = diff.final;
  const double ape_fl = Ape(seq, fl), ape_batch = Ape(seq, full);
  const double ape_ik = Ape(seq, RunPreset(seq, "FG-IK"));
  std::printf(
      "FG-VIK fixed-lag vs batch, 30 s: RMS position difference %.4f m, final %.4f m; APE "
      "fixed-lag %.4f, batch %.4f, FG-IK %.4f m; landmarks %.0f / %.0f\n",
      rms, final_diff, ape_fl, ape_batch, ape_ik,
      fl.statistics.Get("plugins/vision.landmarks_triangulated"),
      full.statistics.Get("plugins/vision.landmarks_triangulated"));
  // The batch keeps what the window keeps: nothing solved means nothing gated away after a
  // solve, and the re-triangulated landmarks accept the later observations of long tracks.
  EXPECT_EQ(full.statistics.Get("plugins/vision.observations_rejected_after_solve"), 0);
  EXPECT_LT(full.statistics.Get("plugins/vision.observations_rejected_at_insertion"),
            2.0 * fl.statistics.Get("plugins/vision.observations_rejected_at_insertion") + 100);
  EXPECT_LT(rms, 0.006);
  EXPECT_LT(final_diff, 0.006);
  EXPECT_LT(ape_fl, ape_batch + 0.001);
  EXPECT_LT(ape_batch, ape_fl + 0.002);
  EXPECT_LT(ape_batch, 0.6 * ape_ik);
}

}  // namespace
}  // namespace vikd
