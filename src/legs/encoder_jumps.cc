#include "vikd/legs/encoder_jumps.h"

#include <glog/logging.h>

#include <algorithm>
#include <cmath>

namespace vikd {
namespace {

double Median3(double a, double b, double c) {
  return std::max(std::min(a, b), std::min(std::max(a, b), c));
}

}  // namespace

bool EncoderJumpOptions::IsValid(std::string* why) const {
  auto fail = [&](const std::string& what) {
    if (why) *why = what;
    return false;
  };
  if (!(threshold_rad >= 0.0) || !std::isfinite(threshold_rad)) {
    return fail("encoder jump threshold_rad must be finite and >= 0");
  }
  if (!(max_dt_s > 0.0) || !std::isfinite(max_dt_s)) {
    return fail("encoder jump max_dt_s must be finite and > 0");
  }
  return true;
}

std::vector<EncoderJump> FindEncoderJumps(const std::vector<JointState>& joints,
                                          const EncoderJumpOptions& options) {
  std::string why;
  CHECK(options.IsValid(&why)) << why;
  std::vector<EncoderJump> out;
  if (options.threshold_rad <= 0.0 || joints.size() < 3) return out;
  const Eigen::Index n = joints.front().q.size();
  for (size_t k = 1; k + 1 < joints.size(); ++k) {
    const JointState& prev = joints[k - 1];
    const JointState& cur = joints[k];
    const JointState& next = joints[k + 1];
    const double dt = DeltaSeconds(prev.t_ns, cur.t_ns);
    if (!(dt > 0.0) || dt > options.max_dt_s) continue;
    if (cur.q.size() != n || prev.q.size() != n || cur.dq.size() != n || prev.dq.size() != n ||
        next.dq.size() != n) {
      continue;
    }
    for (Eigen::Index j = 0; j < n; ++j) {
      // Earlier jumps shift both samples alike, so the raw step is the corrected one.
      const double e = (cur.q[j] - prev.q[j]) - dt * Median3(prev.dq[j], cur.dq[j], next.dq[j]);
      if (std::isfinite(e) && std::abs(e) > options.threshold_rad) {
        out.push_back({k, cur.t_ns, static_cast<int>(j), e});
      }
    }
  }
  return out;
}

EncoderJumpCorrector::EncoderJumpCorrector(const std::vector<JointState>& joints,
                                           std::vector<EncoderJump> jumps)
    : joints_(joints), jumps_(std::move(jumps)) {
  if (!joints_.empty()) offset_ = Eigen::VectorXd::Zero(joints_.front().q.size());
}

const JointState& EncoderJumpCorrector::Corrected(size_t k) {
  CHECK_LT(k, joints_.size());
  if (jumps_.empty()) return joints_[k];
  corrected_ = joints_[k];
  while (next_jump_ < jumps_.size() && jumps_[next_jump_].sample <= k) {
    const EncoderJump& jump = jumps_[next_jump_++];
    offset_[jump.joint] += jump.jump;
    // The velocity spike of the jump sample: the median of its neighbours, as in the test.
    if (jump.sample == k && k > 0 && k + 1 < joints_.size()) {
      const int j = jump.joint;
      corrected_.dq[j] = Median3(joints_[k - 1].dq[j], joints_[k].dq[j], joints_[k + 1].dq[j]);
    }
  }
  if (corrected_.q.size() == offset_.size()) corrected_.q -= offset_;
  return corrected_;
}

}  // namespace vikd
