#include "vikd/learning/displacement_measurement.h"

#include <gtest/gtest.h>

#include <cmath>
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
