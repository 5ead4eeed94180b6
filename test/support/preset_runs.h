// Shared by the system tests: run a preset over a sequence and score it against its ground
// truth.
#pragma once

#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "vikd/evaluation/evaluate.h"
#include "vikd/runner/presets.h"

namespace vikd::testing {

/// RunEstimator with the preset's defaults; a failing MakePreset fails the test.
inline RunResult RunPreset(const Sequence& seq, const std::string& preset) {
  EstimatorConfig c;
  std::string why;
  EXPECT_TRUE(MakePreset(preset, &c, &why)) << why;
  return RunEstimator(seq, c);
}

/// APE RMSE of the run's final trajectory against the sequence's ground truth [m].
inline double Ape(const Sequence& seq, const RunResult& r) {
  namespace ev = evaluation;
  return ev::Evaluate(ev::TrajectoryFromGroundTruth(seq.groundtruth, "groundtruth"),
                      ev::TrajectoryFromPoses(r.final_G, "estimate"), ev::EvaluationOptions())
      .ape.rmse;
}

/// Position differences of two runs' node trajectories (same node times, asserted): RMS over
/// the nodes and at the last node [m]. For fixed-lag against batch comparisons.
struct TrajectoryDifference {
  double rms = 0.0;
  double final = 0.0;
};
inline TrajectoryDifference CompareNodeTrajectories(const RunResult& a, const RunResult& b) {
  TrajectoryDifference d;
  EXPECT_EQ(a.final_I.size(), b.final_I.size());
  if (a.final_I.empty() || a.final_I.size() != b.final_I.size()) return {NAN, NAN};
  double sum_sq = 0.0;
  for (size_t i = 0; i < a.final_I.size(); ++i) {
    EXPECT_EQ(a.final_I[i].t_ns, b.final_I[i].t_ns);
    sum_sq += (a.final_I[i].p_W_I - b.final_I[i].p_W_I).squaredNorm();
  }
  d.rms = std::sqrt(sum_sq / static_cast<double>(a.final_I.size()));
  d.final = (a.final_I.back().p_W_I - b.final_I.back().p_W_I).norm();
  return d;
}

}  // namespace vikd::testing
