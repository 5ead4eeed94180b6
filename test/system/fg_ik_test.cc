// End-to-end: FG-IK on short simulated sequences against ground truth, determinism, and the
// fixed-lag smoother against the full-batch solution of the same graph.
#include <gtest/gtest.h>

#include <cmath>
#include <iostream>

#include "preset_runs.h"
#include "test_paths.h"
#include "vikd/evaluation/evaluate.h"
#include "vikd/runner/presets.h"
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

EstimatorConfig FgIk() {
  EstimatorConfig c;
  std::string why;
  EXPECT_TRUE(MakePreset("FG-IK", &c, &why)) << why;
  return c;
}

double ApeRmse(const Sequence& seq, const RunResult& r) {
  ev::EvaluationOptions eo;
  return ev::Evaluate(ev::TrajectoryFromGroundTruth(seq.groundtruth, "groundtruth"),
                      ev::TrajectoryFromPoses(r.final_G, "estimate"), eo)
      .ape.rmse;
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
  EXPECT_EQ(r.statistics.Get("reinitializations"), 0);
  const double ape = ApeRmse(seq, r);
  RecordProperty("ape_rmse_m", std::to_string(ape));
  std::cout << "FG-IK flat 30 s: APE rmse " << ape << " m\n";
  // Proprioceptive drift on rigid ground over ~20 m: the paper's FG-IK has 0.36 m APE over
  // minutes; 30 s of simulated flat walking stays well under that. Measured 0.070 m.
  EXPECT_LT(ape, 0.15);
}

TEST(FgIk, SlipperySequenceTracksGroundTruth) {
  const Sequence seq = Simulate(sim::Scenario::kSlippery, 30.0, 12);
  const RunResult r = RunEstimator(seq, FgIk());
  EXPECT_TRUE(AllFinite(r));
  const double ape = ApeRmse(seq, r);
  std::cout << "FG-IK slippery 30 s: APE rmse " << ape << " m, slip rejections "
            << r.leg_stats.leg_samples_rejected << "/" << r.leg_stats.leg_samples_evaluated << "\n";
  // Measured 0.028 m; slips are rejected or down-weighted, so slippery ground must not be
  // much worse than flat.
  EXPECT_LT(ape, 0.15);
}

