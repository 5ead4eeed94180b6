#include "vikd/learning/displacement_measurement.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "vikd/core/so3.h"

namespace vikd {
namespace {

Eigen::Quaterniond RandomQuat(std::mt19937& rng, double max_pitch) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const double yaw = M_PI * u(rng), pitch = max_pitch * u(rng), roll = M_PI * u(rng);
  return Eigen::Quaterniond(so3::Rz(yaw) * so3::Exp(Eigen::Vector3d(0, pitch, 0)) *
                            so3::Exp(Eigen::Vector3d(roll, 0, 0)));
}

TEST(HeadingOfQuaternion, MatchesYawOfTheRotationMatrixAndIsScaleInvariant) {
  std::mt19937 rng(3);
  for (int i = 0; i < 50; ++i) {
    const Eigen::Quaterniond q = RandomQuat(rng, 1.4);
    double yaw, yaw2;
    ASSERT_TRUE(HeadingOfQuaternion(q.coeffs().data(), &yaw));
    EXPECT_NEAR(yaw, so3::Yaw(q.toRotationMatrix()), 1e-12);
    const Eigen::Vector4d scaled = 3.7 * q.coeffs();
    ASSERT_TRUE(HeadingOfQuaternion(scaled.data(), &yaw2));
    EXPECT_NEAR(yaw, yaw2, 1e-12);
    const Eigen::Vector4d negated = -q.coeffs();
    ASSERT_TRUE(HeadingOfQuaternion(negated.data(), &yaw2));
    EXPECT_NEAR(yaw, yaw2, 1e-12);
  }
}

// dψ/dq against central differences in the 4 stored coordinates (not only on the sphere).
TEST(HeadingOfQuaternion, DerivativeMatchesCentralDifferences) {
  std::mt19937 rng(4);
  for (int i = 0; i < 30; ++i) {
    Eigen::Vector4d q = RandomQuat(rng, 1.3).coeffs() * (0.5 + i / 30.0);
    double yaw, grad[4];
    ASSERT_TRUE(HeadingOfQuaternion(q.data(), &yaw, grad));
    for (int k = 0; k < 4; ++k) {
      const double h = 1e-6;
      Eigen::Vector4d qp = q, qm = q;
      qp[k] += h;
      qm[k] -= h;
      double yp, ym;
      ASSERT_TRUE(HeadingOfQuaternion(qp.data(), &yp));
      ASSERT_TRUE(HeadingOfQuaternion(qm.data(), &ym));
      double diff = yp - ym;
      diff = std::atan2(std::sin(diff), std::cos(diff));
      EXPECT_NEAR(grad[k], diff / (2 * h), 1e-6 * (1.0 + std::abs(grad[k]))) << k;
    }
  }
}

TEST(HeadingOfQuaternion, PitchGuard) {
  double yaw;
  // Pitch exactly 90°: R00 = R10 = 0.
  const Eigen::Quaterniond up(so3::Exp(Eigen::Vector3d(0, M_PI / 2, 0)));
  EXPECT_FALSE(HeadingOfQuaternion(up.coeffs().data(), &yaw));
  EXPECT_FALSE(HeadingWellDefined(up.coeffs().data()));
  // cos(pitch) = 1e-3 is fine by default, not with a stricter guard.
  const Eigen::Quaterniond steep(so3::Exp(Eigen::Vector3d(0, std::acos(1e-3), 0)));
  EXPECT_TRUE(HeadingWellDefined(steep.coeffs().data()));
  EXPECT_FALSE(HeadingWellDefined(steep.coeffs().data(), 0.01));
  const double zero[4] = {0, 0, 0, 0};
  EXPECT_FALSE(HeadingWellDefined(zero));
  const double bad[4] = {0, 0, NAN, 1};
  EXPECT_FALSE(HeadingWellDefined(bad));
}

TEST(DisplacementMeasurement, CovarianceIsExpTwoU) {
  DisplacementMeasurement m;
  m.log_sigma = Eigen::Vector3d(std::log(0.1), std::log(0.2), std::log(0.05));
  EXPECT_NEAR(m.Covariance()(0, 0), 0.01, 1e-15);
  EXPECT_NEAR(m.Covariance()(1, 1), 0.04, 1e-15);
  EXPECT_NEAR(m.Covariance()(2, 2), 0.0025, 1e-15);
  EXPECT_EQ(m.Covariance()(0, 1), 0.0);
  EXPECT_NEAR(m.Sigma()[1], 0.2, 1e-15);
}

}  // namespace
}  // namespace vikd

