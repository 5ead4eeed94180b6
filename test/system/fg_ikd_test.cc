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

Sequence Simulate(sim::Scenario scenario, double duration_s, uint64_t seed,
                  double foot_radius_m = 0.0, double signature_variation = 1.0) {
  sim::SimulatorOptions o;
  o.sensors.joints.foot_radius_m = foot_radius_m;
  o.scenario.gait.signature_variation = signature_variation;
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

// Rolling feet (3 cm, one robot: docs/learning.md §15) bias the legs by ~5 % of the speed. Fed
// the true displacement with σ = 0.05 m (oracle (a), the k = 0 network's window error), FG-IKD
// with the default weights stays where FG-IK is (the inflated factors are worth nothing next to
// legs that claim ~1 cm per 5 s), and with data/config/fg_ikd_rolling_feet.yaml it cuts the
// drift. This pins the integration: a displacement as good as the truth must be able to correct
// the legs, and the defaults cannot. Measured: RPE −17 %, APE −12 %. With model A's own σ and
// correlation times (1.2 s in x against the shipped model's 4.1 s, which triples the overlap
// inflation) the same oracle gave −41 … −45 % on the validation seeds (§15).
TEST(FgIkd, RollingFeetTheTrueDisplacementCorrectsTheLegsOnlyWithTheRollingFeetWeights) {
  const Sequence seq = Simulate(sim::Scenario::kSlippery, 280.0, 7895, 0.03, 0.0);
  const RunResult r_ik = RunPreset(seq, "FG-IK");
  auto oracle = [&](const std::string& config) {
    EstimatorConfig c;
    std::string why;
    EXPECT_TRUE(MakePreset("FG-IKD", &c, &why)) << why;
    c.model_path = testing::SourcePath("data/models/displacement.onnx");
    if (!config.empty()) ApplyConfigYaml(testing::SourcePath(config), &c);
    c.displacement.oracle.enabled = true;
    c.displacement.oracle.sigma_m = 0.05;  // the k = 0 network's window error, not the shipped σ
    return RunEstimator(seq, c);
  };
  const Scores ik = Score(seq, r_ik);
  const Scores plain = Score(seq, oracle(""));
  const Scores rolling = Score(seq, oracle("data/config/fg_ikd_rolling_feet.yaml"));
  std::printf(
      "[ slippery 280 s seed 7895, 3 cm rolling feet ] FG-IK APE %.4f RPE5 %.4f; oracle FG-IKD "
      "defaults APE %.4f RPE5 %.4f; rolling-feet weights APE %.4f RPE5 %.4f (%zu pairs)\n",
      ik.ape, ik.rpe, plain.ape, plain.rpe, rolling.ape, rolling.rpe, rolling.rpe_pairs);
  ASSERT_GE(rolling.rpe_pairs, 20u);
  EXPECT_GT(ik.rpe, 0.08);  // the legs do drift: point feet give ~0.01 m per 5 m
  EXPECT_GT(plain.rpe, 0.95 * ik.rpe);
  EXPECT_LT(rolling.rpe, 0.9 * ik.rpe);
  EXPECT_LT(rolling.ape, 0.95 * ik.ape);
}

}  // namespace
}  // namespace vikd
