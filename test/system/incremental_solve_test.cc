// The incremental solve (IncrementalWindowSolver, docs/estimation.md "Incremental solve") on a
// simulated sequence at the paper's FG-IKD setting (40 Hz nodes, a learned factor every node
// skipping 40) and on FG-IK at 20 Hz: the same estimates as the full re-solve within a few
// millimetres, with the marginalization taken from the cache and few rebuilds. Seed 7711 is in
// no other test or table.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>

#include "test_paths.h"
#include "vikd/evaluation/evaluate.h"
#include "vikd/runner/presets.h"
#include "vikd/simulation/simulator.h"

namespace vikd {
namespace {

namespace ev = evaluation;

Sequence Simulate(double duration_s, uint64_t seed) {
  sim::SimulatorOptions o;
  o.urdf = testing::SourcePath("data/robots/anymal_c_class.urdf");
  o.scenario.scenario = sim::Scenario::kFlat;
  o.scenario.duration_s = duration_s;
  o.scenario.seed = seed;
  return sim::Simulate(o).sequence;
}

RunResult Run(const Sequence& seq, const std::string& preset, double rate_hz, bool incremental) {
  EstimatorConfig c;
  std::string why;
  EXPECT_TRUE(MakePreset(preset, &c, &why)) << why;
  c.model_path = testing::SourcePath("data/models/displacement.onnx");
  c.smoother.node_rate_hz = rate_hz;
  c.displacement.rate_hz = rate_hz;
  c.smoother.solver.incremental = incremental;
  return RunEstimator(seq, c);
}

double Ape(const Sequence& seq, const RunResult& r) {
  return ev::Evaluate(ev::TrajectoryFromGroundTruth(seq.groundtruth, "groundtruth"),
                      ev::TrajectoryFromPoses(r.final_G, "estimate"), ev::EvaluationOptions())
      .ape.rmse;
}

void ExpectSameEstimates(const Sequence& seq, const std::string& preset, double rate_hz) {
  const RunResult full = Run(seq, preset, rate_hz, false);
  const RunResult inc = Run(seq, preset, rate_hz, true);
  ASSERT_EQ(full.final_G.size(), inc.final_G.size());
  double max_dp = 0.0;
  for (size_t i = 0; i < full.final_G.size(); ++i) {
    max_dp = std::max(max_dp, (full.final_G[i].p - inc.final_G[i].p).norm());
  }
  const double ape_full = Ape(seq, full), ape_inc = Ape(seq, inc);
  const double updates = inc.statistics.Get("updates");
  const double rebuilds = inc.statistics.Get("timing/incremental_rebuilds");
  const double absorbed = inc.statistics.Get("timing/incremental_absorbed_marginalizations");
  const double marginalized = inc.statistics.Get("marginalizations");
  std::printf(
      "[ %s %.0f Hz ] APE full %.4f incremental %.4f, max position difference %.4f m, "
      "rebuilds %.0f of %.0f updates, priors from the cache %.0f of %.0f\n",
      preset.c_str(), rate_hz, ape_full, ape_inc, max_dp, rebuilds, updates, absorbed,
      marginalized);
  EXPECT_LT(max_dp, 0.005);
  EXPECT_NEAR(ape_inc, ape_full, 0.05 * ape_full + 0.001);
  EXPECT_GT(inc.statistics.Get("timing/incremental_mean_frozen_nodes"), 0.5 * rate_hz * 3);
  EXPECT_GT(absorbed, 0.9 * marginalized);
  EXPECT_LT(rebuilds, 0.03 * updates);
  EXPECT_EQ(inc.statistics.Get("reinitializations"), 0);
}

TEST(IncrementalSolve, FgIkdAt40HzMatchesTheFullResolve) {
  ASSERT_TRUE(std::filesystem::exists(testing::SourcePath("data/models/displacement.onnx")));
  ExpectSameEstimates(Simulate(40.0, 7711), "FG-IKD", 40.0);
}

// The paper's FG-IKD setting with the shipped config's solver (incremental, marginalization in
// batches of 0.1 s) against the full batch of the same graph, with the bounds of
// FgIk.FixedLagStaysCloseToFullBatch (about 10× what FG-IK measures there).
TEST(IncrementalSolve, FgIkdAt40HzFixedLagStaysCloseToFullBatch) {
  const Sequence seq = Simulate(30.0, 7711);
  EstimatorConfig c;
  std::string why;
  ASSERT_TRUE(MakePreset("FG-IKD", &c, &why)) << why;
  c.model_path = testing::SourcePath("data/models/displacement.onnx");
  c.smoother.node_rate_hz = 40.0;
  c.displacement.rate_hz = 40.0;
  c.smoother.marginalize_batch_s = 0.1;
  ASSERT_TRUE(c.smoother.solver.incremental);
  const RunResult fl = RunEstimator(seq, c);
  EstimatorConfig batch = c;
  batch.smoother.batch = true;
  batch.smoother.batch_max_iterations = 100;
  batch.initial_guess = fl.final_I;
  const RunResult full = RunEstimator(seq, batch);
  EXPECT_EQ(full.statistics.Get("batch/converged"), 1) << "batch reference did not converge";
  EXPECT_GT(full.statistics.Get("batch/iterations"), 1);
  ASSERT_EQ(fl.final_I.size(), full.final_I.size());
  double sum_sq = 0.0;
  for (size_t i = 0; i < fl.final_I.size(); ++i) {
    ASSERT_EQ(fl.final_I[i].t_ns, full.final_I[i].t_ns);
    sum_sq += (fl.final_I[i].p_W_I - full.final_I[i].p_W_I).squaredNorm();
  }
  const double rms = std::sqrt(sum_sq / static_cast<double>(fl.final_I.size()));
  const double final_diff = (fl.final_I.back().p_W_I - full.final_I.back().p_W_I).norm();
  std::printf("[ FG-IKD 40 Hz fixed-lag vs batch, 30 s ] RMS %.4f m, final %.4f m\n", rms,
              final_diff);
  EXPECT_LT(rms, 0.02);
  EXPECT_LT(final_diff, 0.01);
}

TEST(IncrementalSolve, FgIkAt20HzMatchesTheFullResolve) {
  ExpectSameEstimates(Simulate(40.0, 7711), "FG-IK", 20.0);
}

}  // namespace
}  // namespace vikd
