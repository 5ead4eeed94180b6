// End-to-end: FG-IK on short simulated sequences against ground truth, determinism, and the
// fixed-lag smoother against the full-batch solution of the same graph.
#include <gtest/gtest.h>

#include <cmath>

#include "test_paths.h"
#include "vikd/estimation/presets.h"
#include "vikd/evaluation/evaluate.h"
#include "vikd/simulation/simulator.h"

namespace vikd {
namespace {

namespace ev = evaluation;

Sequence Simulate(sim::Scenario scenario, double duration_s, uint32_t seed) {
  sim::SimulatorOptions o;
  o.urdf = testing::SourcePath("data/robots/anymal_c_class.urdf");
  o.scenario.scenario = scenario;
  o.scenario.duration_s = duration_s;
  o.scenario.seed = seed;
  return sim::Simulate(o).sequence;
}

ev::Trajectory ToTrajectory(const std::vector<PoseSample>& poses) {
  ev::Trajectory t;
  t.name = "estimate";
  for (const auto& p : poses) {
    ev::StampedPose s;
    s.t_ns = p.t_ns;
    s.p = p.p;
    s.q = p.q;
    t.poses.push_back(s);
  }
  return t;
}

ev::Trajectory GroundTruth(const Sequence& seq) {
  ev::Trajectory t;
  t.name = "groundtruth";
  for (const auto& g : seq.groundtruth) {
    ev::StampedPose s;
    s.t_ns = g.t_ns;
    s.p = g.p_W;
    s.q = g.q_W;
    t.poses.push_back(s);
  }
  return t;
}

EstimatorConfig FgIk() {
  EstimatorConfig c;
  std::string why;
  EXPECT_TRUE(MakePreset("FG-IK", &c, &why)) << why;
  return c;
}

double ApeRmse(const Sequence& seq, const RunResult& r) {
  ev::EvaluationOptions eo;
  return ev::Evaluate(GroundTruth(seq), ToTrajectory(r.final_G), eo).ape.rmse;
}

bool AllFinite(const RunResult& r) {
  for (const auto& s : r.final_I) {
    if (!s.p_W_I.allFinite() || !s.v_W_I.allFinite() || !s.q_W_I.coeffs().allFinite()) {
      return false;
    }
  }
  return true;
}

TEST(FgIk, FlatSequenceTracksGroundTruth) {
  const Sequence seq = Simulate(sim::Scenario::kFlat, 30.0, 11);
  const RunResult r = RunEstimator(seq, FgIk());
  ASSERT_GT(r.final_I.size(), 500u);
  EXPECT_TRUE(AllFinite(r));
  EXPECT_EQ(r.stats.reinitializations, 0);
  const double ape = ApeRmse(seq, r);
  RecordProperty("ape_rmse_m", std::to_string(ape));
  std::cout << "FG-IK flat 30 s: APE rmse " << ape << " m\n";
  // Proprioceptive drift on rigid ground over ~20 m: the paper's FG-IK has 0.36 m APE over
  // minutes; 30 s of simulated flat walking stays well under that.
  EXPECT_LT(ape, 0.25);
}

TEST(FgIk, SlipperySequenceTracksGroundTruth) {
  const Sequence seq = Simulate(sim::Scenario::kSlippery, 30.0, 12);
  const RunResult r = RunEstimator(seq, FgIk());
  EXPECT_TRUE(AllFinite(r));
  const double ape = ApeRmse(seq, r);
  std::cout << "FG-IK slippery 30 s: APE rmse " << ape << " m, slip rejections "
            << r.leg_stats.leg_samples_rejected << "/" << r.leg_stats.leg_samples_evaluated << "\n";
  EXPECT_LT(ape, 0.4);
}

TEST(FgIk, SameInputGivesSameOutput) {
  const Sequence seq = Simulate(sim::Scenario::kSlippery, 10.0, 5);
  const RunResult a = RunEstimator(seq, FgIk());
  const RunResult b = RunEstimator(seq, FgIk());
  ASSERT_EQ(a.final_I.size(), b.final_I.size());
  for (size_t i = 0; i < a.final_I.size(); ++i) {
    ASSERT_EQ(a.final_I[i].t_ns, b.final_I[i].t_ns);
    ASSERT_EQ(a.final_I[i].p_W_I, b.final_I[i].p_W_I) << "node " << i;
    ASSERT_EQ(a.final_I[i].q_W_I.coeffs(), b.final_I[i].q_W_I.coeffs()) << "node " << i;
  }
}

// A fixed-lag smoother that re-linearizes everything but its frozen prior gains information in
// the unobservable directions and drifts away from the batch solution (GTSAM's batch fixed-lag
// smoother ended 2.4 m off on a graph of this shape, batch 0.47 m).
// KNOWN WEAKNESS (docs/RESULTS.md): with the default 3 solver iterations vikd ends 2.1 m from the
// batch optimum on this sequence (10 iterations: 0.59 m); first-estimate Jacobians alone do not
// close the gap. The bounds below guard the measured state against regressions; the target of
// the consistency issue (final < 0.3 m) is not met yet.
TEST(FgIk, FixedLagStaysCloseToFullBatch) {
  const Sequence seq = Simulate(sim::Scenario::kFlat, 120.0, 42);
  const int batch_iters = 100;
  const EstimatorConfig fixed_lag = FgIk();
  const RunResult fl = RunEstimator(seq, fixed_lag);
  EstimatorConfig batch = FgIk();
  batch.smoother.batch_max_iterations = batch_iters;
  batch.smoother.batch = true;
  batch.initial_guess = fl.final_I;
  const RunResult full = RunEstimator(seq, batch);
  ASSERT_EQ(fl.final_I.size(), full.final_I.size());
  double sum_sq = 0.0;
  for (size_t i = 0; i < fl.final_I.size(); ++i) {
    ASSERT_EQ(fl.final_I[i].t_ns, full.final_I[i].t_ns);
    sum_sq += (fl.final_I[i].p_W_I - full.final_I[i].p_W_I).squaredNorm();
  }
  const double rms = std::sqrt(sum_sq / fl.final_I.size());
  const double final_diff = (fl.final_I.back().p_W_I - full.final_I.back().p_W_I).norm();
  const double ape_fl = ApeRmse(seq, fl), ape_batch = ApeRmse(seq, full);
  std::cout << "fixed-lag vs batch, 120 s: RMS position difference " << rms << " m, final "
            << final_diff << " m; APE fixed-lag " << ape_fl << " m, batch " << ape_batch << " m\n";
  // Bounds raised from 1.5 / 3.0 m when the simulator's gait became speed dependent (branch
  // learn-speed, docs/simulator.md "Speed dependence"): seed 42 is a different sequence now.
  // Measured before: RMS 0.96, final 2.14, APE fixed-lag 0.74 / batch 0.58 m; after: RMS 1.52,
  // final 3.21, APE fixed-lag 0.74 / batch 0.89 m. The fixed-lag accuracy is unchanged; the
  // gap grew because the 100-iteration batch optimum moved away from the truth, not the
  // fixed-lag estimate. The bounds keep ~30 % headroom over the new measurement.
  EXPECT_LT(rms, 2.0);
  EXPECT_LT(final_diff, 4.2);
  EXPECT_LT(ape_batch, 1.0);
}

}  // namespace
}  // namespace vikd
