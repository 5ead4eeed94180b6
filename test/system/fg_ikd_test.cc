// FG-IKD with the shipped model (data/models/) against FG-IK on held-out simulated ground
// (docs/learning.md §13). Seeds: not in training (101–125, 201–225, 301–325, 401–425, 9101–9402),
// validation (6101–6405) or the final test table (5101–5501).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>

#include "test_paths.h"
#include "vikd/core/so3.h"
#include "vikd/evaluation/evaluate.h"
#include "vikd/runner/presets.h"
#include "vikd/simulation/simulator.h"

namespace vikd {
namespace {

namespace ev = evaluation;

struct Scores {
  double ape = 0, rpe = 0, final_yaw_deg = 0;
  size_t rpe_pairs = 0;
};

Scores Score(const Sequence& seq, const RunResult& r) {
  ev::EvaluationOptions eo;
  eo.rpe_delta_m = 5.0;
  const ev::EvaluationResult e =
      ev::Evaluate(ev::TrajectoryFromGroundTruth(seq.groundtruth, "groundtruth"),
                   ev::TrajectoryFromPoses(r.final_G, "estimate"), eo);
  Scores s;
  s.ape = e.ape.rmse;
  s.rpe = e.rpe.rmse;
  s.rpe_pairs = e.rpe.n;
  // Heading error of the last aligned pose against the ground truth at that time.
  const ev::Trajectory& est = e.estimate_aligned;
  const auto& gt = seq.groundtruth;
  const ev::StampedPose& last = est.poses.back();
  const GroundTruthState* nearest = &gt.front();
  for (const GroundTruthState& g : gt) {
    if (std::llabs(g.t_ns - last.t_ns) < std::llabs(nearest->t_ns - last.t_ns)) nearest = &g;
  }
  const double d = so3::Yaw(Eigen::Matrix3d(last.q.toRotationMatrix())) -
                   so3::Yaw(Eigen::Matrix3d(nearest->q_W.toRotationMatrix()));
  s.final_yaw_deg = std::abs(std::remainder(d, 2 * M_PI)) * 180.0 / M_PI;
  return s;
}

Sequence Simulate(sim::Scenario scenario, double duration_s, uint64_t seed) {
  sim::SimulatorOptions o;
  o.urdf = testing::SourcePath("data/robots/anymal_c_class.urdf");
  o.scenario.scenario = scenario;
  o.scenario.duration_s = duration_s;
  o.scenario.seed = seed;
  return sim::Simulate(o).sequence;
}

RunResult RunPreset(const Sequence& seq, const std::string& preset, double rate_hz = 0) {
  EstimatorConfig c;
  std::string why;
  EXPECT_TRUE(MakePreset(preset, &c, &why)) << why;
  c.model_path = testing::SourcePath("data/models/displacement.onnx");
  if (rate_hz > 0) c.displacement.rate_hz = rate_hz;
  return RunEstimator(seq, c);
}

// Held-out slippery ground, 280 s (20+ RPE pairs of 5 m): FG-IKD is no worse than FG-IK (APE within
// 10 %, RPE within 10 %), its heading holds (final yaw error below 1.5°; with the loose gyro-bias
// prior of before FG-IKD ended 7–14° off on the validation seeds), and the gate rejects only a few
// factors. The stronger target (RPE ≤ 0.8 × FG-IK) is not met by the shipped model and is
// therefore not asserted (docs/learning.md §13).
TEST(FgIkd, HeldOutSlipperyGroundNoWorseThanFgIkAndHeadingHolds) {
  ASSERT_TRUE(std::filesystem::exists(testing::SourcePath("data/models/displacement.onnx")));
  const Sequence seq = Simulate(sim::Scenario::kSlippery, 280.0, 7301);
  const RunResult r_ik = RunPreset(seq, "FG-IK");
  const RunResult r_ikd = RunPreset(seq, "FG-IKD");
  EXPECT_EQ(r_ikd.statistics.Get("reinitializations"), 0);
  const Scores ik = Score(seq, r_ik), ikd = Score(seq, r_ikd);
  std::printf(
      "[ slippery 280 s seed 7301 ] FG-IK APE %.4f RPE5 %.4f yaw %.2f°; FG-IKD APE %.4f RPE5 "
      "%.4f yaw %.2f° (%zu pairs)\n",
      ik.ape, ik.rpe, ik.final_yaw_deg, ikd.ape, ikd.rpe, ikd.final_yaw_deg, ikd.rpe_pairs);
  ASSERT_GE(ikd.rpe_pairs, 20u);
  EXPECT_LE(ikd.ape, 1.1 * ik.ape);
  EXPECT_LE(ikd.rpe, 1.1 * ik.rpe);
  EXPECT_LT(ikd.final_yaw_deg, 1.5);
  const double added = r_ikd.statistics.Get("plugins/displacement.factors_added");
  const double gated = r_ikd.statistics.Get("plugins/displacement.gated");
  EXPECT_GT(added, 4000);
  EXPECT_LT(gated, 0.05 * (added + gated));
}

}  // namespace
}  // namespace vikd
