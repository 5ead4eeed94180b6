// End-to-end tests of the filter presets on fresh simulated slippery sequences.
//
// EKF-IK (error-state EKF, IMU + leg-odometry velocity) against ground truth and against FG-IK
// on the same data. The bounds are loose enough for the filter's normal spread and fail for a
// filter without its leg updates.
//
// EKF-IKD and EKF-ID: the learned-displacement update with the shipped model (seed 7521, used by
// nothing else). The shipped network's per-window error (0.1–0.25 m along the heading) is far
// above the leg-based prediction's, so EKF-IKD cannot beat EKF-IK (docs/RESULTS.md); the test
// asserts what holds: it must not lose more than 10 %, the clones must be exactly the ones
// needed, and the updates must pass the gate. EKF-ID (no legs) must hold the position far
// better than IMU alone.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>

#include "test_paths.h"
#include "vikd/evaluation/evaluate.h"
#include "vikd/runner/presets.h"
#include "vikd/simulation/simulator.h"

namespace vikd {
namespace {

namespace ev = evaluation;

struct Scores {
  double ape = 0, rpe = 0;
};

Scores Score(const Sequence& seq, const RunResult& r) {
  ev::EvaluationOptions eo;
  eo.rpe_delta_m = 5.0;
  const ev::EvaluationResult e =
      ev::Evaluate(ev::TrajectoryFromGroundTruth(seq.groundtruth, "groundtruth"),
                   ev::TrajectoryFromPoses(r.final_G, "estimate"), eo);
  return {e.ape.rmse, e.rpe.rmse};
}

EstimatorConfig Preset(const std::string& name) {
  EstimatorConfig c;
  std::string why;
  EXPECT_TRUE(MakePreset(name, &c, &why)) << why;
  c.model_path = testing::SourcePath("data/models/displacement.onnx");
  return c;
}

TEST(EkfIk, SlipperySequenceTracksGroundTruthLikeFgIk) {
  sim::SimulatorOptions o;
  o.urdf = testing::SourcePath("data/robots/anymal_c_class.urdf");
  o.scenario.scenario = sim::Scenario::kSlippery;
  o.scenario.duration_s = 120.0;
  o.scenario.seed = 7411;
  const Sequence seq = sim::Simulate(o).sequence;

  const RunResult ekf = RunEstimator(seq, Preset("EKF-IK"));
  const RunResult fg = RunEstimator(seq, Preset("FG-IK"));
  EstimatorConfig imu_only = Preset("EKF-IK");
  imu_only.smoother.use_leg_odometry = false;
  const RunResult drift = RunEstimator(seq, imu_only);
  const Scores s_ekf = Score(seq, ekf), s_fg = Score(seq, fg), s_imu = Score(seq, drift);
  std::printf(
      "[ slippery 120 s seed 7411 ] EKF-IK APE %.4f RPE5 %.4f; FG-IK APE %.4f RPE5 %.4f; "
      "EKF without legs APE %.2f\n",
      s_ekf.ape, s_ekf.rpe, s_fg.ape, s_fg.rpe, s_imu.ape);
  EXPECT_LT(s_ekf.ape, 0.1);
  EXPECT_LT(s_ekf.ape, 2.5 * s_fg.ape);
  EXPECT_LT(s_ekf.rpe, 2.0 * s_fg.rpe);
  EXPECT_GT(s_imu.ape, 20 * s_ekf.ape);  // the leg updates are what holds it
  // 20 Hz output, nearly every leg sample used, few gated even on slippery ground.
  EXPECT_NEAR(static_cast<double>(ekf.final_I.size()), 120 * 20, 40);
  const double used = ekf.statistics.Get("leg_updates");
  const double rejected = ekf.statistics.Get("leg_updates_rejected");
  EXPECT_GT(used, 0.8 * 120 * 400);
  EXPECT_LT(rejected, 0.05 * used);
  EXPECT_EQ(ekf.statistics.Get("updates_numerically_rejected"), 0);
}

TEST(EkfIkd, LearnedDisplacementHoldsOnSlipperyGroundAndClonesAreExact) {
  ASSERT_TRUE(std::filesystem::exists(testing::SourcePath("data/models/displacement.onnx")));
  sim::SimulatorOptions o;
  o.urdf = testing::SourcePath("data/robots/anymal_c_class.urdf");
  o.scenario.scenario = sim::Scenario::kSlippery;
  o.scenario.duration_s = 120.0;
  o.scenario.seed = 7521;
  const Sequence seq = sim::Simulate(o).sequence;

  const RunResult ik = RunEstimator(seq, Preset("EKF-IK"));
  const RunResult ikd = RunEstimator(seq, Preset("EKF-IKD"));
  const RunResult id = RunEstimator(seq, Preset("EKF-ID"));
  EstimatorConfig imu_only = Preset("EKF-ID");
  imu_only.use_displacement = false;
  const RunResult imu = RunEstimator(seq, imu_only);
  const Scores s_ik = Score(seq, ik), s_ikd = Score(seq, ikd), s_id = Score(seq, id),
               s_imu = Score(seq, imu);
  std::printf(
      "[ slippery 120 s seed 7521 ] EKF-IK APE %.4f RPE5 %.4f; EKF-IKD APE %.4f RPE5 %.4f; "
      "EKF-ID APE %.3f RPE5 %.3f; IMU only APE %.1f\n",
      s_ik.ape, s_ik.rpe, s_ikd.ape, s_ikd.rpe, s_id.ape, s_id.rpe, s_imu.ape);
  EXPECT_LT(s_ikd.rpe, 1.1 * s_ik.rpe);
  EXPECT_LT(s_ikd.ape, 1.1 * s_ik.ape);
  EXPECT_LT(s_id.ape, 0.05 * s_imu.ape);  // the network alone holds the position

  const EstimatorStatistics& st = ikd.statistics;
  // 20 Hz from the second second on; the first second has no clone one window back.
  const double updates = st.Get("updaters/displacement.updates");
  const double rejected = st.Get("updaters/displacement.updates_rejected");
  EXPECT_NEAR(updates + rejected, 20 * 119, 30);
  EXPECT_LT(rejected, 0.1 * updates);
  EXPECT_NEAR(st.Get("updaters/displacement.no_clone"), 20, 2);
  EXPECT_EQ(st.Get("updaters/displacement.skipped_inference"), 0);
  // Exactly the clones a 1 s window at 20 Hz needs: 20, and the new one at the tick.
  EXPECT_EQ(st.Get("max_clones"), 21);
  EXPECT_EQ(ikd.displacement_records.size(), static_cast<size_t>(updates + rejected));
  // Every filter run reports its consistency against the ground truth.
  EXPECT_GT(st.Get("consistency/samples"), 2000);
  EXPECT_GT(st.Get("consistency/nees_position_mean"), 0);
}

}  // namespace
}  // namespace vikd
