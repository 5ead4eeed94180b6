#include "vikd/legs/imu_velocity_tracker.h"

#include <gtest/gtest.h>

#include "vikd/core/so3.h"

namespace vikd {
namespace {

constexpr double kG = 9.81;
constexpr Timestamp kDt = 2500000;  // 400 Hz

ImuSample Sample(Timestamp t, const Eigen::Vector3d& gyro, const Eigen::Vector3d& accel) {
  ImuSample s;
  s.t_ns = t;
  s.gyro = gyro;
  s.accel = accel;
  return s;
}

TEST(ImuVelocityTracker, NoPredictionBeforeGravityAndFirstLegVelocity) {
  ImuVelocityTrackerOptions o;
  o.init_samples = 10;
  ImuVelocityTracker tracker(o);
  for (int k = 0; k < 20; ++k) {
    tracker.AddImu(Sample(k * kDt, Eigen::Vector3d::Zero(), Eigen::Vector3d(0, 0, kG)),
                   Eigen::Vector3d::Zero());
  }
  EXPECT_FALSE(tracker.HasPrediction());
  EXPECT_TRUE(tracker.g_I().isApprox(Eigen::Vector3d(0, 0, -kG)));
  tracker.Update(20 * kDt, Eigen::Vector3d(0.3, 0, 0), 1e-4 * Eigen::Matrix3d::Identity());
  EXPECT_TRUE(tracker.HasPrediction());
  EXPECT_TRUE(tracker.v_I().isApprox(Eigen::Vector3d(0.3, 0, 0)));
  EXPECT_EQ(tracker.resets(), 1);
}

// Level body accelerating along x at 1 m/s²: the specific force is (1, 0, g); the tracker must
// integrate only the non-gravity part.
TEST(ImuVelocityTracker, IntegratesAccelerationWithoutGravity) {
  ImuVelocityTrackerOptions o;
  o.init_samples = 1;
  ImuVelocityTracker tracker(o);
  tracker.AddImu(Sample(0, Eigen::Vector3d::Zero(), Eigen::Vector3d(0, 0, kG)),
                 Eigen::Vector3d::Zero());
  tracker.Update(0, Eigen::Vector3d::Zero(), 1e-8 * Eigen::Matrix3d::Identity());
  for (int k = 1; k <= 80; ++k) {  // 0.2 s, within max_coast_s
    tracker.AddImu(Sample(k * kDt, Eigen::Vector3d::Zero(), Eigen::Vector3d(1.0, 0, kG)),
                   Eigen::Vector3d::Zero());
  }
  ASSERT_TRUE(tracker.HasPrediction());
  // The first interval averages the standing and the accelerating sample.
  EXPECT_NEAR(tracker.v_I().x(), 1.0 * (0.2 - 0.5 * 0.0025), 1e-9);
  EXPECT_NEAR(tracker.v_I().z(), 0.0, 1e-9);
  // The velocity covariance grows with the accelerometer noise.
  EXPECT_GT(tracker.VelocityCovariance()(0, 0), 1e-8);
}

// Pure rotation about x at rest: gravity rotates in I and the velocity stays zero.
TEST(ImuVelocityTracker, RotationMovesGravityNotVelocity) {
  ImuVelocityTrackerOptions o;
  o.init_samples = 1;
  ImuVelocityTracker tracker(o);
  const Eigen::Vector3d w(0.5, 0, 0);
  tracker.AddImu(Sample(0, w, Eigen::Vector3d(0, 0, kG)), Eigen::Vector3d::Zero());
  tracker.Update(0, Eigen::Vector3d::Zero(), 1e-8 * Eigen::Matrix3d::Identity());
  const int n = 80;
  for (int k = 1; k <= n; ++k) {
    // R_W_I = Exp(w t): the specific force in I is R_W_Iᵀ (0, 0, g).
    const Eigen::Matrix3d R = so3::Exp(Eigen::Vector3d(w * ToSeconds(k * kDt)));
    tracker.AddImu(Sample(k * kDt, w, R.transpose() * Eigen::Vector3d(0, 0, kG)),
                   Eigen::Vector3d::Zero());
  }
  const Eigen::Matrix3d R = so3::Exp(Eigen::Vector3d(w * ToSeconds(n * kDt)));
  EXPECT_LT((tracker.g_I() - R.transpose() * Eigen::Vector3d(0, 0, -kG)).norm(), 1e-3);
  EXPECT_LT(tracker.v_I().norm(), 1e-3);
}

TEST(ImuVelocityTracker, UpdateShrinksCovarianceAndCoastingStopsPrediction) {
  ImuVelocityTrackerOptions o;
  o.init_samples = 1;
  o.max_coast_s = 0.1;
  ImuVelocityTracker tracker(o);
  tracker.AddImu(Sample(0, Eigen::Vector3d::Zero(), Eigen::Vector3d(0, 0, kG)),
                 Eigen::Vector3d::Zero());
  tracker.Update(0, Eigen::Vector3d::Zero(), 1e-2 * Eigen::Matrix3d::Identity());
  tracker.AddImu(Sample(kDt, Eigen::Vector3d::Zero(), Eigen::Vector3d(0, 0, kG)),
                 Eigen::Vector3d::Zero());
  const double before = tracker.VelocityCovariance()(0, 0);
  tracker.Update(kDt, Eigen::Vector3d(0.01, 0, 0), 1e-2 * Eigen::Matrix3d::Identity());
  EXPECT_LT(tracker.VelocityCovariance()(0, 0), before);
  EXPECT_GT(tracker.v_I().x(), 0.0);
  EXPECT_LT(tracker.v_I().x(), 0.01);
  for (int k = 2; k <= 60; ++k) {  // 0.15 s without updates
    tracker.AddImu(Sample(k * kDt, Eigen::Vector3d::Zero(), Eigen::Vector3d(0, 0, kG)),
                   Eigen::Vector3d::Zero());
  }
  EXPECT_FALSE(tracker.HasPrediction());
  tracker.Update(60 * kDt, Eigen::Vector3d(0.2, 0, 0), 1e-4 * Eigen::Matrix3d::Identity());
  EXPECT_TRUE(tracker.v_I().isApprox(Eigen::Vector3d(0.2, 0, 0)));
  EXPECT_EQ(tracker.resets(), 2);
}

TEST(ImuVelocityTracker, OptionsValidation) {
  ImuVelocityTrackerOptions o;
  std::string why;
  EXPECT_TRUE(o.IsValid(&why));
  o.max_coast_s = 0;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_NE(why.find("max_coast_s"), std::string::npos);
}

}  // namespace
}  // namespace vikd