namespace vikd {
namespace {

DisplacementMeasurement TwoModes(double w_forward) {
  DisplacementMeasurement m;
  m.modes.resize(2);
  m.modes[0].d = Eigen::Vector3d(0.30, 0.0, 0.0);   // walking forwards
  m.modes[1].d = Eigen::Vector3d(-0.28, 0.0, 0.0);  // the same gait, backwards
  for (auto& mode : m.modes) mode.log_sigma.setConstant(std::log(0.05));
  m.modes[0].log_weight = std::log(w_forward);
  m.modes[1].log_weight = std::log(1.0 - w_forward);
  UseDisplacementMode(&m, w_forward >= 0.5 ? 0 : 1);
  return m;
}

// The prediction decides between well separated hypotheses whatever their weights; where it
// cannot (it sits halfway, or it is far less certain than the modes) the weights decide.
TEST(SelectDisplacementMode, ThePredictionPicksTheHypothesisAndTheWeightsBreakTies) {
  const DisplacementMeasurement m = TwoModes(0.8);
  EXPECT_EQ(m.mode, 0);
  EXPECT_EQ(SelectDisplacementMode(m, Eigen::Vector3d(-0.25, 0.01, 0.0), 0.05), 1);
  EXPECT_EQ(SelectDisplacementMode(m, Eigen::Vector3d(0.27, 0.0, 0.0), 0.05), 0);
  EXPECT_EQ(SelectDisplacementMode(m, Eigen::Vector3d(0.01, 0.0, 0.0), 0.05), 0);
  EXPECT_EQ(SelectDisplacementMode(TwoModes(0.2), Eigen::Vector3d(0.01, 0.0, 0.0), 0.05), 1);
  EXPECT_EQ(SelectDisplacementMode(m, Eigen::Vector3d(-0.25, 0.0, 0.0), 100.0), 0);
  // Known value of the rule: equal weights, the score difference is the Mahalanobis one.
  DisplacementMeasurement eq = TwoModes(0.5);
  eq.modes[1].log_sigma.setConstant(std::log(0.5));  // a vague second mode
  // At x = 0.30 + 0.2: mode 0 scores −½(3 log s0² + 0.04/s0²), mode 1 −½(3 log s1² + 0.6084/s1²).
  const double s0 = 0.05 * 0.05 + 0.01, s1 = 0.25 + 0.01;
  const double score0 = -0.5 * (3 * std::log(s0) + 0.04 / s0);
  const double score1 = -0.5 * (3 * std::log(s1) + 0.6084 / s1);
  EXPECT_EQ(SelectDisplacementMode(eq, Eigen::Vector3d(0.5, 0.0, 0.0), 0.1),
            score0 > score1 ? 0 : 1);
  EXPECT_EQ(score0 > score1 ? 0 : 1, 0);  // the rule prefers the tight mode here
}

TEST(SelectDisplacementMode, OneModeAndNonFiniteInputFallBackToModeZero) {
  DisplacementMeasurement single;
  EXPECT_EQ(SelectDisplacementMode(single, Eigen::Vector3d(1.0, 2.0, 3.0), 0.05), 0);
  const DisplacementMeasurement m = TwoModes(0.3);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(SelectDisplacementMode(m, Eigen::Vector3d(nan, 0.0, 0.0), 0.05), 0);
}

TEST(UseDisplacementMode, CopiesTheModeIntoTheMeasurement) {
  DisplacementMeasurement m = TwoModes(0.9);
  m.modes[1].raw_log_sigma.setConstant(-2.5);
  UseDisplacementMode(&m, 1);
  EXPECT_EQ(m.mode, 1);
  EXPECT_EQ(m.d, m.modes[1].d);
  EXPECT_EQ(m.log_sigma, m.modes[1].log_sigma);
  EXPECT_EQ(m.raw_log_sigma, m.modes[1].raw_log_sigma);
  EXPECT_DEATH(UseDisplacementMode(&m, 2), "");
}

}  // namespace
}  // namespace vikd
