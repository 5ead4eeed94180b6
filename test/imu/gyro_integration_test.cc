#include "vikd/imu/gyro_integration.h"

#include <gtest/gtest.h>

#include "vikd/core/so3.h"

namespace vikd {
namespace {

std::vector<ImuSample> ConstantRate(const Eigen::Vector3d& w, int n, Timestamp dt_ns) {
  std::vector<ImuSample> imu(n);
  for (int k = 0; k < n; ++k) {
    imu[k].t_ns = k * dt_ns;
    imu[k].gyro = w;
  }
  return imu;
}

TEST(GyroRotation, AConstantRateGivesItsExponential) {
  const Eigen::Vector3d w(0.3, -0.2, 1.1);
  const std::vector<ImuSample> imu = ConstantRate(w, 401, 2500000);  // 400 Hz, 1 s
  Eigen::Matrix3d R;
  // Between samples too: [0.0125 s, 0.0625 s].
  ASSERT_TRUE(GyroRotation(imu, 12500000, 62500000, 10000000, &R));
  const Eigen::Vector3d phi = w * 0.05;
  EXPECT_LT((R - so3::Exp(phi)).norm(), 1e-12);
}

TEST(GyroRotation, EachRateIsHeldUntilTheNextSampleAndTheCursorIsAHint) {
  std::vector<ImuSample> imu = ConstantRate(Eigen::Vector3d::Zero(), 5, 10000000);
  imu[1].gyro = Eigen::Vector3d(0, 0, 2.0);  // held over [10, 20) ms
  Eigen::Matrix3d R;
  size_t cursor = 0;
  ASSERT_TRUE(GyroRotation(imu, 5000000, 25000000, 20000000, &R, &cursor));
  const Eigen::Vector3d expected(0, 0, 0.02);
  EXPECT_LT((R - so3::Exp(expected)).norm(), 1e-12);
  EXPECT_EQ(cursor, 0u);
  ASSERT_TRUE(GyroRotation(imu, 15000000, 40000000, 20000000, &R, &cursor));
  EXPECT_EQ(cursor, 1u);
  EXPECT_LT((R - so3::Exp(Eigen::Vector3d(0, 0, 0.01))).norm(), 1e-12);
}

TEST(GyroRotation, UncoveredIntervalsAndGapsAreRefused) {
  std::vector<ImuSample> imu = ConstantRate(Eigen::Vector3d::UnitX(), 10, 10000000);
  Eigen::Matrix3d R = Eigen::Matrix3d::Zero();
  EXPECT_FALSE(GyroRotation(imu, -1, 50000000, 20000000, &R));        // before the first
  EXPECT_FALSE(GyroRotation(imu, 10000000, 95000000, 20000000, &R));  // after the last
  EXPECT_FALSE(GyroRotation(imu, 30000000, 30000000, 20000000, &R));  // empty
  imu.erase(imu.begin() + 4, imu.begin() + 7);                        // a 40 ms gap
  EXPECT_FALSE(GyroRotation(imu, 10000000, 80000000, 20000000, &R));
  EXPECT_TRUE(R.isZero());
  EXPECT_TRUE(GyroRotation(imu, 10000000, 80000000, 50000000, &R));
}

}  // namespace
}  // namespace vikd
