// FG-IKD with the shipped model (data/models/) against FG-IK on held-out simulated slippery
// ground: the learned displacement must lower the 5 m RPE (the paper's claim, Table 2).
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>

#include "test_paths.h"
#include "vikd/estimation/presets.h"
#include "vikd/evaluation/evaluate.h"
#include "vikd/simulation/simulator.h"

namespace vikd {
namespace {

namespace ev = evaluation;

ev::EvaluationResult Evaluate(const Sequence& seq, const RunResult& r) {
  ev::EvaluationOptions eo;
  eo.rpe_delta_m = 5.0;
  return ev::Evaluate(ev::TrajectoryFromGroundTruth(seq.groundtruth, "groundtruth"),
                      ev::TrajectoryFromPoses(r.final_G, "estimate"), eo);
}

TEST(FgIkd, ShippedModelLowersRpeOnHeldOutSlipperyGround) {
  const std::string model = testing::SourcePath("data/models/displacement.onnx");
  ASSERT_TRUE(std::filesystem::exists(model)) << model;
  sim::SimulatorOptions o;
  o.urdf = testing::SourcePath("data/robots/anymal_c_class.urdf");
  o.scenario.scenario = sim::Scenario::kSlippery;
  o.scenario.duration_s = 60.0;
  o.scenario.seed = 7101;  // not a training seed (docs/learning.md §12)
  const Sequence seq = sim::Simulate(o).sequence;
  EstimatorConfig ik, ikd;
  std::string why;
  ASSERT_TRUE(MakePreset("FG-IK", &ik, &why)) << why;
  ASSERT_TRUE(MakePreset("FG-IKD", &ikd, &why)) << why;
  ikd.model_path = model;
  const RunResult r_ik = RunEstimator(seq, ik);
  const RunResult r_ikd = RunEstimator(seq, ikd);
  EXPECT_EQ(r_ikd.stats.reinitializations, 0);
  const ev::EvaluationResult e_ik = Evaluate(seq, r_ik), e_ikd = Evaluate(seq, r_ikd);
  std::printf(
      "[ slippery 60 s seed 7101 ] FG-IK APE %.4f RPE5 %.4f (n %zu); FG-IKD APE %.4f "
      "RPE5 %.4f (n %zu)\n",
      e_ik.ape.rmse, e_ik.rpe.rmse, e_ik.rpe.n, e_ikd.ape.rmse, e_ikd.rpe.rmse, e_ikd.rpe.n);
  ASSERT_GT(e_ik.rpe.n, 3u);
  EXPECT_LT(e_ikd.rpe.rmse, e_ik.rpe.rmse);
}

}  // namespace
}  // namespace vikd
