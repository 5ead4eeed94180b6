// Encoder jumps: a joint position that steps by more than its own velocity explains (a lost
// count, a slipped magnet, a re-homed absolute encoder) shifts that leg's kinematics for the
// rest of the log, which the slip tests only partly catch (docs/robustness.md row 44).
//
// Test per joint j and sample k (dt = t_k − t_{k−1}):
//   e_k = (q_k − q_{k−1}) − dt · median(dq_{k−1}, dq_k, dq_{k+1})
// The median of three ignores the one-sample velocity spike that a drive computing dq by
// differencing its encoder shows at the jump. |e_k| > threshold_rad is a jump of e_k: it is
// removed from q_k and every later sample of the joint (the position continues from where the
// velocity says it was), and dq_k is replaced by the median. For a smooth trajectory |e_k| is
// at most about |d²q/dt²|·dt² (simulated trot at 400 Hz: 0.007 rad; the real iCub at 100 Hz,
// irregular stamps: 0.036 rad), far below the default 0.1 rad.
// Not testable (skipped): the first and last sample, samples without dq, gaps > max_dt_s.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "vikd/core/types.h"

namespace vikd {

struct EncoderJumpOptions {
  /// |e_k| above this is a jump [rad or m]; 0 disables the test.
  double threshold_rad = 0.1;
  /// Longer sample intervals are not tested (the velocity no longer predicts the step) [s].
  double max_dt_s = 0.05;
  bool IsValid(std::string* why) const;
};

struct EncoderJump {
  size_t sample = 0;  // index into the joint samples
  Timestamp t_ns = 0;
  int joint = -1;     // column of JointState::q
  double jump = 0.0;  // e_k [rad or m], removed from q from this sample on
};

/// The jumps of a joint log, in sample order (several joints at one sample are listed in
/// column order).
std::vector<EncoderJump> FindEncoderJumps(const std::vector<JointState>& joints,
                                          const EncoderJumpOptions& options);

/// Applies jumps found by FindEncoderJumps while a log is read sample by sample.
class EncoderJumpCorrector {
 public:
  EncoderJumpCorrector(const std::vector<JointState>& joints, std::vector<EncoderJump> jumps);
  /// Sample k (visited in order, k = 0, 1, ...) with every jump up to k removed. The reference
  /// stays valid until the next call.
  const JointState& Corrected(size_t k);
  const std::vector<EncoderJump>& jumps() const { return jumps_; }

 private:
  const std::vector<JointState>& joints_;
  std::vector<EncoderJump> jumps_;
  size_t next_jump_ = 0;
  Eigen::VectorXd offset_;  // Σ of the jumps so far, per joint
  JointState corrected_;
};

}  // namespace vikd
