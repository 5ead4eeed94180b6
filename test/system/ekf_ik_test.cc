// End-to-end: EKF-IK (error-state EKF, IMU + leg-odometry velocity) on a fresh simulated
// slippery sequence against ground truth and against FG-IK on the same data. The bounds are
// loose enough for the filter's normal spread and fail for a filter without its leg updates.
#include <gtest/gtest.h>

#include <cstdio>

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

}  // namespace
}  // namespace vikd
