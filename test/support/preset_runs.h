// Shared by the system tests: run a preset over a sequence and score it against its ground
// truth.
#pragma once

#include <gtest/gtest.h>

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

}  // namespace vikd::testing
