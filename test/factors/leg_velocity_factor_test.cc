#include "vikd/factors/leg_velocity_factor.h"

#include <ceres/ceres.h>
#include <ceres/gradient_checker.h>
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "../legs/synthetic_leg_motion.h"
#include "test_paths.h"
#include "vikd/core/error.h"
#include "vikd/core/pose_manifold.h"
#include "vikd/legs/leg_odometry.h"

namespace vikd {
namespace {

using testing::BaseMotion;

struct State {
  double pose[7], v[3], b_v[3];
  std::vector<double*> Blocks() { return {pose, v, b_v}; }
};

State RandomState(std::mt19937* rng) {
  std::normal_distribution<double> n01;
  State s;
  Eigen::Quaterniond q(n01(*rng), n01(*rng), n01(*rng), n01(*rng));
  q.normalize();
  Eigen::Map<Eigen::Vector3d>(s.pose) = Eigen::Vector3d(n01(*rng), n01(*rng), n01(*rng));
  Eigen::Map<Eigen::Quaterniond>(s.pose + 3) = q;
  for (double& x : s.v) x = n01(*rng);
  for (double& x : s.b_v) x = 0.1 * n01(*rng);
  return s;
}

Eigen::Matrix3d RandomCovariance(std::mt19937* rng) {
  std::normal_distribution<double> n01;
  Eigen::Matrix3d A;
  for (int i = 0; i < 9; ++i) A.data()[i] = 0.05 * n01(*rng);
  return A * A.transpose() + 1e-4 * Eigen::Matrix3d::Identity();
}

TEST(LegVelocityFactorTest, GradientCheckerThroughPoseManifold) {
  std::mt19937 rng(201);
  PoseManifold pose_manifold;
  const std::vector<const ceres::Manifold*> manifolds = {&pose_manifold, nullptr, nullptr};
  for (int trial = 0; trial < 20; ++trial) {
    const LegVelocityFactor factor(Eigen::Vector3d(0.5, -0.2, 0.1), RandomCovariance(&rng));
    ceres::NumericDiffOptions options;
    ceres::GradientChecker checker(&factor, &manifolds, options);
    State s = RandomState(&rng);
    ceres::GradientChecker::ProbeResults results;
    EXPECT_TRUE(checker.Probe(s.Blocks().data(), 1e-7, &results))
        << results.error_log << " max relative error " << results.maximum_relative_error;
  }
}

TEST(LegVelocityFactorTest, AmbientJacobianMatchesCentralDifferences) {
  std::mt19937 rng(202);
  const LegVelocityFactor factor(Eigen::Vector3d(0.3, 0.1, -0.2), RandomCovariance(&rng));
  State s = RandomState(&rng);
  for (int i = 3; i < 7; ++i) s.pose[i] *= 0.8;  // not unit
  double r[3], J0[21], J1[9], J2[9];
  double* jac[3] = {J0, J1, J2};
  ASSERT_TRUE(factor.Evaluate(s.Blocks().data(), r, jac));
  const int sizes[3] = {7, 3, 3};
  const double h = 1e-6;
  for (int b = 0; b < 3; ++b) {
    for (int c = 0; c < sizes[b]; ++c) {
      State sp = s, sm = s;
      sp.Blocks()[b][c] += h;
      sm.Blocks()[b][c] -= h;
      double rp[3], rm[3];
      ASSERT_TRUE(factor.Evaluate(sp.Blocks().data(), rp, nullptr));
      ASSERT_TRUE(factor.Evaluate(sm.Blocks().data(), rm, nullptr));
      for (int row = 0; row < 3; ++row) {
        const double numeric = (rp[row] - rm[row]) / (2 * h);
        EXPECT_NEAR(jac[b][row * sizes[b] + c], numeric, 1e-5 * (1.0 + std::abs(numeric)))
            << "block " << b << " col " << c;
      }
    }
  }
}

// Ground truth from the synthetic legged motion: the leg-odometry velocity (through the robot's
// kinematics) makes the residual vanish at the true state.
TEST(LegVelocityFactorTest, ZeroResidualAtGroundTruth) {
  const RobotModel robot =
      RobotModel::FromUrdfFile(testing::SourcePath("data/robots/anymal_c_class.urdf"), "base",
                               {"LF_FOOT", "RF_FOOT", "LH_FOOT", "RH_FOOT"});
  const Eigen::Isometry3d T_B_I = robot.LinkPoseAtZero("imu_link");
  const BaseMotion motion;
  testing::StanceScenario scenario(robot, motion, testing::AnymalNominalStance());
  LegNoise noise;
  for (double t : {0.05, 0.15, 0.3}) {
    const Eigen::Vector3d omega_I = T_B_I.linear().transpose() * motion.omega_B(t);
    for (int leg = 0; leg < 4; ++leg) {
      Eigen::VectorXd q;
      ASSERT_TRUE(scenario.JointPositions(leg, t, &q));
      Eigen::Matrix3d cov;
      const Eigen::Vector3d v_I = StanceVelocityInImu(
          robot, leg, T_B_I, q, scenario.JointVelocities(leg, t, q), omega_I, &noise, &cov);
      const LegVelocityFactor factor(v_I, cov + 1e-4 * Eigen::Matrix3d::Identity());
      State s;
      Eigen::Map<Eigen::Vector3d>(s.pose) = testing::TrueImuPosition(motion, T_B_I, t);
      const Eigen::Matrix3d R_W_I = testing::TrueImuRotation(motion, T_B_I, t);
      Eigen::Map<Eigen::Quaterniond>(s.pose + 3) = Eigen::Quaterniond(R_W_I);
      Eigen::Map<Eigen::Vector3d>(s.v) = R_W_I * testing::TrueImuVelocityInImu(motion, T_B_I, t);
      Eigen::Map<Eigen::Vector3d>(s.b_v).setZero();
      Eigen::Vector3d r;
      ASSERT_TRUE(factor.Evaluate(s.Blocks().data(), r.data(), nullptr));
      EXPECT_LT(r.norm(), 1e-4) << "leg " << leg << " t " << t;
    }
  }
}

// Known value: R = Rz(90°), v_W = (0, 1, 0) → R_W_Iᵀ v_W = (1, 0, 0).
TEST(LegVelocityFactorTest, KnownValue) {
  const double sigma = 0.1;
  const Eigen::Vector3d measured(0.8, 0.1, 0.0);
  const LegVelocityFactor factor(measured, sigma * sigma * Eigen::Matrix3d::Identity());
  State s;
  Eigen::Map<Eigen::Vector3d>(s.pose).setZero();
  Eigen::Map<Eigen::Quaterniond>(s.pose + 3) =
      Eigen::Quaterniond(Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitZ()));
  Eigen::Map<Eigen::Vector3d>(s.v) = Eigen::Vector3d(0, 1, 0);
  Eigen::Map<Eigen::Vector3d>(s.b_v) = Eigen::Vector3d(-0.2, 0.1, 0.05);
  Eigen::Vector3d r;
  ASSERT_TRUE(factor.Evaluate(s.Blocks().data(), r.data(), nullptr));
  // r = (R v − (ṽ − b)) / σ = ((1,0,0) − (1.0, 0.0, −0.05)) / 0.1
  EXPECT_LT((r - Eigen::Vector3d(0.0, 0.0, 0.5)).norm(), 1e-12) << r.transpose();
}

TEST(LegVelocityFactorTest, WhiteningMatchesProblemCost) {
  std::mt19937 rng(203);
  const Eigen::Matrix3d cov = RandomCovariance(&rng);
  State s = RandomState(&rng);
  ceres::Problem problem;
  auto* factor = new LegVelocityFactor(Eigen::Vector3d(0.2, 0.4, -0.1), cov);
  problem.AddResidualBlock(factor, nullptr, s.pose, s.v, s.b_v);
  problem.SetManifold(s.pose, new PoseManifold);
  double cost = 0.0;
  ASSERT_TRUE(
      problem.Evaluate(ceres::Problem::EvaluateOptions(), &cost, nullptr, nullptr, nullptr));
  Eigen::Vector3d r;
  ASSERT_TRUE(factor->Evaluate(s.Blocks().data(), r.data(), nullptr));
  EXPECT_NEAR(cost, 0.5 * r.squaredNorm(), 1e-12 * (1.0 + cost));
  const Eigen::Vector3d e = factor->sqrt_information().inverse() * r;
  EXPECT_NEAR(r.squaredNorm(), e.dot(cov.inverse() * e), 1e-9 * r.squaredNorm());
}

TEST(LegVelocityFactorTest, BadInputIsRejected) {
  EXPECT_THROW(LegVelocityFactor(Eigen::Vector3d(std::nan(""), 0, 0), Eigen::Matrix3d::Identity()),
               InputError);
  EXPECT_THROW(LegVelocityFactor(Eigen::Vector3d::Zero(), Eigen::Matrix3d::Zero()), InputError);
  EXPECT_THROW(LegVelocityFactor(Eigen::Vector3d::Zero(), -Eigen::Matrix3d::Identity()),
               InputError);
}

}  // namespace
}  // namespace vikd
