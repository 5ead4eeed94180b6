#include "vikd/legs/joint_velocity_check.h"

#include <glog/logging.h>

#include <algorithm>
#include <cmath>
#include <utility>

namespace vikd {

bool JointVelocityCheckOptions::IsValid(std::string* why) const {
  auto fail = [&](const std::string& what) {
    if (why) *why = what;
    return false;
  };
  if (!(window_s > 0.0) || !std::isfinite(window_s)) {
    return fail("joint velocity check window_s must be finite and > 0");
  }
  if (!(max_gain_error > 0.0) || !std::isfinite(max_gain_error)) {
    return fail("joint velocity check max_gain_error must be finite and > 0");
  }
  if (!(min_rms_step_rad >= 0.0) || !std::isfinite(min_rms_step_rad)) {
    return fail("joint velocity check min_rms_step_rad must be finite and >= 0");
  }
  if (min_windows < 1) return fail("joint velocity check min_windows must be >= 1");
  if (!(max_dt_s > 0.0) || !std::isfinite(max_dt_s)) {
    return fail("joint velocity check max_dt_s must be finite and > 0");
  }
  return true;
}

JointVelocityCheck::JointVelocityCheck(std::vector<int> columns,
                                       const JointVelocityCheckOptions& options)
    : columns_(std::move(columns)), options_(options) {
  std::string why;
  CHECK(options_.IsValid(&why)) << why;
  for (int c : columns_) CHECK_GE(c, 0);
  sums_.resize(columns_.size());
  integral_.assign(columns_.size(), 0.0);
}

bool JointVelocityCheck::Usable(const JointState& sample) const {
  for (int c : columns_) {
    if (c >= sample.q.size() || c >= sample.dq.size()) return false;
    if (!std::isfinite(sample.q[c]) || !std::isfinite(sample.dq[c])) return false;
  }
  return true;
}

void JointVelocityCheck::StartWindow(const JointState& sample) {
  std::fill(integral_.begin(), integral_.end(), 0.0);
  start_ = sample;
  previous_ = sample;
  open_ = true;
}

void JointVelocityCheck::Add(const JointState& sample) {
  if (!Usable(sample)) {
    open_ = false;
    return;
  }
  if (!open_) {
    StartWindow(sample);
    return;
  }
  const double dt = DeltaSeconds(previous_.t_ns, sample.t_ns);
  if (!(dt > 0.0) || dt > options_.max_dt_s) {
    StartWindow(sample);
    return;
  }
  for (size_t i = 0; i < columns_.size(); ++i) {
    const int c = columns_[i];
    integral_[i] += 0.5 * (previous_.dq[c] + sample.dq[c]) * dt;
  }
  previous_ = sample;
  if (DeltaSeconds(start_.t_ns, sample.t_ns) < options_.window_s) return;
  // Close the window; the next one starts at this sample.
  for (size_t i = 0; i < columns_.size(); ++i) {
    const int c = columns_[i];
    const double a = integral_[i];
    const double b = sample.q[c] - start_.q[c];
    Sums& s = sums_[i];
    s.ab += a * b;
    s.bb += b * b;
    s.aa += a * a;
    ++s.windows;
  }
  StartWindow(sample);
}

JointVelocityCheckResult JointVelocityCheck::Result() const {
  JointVelocityCheckResult out;
  double worst_error = -1.0;
  for (size_t i = 0; i < columns_.size(); ++i) {
    const Sums& s = sums_[i];
    JointVelocityAgreement j;
    j.column = columns_[i];
    j.windows = s.windows;
    if (s.windows > 0) j.rms_step = std::sqrt(s.bb / static_cast<double>(s.windows));
    if (s.bb > 0.0) {
      j.gain = s.ab / s.bb;
      j.relative_residual = std::sqrt(std::max(0.0, s.aa / s.bb - j.gain * j.gain));
    }
    j.judged =
        s.windows >= options_.min_windows && s.bb > 0.0 && j.rms_step >= options_.min_rms_step_rad;
    if (j.judged) {
      ++out.judged;
      const double error = std::abs(j.gain - 1.0);
      j.agrees = error <= options_.max_gain_error;
      if (!j.agrees) ++out.disagreeing;
      if (error > worst_error) {
        worst_error = error;
        out.worst = static_cast<int>(i);
      }
    }
    out.joints.push_back(j);
  }
  return out;
}

}  // namespace vikd
