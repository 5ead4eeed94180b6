// Encoder jump detection and removal (legs/encoder_jumps.h): a step the velocity does not
// explain is found once, at its sample, with its size, with or without the velocity spike a
// differencing drive shows; smooth fast motion, gaps and samples without dq are not jumps.
#include "vikd/legs/encoder_jumps.h"

#include <gtest/gtest.h>

#include <cmath>

namespace vikd {
namespace {

constexpr double kDt = 0.0025;

// Two joints: joint 0 a fast sine (amplitude 1 rad, 3 Hz: |dq| up to 19 rad/s), joint 1 still.
std::vector<JointState> Smooth(int n) {
  std::vector<JointState> out;
  for (int k = 0; k < n; ++k) {
    const double t = k * kDt;
    JointState s;
    s.t_ns = FromSeconds(1.0 + t);
    s.q = Eigen::Vector2d(std::sin(2 * M_PI * 3 * t), 0.2);
    s.dq = Eigen::Vector2d(2 * M_PI * 3 * std::cos(2 * M_PI * 3 * t), 0.0);
    out.push_back(s);
  }
  return out;
}

void AddJump(std::vector<JointState>* joints, int joint, size_t from, double jump, bool spike) {
  for (size_t k = from; k < joints->size(); ++k) (*joints)[k].q[joint] += jump;
  if (spike) (*joints)[from].dq[joint] += jump / kDt;
}

TEST(EncoderJumps, SmoothFastMotionHasNone) {
  EXPECT_TRUE(FindEncoderJumps(Smooth(2000), EncoderJumpOptions{}).empty());
}

TEST(EncoderJumps, AJumpIsFoundOnceWithItsSizeWithOrWithoutAVelocitySpike) {
  for (const bool spike : {false, true}) {
    SCOPED_TRACE(spike);
    std::vector<JointState> j = Smooth(2000);
    AddJump(&j, 0, 700, -0.25, spike);
    AddJump(&j, 1, 1500, 0.4, spike);
    const std::vector<EncoderJump> found = FindEncoderJumps(j, EncoderJumpOptions{});
    ASSERT_EQ(found.size(), 2u);
    EXPECT_EQ(found[0].sample, 700u);
    EXPECT_EQ(found[0].joint, 0);
    EXPECT_NEAR(found[0].jump, -0.25, 5e-3);  // curvature: up to 1.5 max|q''| dt^2 = 3.3e-3
    EXPECT_EQ(found[0].t_ns, j[700].t_ns);
    EXPECT_EQ(found[1].sample, 1500u);
    EXPECT_EQ(found[1].joint, 1);
    EXPECT_NEAR(found[1].jump, 0.4, 1e-9);
  }
}

TEST(EncoderJumps, TheCorrectorRestoresTheLogAndTheVelocity) {
  const std::vector<JointState> clean = Smooth(1000);
  std::vector<JointState> j = clean;
  AddJump(&j, 0, 400, 0.3, /*spike=*/true);
  EncoderJumpCorrector c(j, FindEncoderJumps(j, EncoderJumpOptions{}));
  ASSERT_EQ(c.jumps().size(), 1u);
  double max_q = 0.0, max_dq = 0.0;
  for (size_t k = 0; k < j.size(); ++k) {
    const JointState& s = c.Corrected(k);
    max_q = std::max(max_q, (s.q - clean[k].q).cwiseAbs().maxCoeff());
    max_dq = std::max(max_dq, (s.dq - clean[k].dq).cwiseAbs().maxCoeff());
  }
  EXPECT_LT(max_q, 5e-3);  // the estimated jump differs from 0.3 by the curvature term
  EXPECT_LT(max_dq, 0.5);  // the spike (120 rad/s) replaced by a neighbour's velocity
  // Without jumps the corrector hands out the samples themselves.
  EncoderJumpCorrector none(clean, {});
  EXPECT_EQ(&none.Corrected(5), &clean[5]);
}

TEST(EncoderJumps, GapsMissingVelocitiesAndADisabledTestAreSkipped) {
  std::vector<JointState> j = Smooth(1000);
  AddJump(&j, 1, 300, 0.5, false);
  for (size_t k = 300; k < j.size(); ++k) j[k].t_ns += FromSeconds(0.2);  // a gap at the jump
  EXPECT_TRUE(FindEncoderJumps(j, EncoderJumpOptions{}).empty());
  std::vector<JointState> no_dq = Smooth(1000);
  AddJump(&no_dq, 1, 300, 0.5, false);
  for (JointState& s : no_dq) s.dq.resize(0);
  EXPECT_TRUE(FindEncoderJumps(no_dq, EncoderJumpOptions{}).empty());
  std::vector<JointState> off = Smooth(1000);
  AddJump(&off, 1, 300, 0.5, false);
  EncoderJumpOptions disabled;
  disabled.threshold_rad = 0.0;
  EXPECT_TRUE(FindEncoderJumps(off, disabled).empty());
}

TEST(EncoderJumps, OptionsAreChecked) {
  EncoderJumpOptions o;
  std::string why;
  EXPECT_TRUE(o.IsValid(&why));
  o.threshold_rad = -1;
  EXPECT_FALSE(o.IsValid(&why));
  o = EncoderJumpOptions{};
  o.max_dt_s = 0;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_NE(why.find("max_dt_s"), std::string::npos);
}

}  // namespace
}  // namespace vikd
