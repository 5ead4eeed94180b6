// Joint velocity check: does the recorded dq agree with the time derivative of q?
//
// Leg odometry from dq (LegOdometryOptions::VelocitySource::kJointVelocity) trusts the drive's
// velocity. A drive that filters, rescales or delays dq biases every leg velocity, which no
// residual of the estimator reveals: the leg noise model absorbs it and the trajectory is
// silently worse (the real iCub walk, docs/legs.md "Joint velocity check"). Position and
// velocity of one encoder must agree, so the check compares them per joint j over consecutive
// windows w of `window_s`:
//   a_w = ∫ dq dt (trapezoid over the samples),  b_w = q(end) − q(start)
//   gain_j = Σ_w a_w b_w / Σ_w b_w²    (least squares a ≈ gain · b)
//   relative residual_j = sqrt(Σ_w (a_w − gain_j b_w)² / Σ_w b_w²)
// An exact derivative with white noise gives gain 1 within a fraction of a percent; dq that
// under-reports by 5 % gives 0.95. Joints that barely move (rms b_w below min_rms_step_rad) or
// with too few windows are not judged. A window is abandoned at a sample interval above
// max_dt_s or a sample without dq.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "vikd/core/types.h"

namespace vikd {

struct JointVelocityCheckOptions {
  double window_s = 0.2;           // integration window [s]
  double max_gain_error = 0.03;    // |gain − 1| above this is a disagreement
  double min_rms_step_rad = 0.01;  // joints moving less per window are not judged [rad or m]
  int min_windows = 25;            // joints with fewer complete windows are not judged
  double max_dt_s = 0.05;          // a longer sample interval abandons the window [s]
  bool IsValid(std::string* why) const;
};

struct JointVelocityAgreement {
  int column = -1;  // column of JointState::q / dq
  int64_t windows = 0;
  double gain = 1.0;               // Σab / Σb² (1 when not judged and no motion)
  double relative_residual = 0.0;  // sqrt(Σ(a − gain·b)² / Σb²)
  double rms_step = 0.0;           // sqrt(Σb² / windows) [rad or m]
  bool judged = false;             // enough windows and motion
  bool agrees = true;              // |gain − 1| <= max_gain_error, or not judged
};

struct JointVelocityCheckResult {
  std::vector<JointVelocityAgreement> joints;  // one per checked column, in the given order
  int judged = 0;                              // joints with enough windows and motion
  int disagreeing = 0;                         // judged joints outside the gain tolerance
  /// Index into `joints` of the judged joint with the largest |gain − 1| (−1 if none judged).
  int worst = -1;
  bool agrees() const { return disagreeing == 0; }
};

/// Streaming form: feed the joint samples in time order (the ones leg odometry uses, e.g. after
/// encoder-jump removal), then read Result().
class JointVelocityCheck {
 public:
  /// `columns`: the joints to check (e.g. every leg chain joint). CHECK-fails on invalid options.
  JointVelocityCheck(std::vector<int> columns, const JointVelocityCheckOptions& options);
  void Add(const JointState& sample);
  JointVelocityCheckResult Result() const;

 private:
  struct Sums {
    double ab = 0.0, bb = 0.0, aa = 0.0;
    int64_t windows = 0;
  };
  void StartWindow(const JointState& sample);
  bool Usable(const JointState& sample) const;

  std::vector<int> columns_;
  JointVelocityCheckOptions options_;
  std::vector<Sums> sums_;
  std::vector<double> integral_;  // ∫dq of the open window, per checked joint
  bool open_ = false;
  JointState start_, previous_;
};

}  // namespace vikd