// Rolling feet (3 cm) make the legs read the horizontal speed about 5 % short. With the
// leg-odometry scale state, FG-IK recovers the scale from the IMU's speed changes on a fresh
// 120 s flat sequence (seed 7897): the estimate settles near 1/0.95 − 1 (0.031 here) and the APE
// drops by 40 %. Off by default; this is its end-to-end check (and that it finds
// no scale where there is none: point feet).
TEST(FgIk, RollingFeetTheLegScaleStateRecoversTheSpeedTheLegsMiss) {
  auto simulate = [](double foot_radius_m) {
    sim::SimulatorOptions o;
    o.urdf = testing::SourcePath("data/robots/anymal_c_class.urdf");
    o.scenario.scenario = sim::Scenario::kFlat;
    o.scenario.duration_s = 120.0;
    o.scenario.seed = 7897;
    o.scenario.gait.signature_variation = 0.0;
    o.sensors.joints.foot_radius_m = foot_radius_m;
    return sim::Simulate(o).sequence;
  };
  auto last_scale = [](const RunResult& r) { return r.final_I.back().s_v; };
  const Sequence rolling = simulate(0.03);
  EstimatorConfig scaled = FgIk();
  scaled.smoother.estimate_leg_scale = true;
  const RunResult plain = RunEstimator(rolling, FgIk());
  const RunResult with_scale = RunEstimator(rolling, scaled);
  const double ape_plain = ApeRmse(rolling, plain), ape_scaled = ApeRmse(rolling, with_scale);
  std::cout << "[ flat 120 s seed 7897, 3 cm rolling feet ] FG-IK APE " << ape_plain
            << " m; with the leg scale " << ape_scaled << " m, final s_v " << last_scale(with_scale)
            << "\n";
  EXPECT_EQ(last_scale(plain), 0.0);
  EXPECT_NEAR(last_scale(with_scale), 0.05, 0.03);
  EXPECT_LT(ape_scaled, 0.75 * ape_plain);
  const Sequence point = simulate(0.0);
  const RunResult point_scaled = RunEstimator(point, scaled);
  EXPECT_NEAR(last_scale(point_scaled), 0.0, 0.01);
  EXPECT_LT(ApeRmse(point, point_scaled), 1.2 * ApeRmse(point, RunEstimator(point, FgIk())));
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

// The smoother's own Gauss-Newton solver takes the step of its Ceres setting (one LM iteration
// at radius 1e16). The one difference: Ceres discards a step whose relative cost decrease is
// below function_tolerance (it stops as converged before accepting), the Gauss-Newton solver
// applies it. With that early exit off, whole runs agree to micrometres; with it on, to a
// fraction of a millimetre, far below the estimation error.
TEST(FgIk, GaussNewtonBackendMatchesCeres) {
  const Sequence seq = Simulate(sim::Scenario::kSlippery, 20.0, 13);
  EstimatorConfig gn = FgIk();
  ASSERT_EQ(gn.smoother.solver.backend, SolverBackend::kGaussNewton);
  // The full re-solve: the incremental solve's frozen Jacobians are an approximation of their
  // own (IncrementalSolve.* tests it against this path).
  gn.smoother.solver.incremental = false;
  const RunResult a = RunEstimator(seq, gn);
  EXPECT_EQ(a.statistics.Get("timing/gauss_newton_fallbacks"), 0);
  EXPECT_EQ(a.statistics.Get("reinitializations"), 0);
  EXPECT_GT(a.statistics.Get("timing/gn_iterations"), 300);
  // Steady state reuses the analysis: one per window size while the window fills, then only
  // when the pattern outgrows the cached one.
  EXPECT_LT(a.statistics.Get("timing/gn_analyses"), 0.4 * a.statistics.Get("updates"));
  for (double function_tolerance : {0.0, 1e-6}) {
    EstimatorConfig ceres = FgIk();
    ceres.smoother.solver.backend = SolverBackend::kCeres;
    ceres.smoother.solver.function_tolerance = function_tolerance;
    const RunResult b = RunEstimator(seq, ceres);
    ASSERT_EQ(a.final_I.size(), b.final_I.size());
    ASSERT_GT(a.final_I.size(), 300u);
    double max_dp = 0.0, max_dq = 0.0;
    for (size_t i = 0; i < a.final_I.size(); ++i) {
      ASSERT_EQ(a.final_I[i].t_ns, b.final_I[i].t_ns);
      max_dp = std::max(max_dp, (a.final_I[i].p_W_I - b.final_I[i].p_W_I).norm());
      max_dq = std::max(max_dq, a.final_I[i].q_W_I.angularDistance(b.final_I[i].q_W_I));
    }
    std::cout << "GN vs Ceres (function_tolerance " << function_tolerance
              << "): max position difference " << max_dp << " m, rotation " << max_dq
              << " rad; analyses " << a.statistics.Get("timing/gn_analyses") << " / "
              << a.statistics.Get("updates") << " updates\n";
    const double bound = function_tolerance == 0.0 ? 1e-5 : 1e-3;
    EXPECT_LT(max_dp, bound);
    EXPECT_LT(max_dq, bound);
  }
}

// A fixed-lag smoother that re-linearizes everything but its frozen prior gains information in
// the unobservable directions and drifts away from the batch solution (GTSAM's batch fixed-lag
// smoother ended 2.4 m off on a graph of this shape, batch 0.47 m).
// vikd's remedy is twofold: first-estimate Jacobians on the blocks the prior touches, and a
// converged window at every update (one undamped Gauss-Newton step; a damped LM step crawls
// along the weakly observable directions and leaves the window unconverged, which was the
// dominant cause of a 2.1 m gap in an earlier version, docs/RESULTS.md).
// Measured (21 December 2026): RMS difference 0.002 m, final 0.0002 m, APE 0.0087 m fixed-lag
// against 0.0081 m batch (GTSAM iSAM2 fixed-lag, earlier: 0.56 m from truth). The bounds are
// about 10× these, so a regression to the earlier 0.15 m gap fails.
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
  // The reference must be a converged batch solution, not the fixed-lag start left in place by
  // a failed or truncated solve (which would pass the comparisons below trivially).
  EXPECT_EQ(full.statistics.Get("batch/converged"), 1) << "batch reference did not converge";
  EXPECT_GT(full.statistics.Get("batch/iterations"), 1);
  EXPECT_LT(full.statistics.Get("batch/final_cost"), full.statistics.Get("batch/initial_cost"));
  const testing::TrajectoryDifference diff = testing::CompareNodeTrajectories(fl, full);
  const double rms = diff.rms, final_diff = diff.final;
  const double ape_fl = ApeRmse(seq, fl), ape_batch = ApeRmse(seq, full);
  std::cout << "fixed-lag vs batch, 120 s: RMS position difference " << rms << " m, final "
            << final_diff << " m; APE fixed-lag " << ape_fl << " m, batch " << ape_batch << " m\n";
  EXPECT_LT(rms, 0.02);
  EXPECT_LT(final_diff, 0.01);
  EXPECT_LT(ape_batch, 0.05);
  EXPECT_LT(ape_fl, ape_batch + 0.01);
}

}  // namespace
}  // namespace vikd
