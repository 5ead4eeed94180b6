// Joint velocity check (legs/joint_velocity_check.h): an exact derivative with noise agrees, a
// scaled dq is found with its gain, still joints are not judged, and windows are abandoned at
// gaps and at samples without dq.
#include "vikd/legs/joint_velocity_check.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace vikd {
namespace {

constexpr double kDt = 0.01;  // 100 Hz, as the iCub logs

// Three joints: 0 and 1 walk-like sines (0.8 Hz, 0.3 rad), 2 still. dq of joint 1 is scaled by
// `gain`; white noise of `q_noise` [rad] and `dq_noise` [rad/s] on every sample.
std::vector<JointState> Log(double seconds, double gain, double q_noise, double dq_noise) {
  std::mt19937 rng(3);
  std::normal_distribution<double> n01;
  std::vector<JointState> out;
  for (int k = 0; k * kDt < seconds; ++k) {
    const double t = k * kDt;
    const double w = 2 * M_PI * 0.8;
    JointState s;
    s.t_ns = FromSeconds(2.0 + t);
    s.q = Eigen::Vector3d(0.3 * std::sin(w * t), 0.3 * std::cos(w * t), -0.5);
    s.dq = Eigen::Vector3d(0.3 * w * std::cos(w * t), -0.3 * w * std::sin(w * t) * gain, 0.0);
    for (int j = 0; j < 3; ++j) {
      s.q[j] += q_noise * n01(rng);
      s.dq[j] += dq_noise * n01(rng);
    }
    out.push_back(s);
  }
  return out;
}

JointVelocityCheckResult Check(const std::vector<JointState>& log,
                               const JointVelocityCheckOptions& options = {}) {
  JointVelocityCheck check({0, 1, 2}, options);
  for (const JointState& s : log) check.Add(s);
  return check.Result();
}

TEST(JointVelocityCheck, AnExactDerivativeWithNoiseAgrees) {
  // Encoder-like noise (1e-3 rad, 0.05 rad/s) is far inside the 3 % tolerance.
  const JointVelocityCheckResult r = Check(Log(30.0, 1.0, 1e-3, 0.05));
  ASSERT_EQ(r.joints.size(), 3u);
  EXPECT_EQ(r.judged, 2);
  EXPECT_TRUE(r.agrees());
  for (int j = 0; j < 2; ++j) {
    EXPECT_NEAR(r.joints[j].gain, 1.0, 0.01) << j;
    EXPECT_LT(r.joints[j].relative_residual, 0.05) << j;
    EXPECT_EQ(r.joints[j].windows, 149) << j;  // 30 s in 0.2 s windows, less the open one
  }
}

TEST(JointVelocityCheck, AScaledVelocityIsFoundWithItsGain) {
  const JointVelocityCheckResult r = Check(Log(30.0, 0.93, 1e-3, 0.05));
  EXPECT_FALSE(r.agrees());
  EXPECT_EQ(r.disagreeing, 1);
  ASSERT_EQ(r.worst, 1);
  EXPECT_NEAR(r.joints[1].gain, 0.93, 0.01);
  EXPECT_FALSE(r.joints[1].agrees);
  EXPECT_TRUE(r.joints[0].agrees);
  // 2 % is inside the tolerance, 5 % is not.
  EXPECT_TRUE(Check(Log(30.0, 0.98, 1e-3, 0.05)).agrees());
  EXPECT_FALSE(Check(Log(30.0, 1.05, 1e-3, 0.05)).agrees());
}

TEST(JointVelocityCheck, StillJointsAndShortLogsAreNotJudged) {
  const JointVelocityCheckResult r = Check(Log(30.0, 1.0, 1e-3, 0.05));
  EXPECT_FALSE(r.joints[2].judged);  // moves only by its noise
  EXPECT_TRUE(r.joints[2].agrees);
  // 3 s give 14 windows, fewer than min_windows (25).
  const JointVelocityCheckResult short_log = Check(Log(3.0, 0.5, 0.0, 0.0));
  EXPECT_EQ(short_log.judged, 0);
  EXPECT_EQ(short_log.worst, -1);
  EXPECT_TRUE(short_log.agrees());
}

TEST(JointVelocityCheck, GapsAndSamplesWithoutVelocityAbandonTheWindow) {
  std::vector<JointState> log = Log(30.0, 1.0, 0.0, 0.0);
  const int64_t full = Check(log).joints[0].windows;
  // A 0.5 s gap: the window across it is abandoned, so the gain stays exact. Integrating dq
  // across the gap instead (max_dt_s above it) misses the motion inside it.
  std::vector<JointState> gap;
  for (size_t k = 0; k < log.size(); ++k) {
    if (k % 400 < 350) gap.push_back(log[k]);  // 0.5 s lost every 4 s
  }
  const JointVelocityCheckResult g = Check(gap);
  EXPECT_LT(g.joints[0].windows, full);
  EXPECT_NEAR(g.joints[0].gain, 1.0, 1e-3);
  JointVelocityCheckOptions across;
  across.max_dt_s = 1.0;
  EXPECT_GT(std::abs(Check(gap, across).joints[0].gain - 1.0), 0.03);
  // A sample without dq does the same; a log without dq judges nothing.
  log[1000].dq.resize(0);
  EXPECT_EQ(Check(log).joints[0].windows, full - 1);
  for (JointState& s : log) s.dq.resize(0);
  EXPECT_EQ(Check(log).judged, 0);
}

TEST(JointVelocityCheck, InvalidOptionsAreRejected) {
  std::string why;
  EXPECT_TRUE(JointVelocityCheckOptions{}.IsValid(&why)) << why;
  JointVelocityCheckOptions o;
  o.window_s = 0.0;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_NE(why.find("window_s"), std::string::npos);
  o = {};
  o.max_gain_error = std::nan("");
  EXPECT_FALSE(o.IsValid(&why));
  o = {};
  o.min_windows = 0;
  EXPECT_FALSE(o.IsValid(&why));
  o = {};
  o.max_dt_s = -1.0;
  EXPECT_FALSE(o.IsValid(&why));
}

}  // namespace
}  // namespace vikd
