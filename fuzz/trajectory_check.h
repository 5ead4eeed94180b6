// What the trajectory fuzz targets check on a file the reader accepted.
#pragma once

#include <cmath>
#include <string>

#include "fuzz_target.h"
#include "vikd/evaluation/evaluate.h"
#include "vikd/evaluation/trajectory.h"

namespace vikd::fuzz {

inline void CheckTrajectoryFile(const std::string& path, evaluation::TrajectoryFormat format) {
  namespace ev = evaluation;
  const ev::Trajectory t = ev::ReadTrajectory(path, format);
  Expect(!t.empty(), "ReadTrajectory returned no poses");
  for (size_t i = 0; i < t.size(); ++i) {
    const ev::StampedPose& p = t.poses[i];
    Expect(p.p.allFinite() && p.q.coeffs().allFinite(), "non-finite pose");
    Expect(std::abs(p.q.norm() - 1.0) <= 1e-9, "quaternion not normalised");
    Expect(i == 0 || p.t_ns > t.poses[i - 1].t_ns, "timestamps not strictly increasing");
  }
  ev::ValidateTrajectory(t);  // a reader's output must pass the in-memory check
  // What vikd_evaluate does next: association, alignment, APE and RPE (here against itself).
  ev::EvaluationOptions options;
  options.rpe_delta_m = 1.0;
  const ev::EvaluationResult r = ev::Evaluate(t, t, options);
  Expect(std::isfinite(r.ape.rmse) && std::isfinite(r.reference_path_length_m),
         "Evaluate returned a non-finite APE or path length");
  Expect(r.rpe.n == 0 || std::isfinite(r.rpe.rmse), "Evaluate returned a non-finite RPE");
  Expect(r.alignment.R.allFinite() && r.alignment.t.allFinite() && std::isfinite(r.alignment.s),
         "Evaluate returned a non-finite alignment");
}

}  // namespace vikd::fuzz
