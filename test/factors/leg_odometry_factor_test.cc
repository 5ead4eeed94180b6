#include "vikd/factors/leg_odometry_factor.h"

#include <ceres/ceres.h>
#include <ceres/gradient_checker.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <random>
#include <vector>

#include "../legs/synthetic_leg_motion.h"
#include "vikd/core/error.h"
#include "vikd/core/pose_manifold.h"
#include "vikd/core/so3.h"
#include "vikd/factors/tangent_sparsity.h"
#include "vikd/legs/leg_odometry.h"

namespace vikd {
namespace {

using testing::BaseMotion;

Eigen::Quaterniond RandomRotation(std::mt19937* rng) {
  std::normal_distribution<double> n01;
  Eigen::Quaterniond q(n01(*rng), n01(*rng), n01(*rng), n01(*rng));
  q.normalize();
  return q;
}

// A preintegration of random samples with large rotations.
LegOdometryPreintegration RandomPreintegration(std::mt19937* rng, double sigma_g = 1e-3) {
  std::normal_distribution<double> n01;
  LegOdometryPreintegration pre(Eigen::Vector3d(0.02, -0.01, 0.03), sigma_g);
  for (int k = 0; k < 30; ++k) {
    const Eigen::Vector3d v(0.5 + 0.2 * n01(*rng), 0.2 * n01(*rng), 0.1 * n01(*rng));
    const Eigen::Vector3d w(1.5 * n01(*rng), 1.5 * n01(*rng), 1.5 * n01(*rng));
    Eigen::Matrix3d A;
    for (int i = 0; i < 9; ++i) A.data()[i] = 0.02 * n01(*rng);
    pre.Add(v, A * A.transpose() + 1e-4 * Eigen::Matrix3d::Identity(), w, 0.01);
  }
  return pre;
}

struct State {
  double pose_i[7], pose_j[7], b_v[3];
  std::vector<double*> Blocks() { return {pose_i, pose_j, b_v}; }
};

void SetPose(const Eigen::Vector3d& p, const Eigen::Quaterniond& q, double* pose) {
  Eigen::Map<Eigen::Vector3d> p_map(pose);
  Eigen::Map<Eigen::Quaterniond> q_map(pose + 3);
  p_map = p;
  q_map = q;
}

State RandomState(std::mt19937* rng) {
  std::normal_distribution<double> n01;
  State s;
  SetPose(Eigen::Vector3d(n01(*rng), n01(*rng), n01(*rng)), RandomRotation(rng), s.pose_i);
  SetPose(Eigen::Vector3d(n01(*rng), n01(*rng), n01(*rng)), RandomRotation(rng), s.pose_j);
  for (double& b : s.b_v) b = 0.1 * n01(*rng);
  return s;
}

TEST(LegOdometryFactorTest, GradientCheckerThroughPoseManifold) {
  std::mt19937 rng(101);
  PoseManifold pose_manifold;
  const std::vector<const ceres::Manifold*> manifolds = {&pose_manifold, &pose_manifold, nullptr};
  for (int trial = 0; trial < 20; ++trial) {
    const LegOdometryFactor factor(RandomPreintegration(&rng));
    ceres::NumericDiffOptions options;
    ceres::GradientChecker checker(&factor, &manifolds, options);
    State s = RandomState(&rng);
    ceres::GradientChecker::ProbeResults results;
    EXPECT_TRUE(checker.Probe(s.Blocks().data(), 1e-7, &results))
        << results.error_log << " max relative error " << results.maximum_relative_error;
  }
}

// Stronger than the manifold check: all 7 ambient columns equal central differences, also off
// the unit sphere (the residual uses the quaternion sandwich, not a normalised rotation).
TEST(LegOdometryFactorTest, AmbientJacobianMatchesCentralDifferences) {
  std::mt19937 rng(102);
  const LegOdometryFactor factor(RandomPreintegration(&rng));
  State s = RandomState(&rng);
  for (int i = 3; i < 7; ++i) s.pose_i[i] *= 1.3;  // not unit
  double r[3];
  double J0[21], J1[21], J2[9];
  double* jac[3] = {J0, J1, J2};
  ASSERT_TRUE(factor.Evaluate(s.Blocks().data(), r, jac));
  const double h = 1e-6;
  const int sizes[3] = {7, 7, 3};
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
            << "block " << b << " col " << c << " row " << row;
      }
    }
  }
}

// The TangentSparsity mask is a promise: the coordinates it leaves out (pose_j's rotation)
// have exactly zero Jacobian columns at every state; the ones it keeps are not all zero.
TEST(LegOdometryFactorTest, TangentMaskMatchesTheZeroJacobianColumns) {
  std::mt19937 rng(103);
  for (int trial = 0; trial < 20; ++trial) {
    const LegOdometryFactor factor(RandomPreintegration(&rng));
    State s = RandomState(&rng);
    double r[3], J0[21], J1[21], J2[9];
    double* jac[3] = {J0, J1, J2};
    ASSERT_TRUE(factor.Evaluate(s.Blocks().data(), r, jac));
    EXPECT_EQ(factor.UsedTangentMask(1), kPosePositionMask);
    EXPECT_EQ(factor.UsedTangentMask(0), AllTangentCoordinates(6));
    EXPECT_EQ(factor.UsedTangentMask(2), AllTangentCoordinates(3));
    for (int row = 0; row < 3; ++row) {
      for (int c = 3; c < 7; ++c) EXPECT_EQ(J1[row * 7 + c], 0.0);  // q_j columns
    }
    double pos_norm = 0.0;
    for (int row = 0; row < 3; ++row) {
      for (int c = 0; c < 3; ++c) pos_norm += std::abs(J1[row * 7 + c]);
    }
    EXPECT_GT(pos_norm, 0.0);
  }
}

// Synthetic ground truth: exact IMU velocities integrated between nodes 0.1 s apart at 1 kHz give
// a residual at the discretisation level (left-point rule, O(Δt)).
TEST(LegOdometryFactorTest, ZeroResidualAtGroundTruth) {
  const BaseMotion motion;
  Eigen::Isometry3d T_B_I = Eigen::Isometry3d::Identity();
  T_B_I.linear() = Eigen::AngleAxisd(0.5, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  T_B_I.translation() = Eigen::Vector3d(0.1, -0.03, 0.08);
  const double t0 = 0.3, t1 = 0.4;
  const Eigen::Vector3d b_v(0.03, -0.02, 0.01);  // a bias in the measurements, known to the state
  double max_unwhitened = 0.0;
  for (int n : {100, 400}) {
    LegOdometryPreintegration pre;
    const double dt = (t1 - t0) / n;
    for (int k = 0; k < n; ++k) {
      const double t = t0 + k * dt;
      const Eigen::Matrix3d R0 = testing::TrueImuRotation(motion, T_B_I, t);
      const Eigen::Matrix3d R1 = testing::TrueImuRotation(motion, T_B_I, t + dt);
      pre.Add(testing::TrueImuVelocityInImu(motion, T_B_I, t) + b_v,
              1e-4 * Eigen::Matrix3d::Identity(),
              so3::Log(Eigen::Matrix3d(R0.transpose() * R1)) / dt, dt);
    }
    const LegOdometryFactor factor(pre);
    State s;
    SetPose(testing::TrueImuPosition(motion, T_B_I, t0),
            Eigen::Quaterniond(testing::TrueImuRotation(motion, T_B_I, t0)), s.pose_i);
    SetPose(testing::TrueImuPosition(motion, T_B_I, t1),
            Eigen::Quaterniond(testing::TrueImuRotation(motion, T_B_I, t1)), s.pose_j);
    Eigen::Map<Eigen::Vector3d>(s.b_v) = b_v;
    Eigen::Vector3d r;
    ASSERT_TRUE(factor.Evaluate(s.Blocks().data(), r.data(), nullptr));
    const Eigen::Vector3d unwhitened = factor.sqrt_information().inverse() * r;
    // Bound: ½ T Δt max|d(ΔR v)/dt| with |d(ΔR v)/dt| < 1.5 m/s² here.
    EXPECT_LT(unwhitened.norm(), 0.5 * (t1 - t0) * dt * 1.5) << "n " << n;
    if (n == 100) max_unwhitened = unwhitened.norm();
    if (n == 400) {
      EXPECT_NEAR(max_unwhitened / unwhitened.norm(), 4.0, 0.3);
    }
    // A wrong bias in the state shows up in the residual.
    Eigen::Map<Eigen::Vector3d>(s.b_v).setZero();
    ASSERT_TRUE(factor.Evaluate(s.Blocks().data(), r.data(), nullptr));
    EXPECT_GT((factor.sqrt_information().inverse() * r).norm(), 0.5 * b_v.norm() * (t1 - t0));
  }
}

// Known value: one sample, no rotation: Δp̃ = (v − b̄) Δt, J_bv = −Δt I, Σ = Δt² Σ_v.
TEST(LegOdometryFactorTest, KnownValueSingleSample) {
  const Eigen::Vector3d b_lin(0.1, 0.0, -0.1);
  LegOdometryPreintegration pre(b_lin);
  const Eigen::Vector3d v(1.0, 2.0, 3.0);
  const double dt = 0.5, sigma = 0.2;
  pre.Add(v, sigma * sigma * Eigen::Matrix3d::Identity(), Eigen::Vector3d::Zero(), dt);
  EXPECT_TRUE(pre.delta_p().isApprox((v - b_lin) * dt));
  EXPECT_TRUE(pre.d_delta_p_d_bv().isApprox(-dt * Eigen::Matrix3d::Identity()));
  const LegOdometryFactor factor(pre);
  State s;
  // Node i rotated 90° about z: R_iᵀ (p_j − p_i) maps W's y to I_i's x.
  const Eigen::Quaterniond q_i(Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitZ()));
  SetPose(Eigen::Vector3d(1, 1, 1), q_i, s.pose_i);
  SetPose(Eigen::Vector3d(1, 2, 1), Eigen::Quaterniond::Identity(), s.pose_j);
  const Eigen::Vector3d b(0.3, 0.2, 0.1);
  Eigen::Map<Eigen::Vector3d>(s.b_v) = b;
  Eigen::Vector3d r;
  ASSERT_TRUE(factor.Evaluate(s.Blocks().data(), r.data(), nullptr));
  // R_iᵀ (0, 1, 0) = (1, 0, 0); Δp(b) = (v − b) Δt = (0.35, 0.9, 1.45).
  const Eigen::Vector3d expected = (Eigen::Vector3d(1, 0, 0) - (v - b) * dt) / (sigma * dt);
  EXPECT_TRUE(r.isApprox(expected, 1e-12)) << r.transpose() << " vs " << expected.transpose();
}

// 0.5‖r‖² equals the cost Ceres reports for the factor.
TEST(LegOdometryFactorTest, WhiteningMatchesProblemCost) {
  std::mt19937 rng(103);
  const LegOdometryPreintegration pre = RandomPreintegration(&rng);
  State s = RandomState(&rng);
  ceres::Problem::Options problem_options;
  problem_options.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem problem(problem_options);
  PoseManifold manifold;
  auto* factor = new LegOdometryFactor(pre);
  problem.AddResidualBlock(factor, nullptr, s.pose_i, s.pose_j, s.b_v);
  problem.SetManifold(s.pose_i, &manifold);
  problem.SetManifold(s.pose_j, &manifold);
  double cost = 0.0;
  ASSERT_TRUE(
      problem.Evaluate(ceres::Problem::EvaluateOptions(), &cost, nullptr, nullptr, nullptr));
  Eigen::Vector3d r;
  ASSERT_TRUE(factor->Evaluate(s.Blocks().data(), r.data(), nullptr));
  EXPECT_NEAR(cost, 0.5 * r.squaredNorm(), 1e-12 * (1.0 + cost));
  // And the whitening is the inverse covariance: rᵀr = eᵀ Σ⁻¹ e.
  const Eigen::Vector3d e = factor->sqrt_information().inverse() * r;
  EXPECT_NEAR(r.squaredNorm(), e.dot(pre.covariance().inverse() * e), 1e-9 * r.squaredNorm());
}

// A small problem: the factor pulls pose_j onto the preintegrated displacement and estimates b_v
// from a second, bias-free constraint (here: a fixed pose_j) — checks sign conventions end to end.
TEST(LegOdometryFactorTest, SolvesForVelocityBias) {
  std::mt19937 rng(104);
  const LegOdometryPreintegration pre = RandomPreintegration(&rng, 0.0);
  State s = RandomState(&rng);
  // Place pose_j where b_v = b_true makes the residual vanish.
  const Eigen::Vector3d b_true(0.07, -0.04, 0.02);
  const Eigen::Map<const Eigen::Vector3d> p_i(s.pose_i);
  const Eigen::Map<const Eigen::Quaterniond> q_i(s.pose_i + 3);
  Eigen::Map<Eigen::Vector3d>(s.pose_j) = p_i + q_i * pre.DeltaP(b_true);
  Eigen::Map<Eigen::Vector3d>(s.b_v).setZero();
  ceres::Problem problem;
  problem.AddResidualBlock(new LegOdometryFactor(pre), nullptr, s.pose_i, s.pose_j, s.b_v);
  problem.SetManifold(s.pose_i, new PoseManifold);
  problem.SetManifold(s.pose_j, new PoseManifold);
  problem.SetParameterBlockConstant(s.pose_i);
  problem.SetParameterBlockConstant(s.pose_j);
  ceres::Solver::Options options;
  options.linear_solver_type = ceres::DENSE_QR;
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);
  EXPECT_LT((Eigen::Map<Eigen::Vector3d>(s.b_v) - b_true).norm(), 1e-8) << summary.BriefReport();
}

TEST(LegOdometryFactorTest, EmptyPreintegrationIsRejected) {
  EXPECT_THROW(LegOdometryFactor{LegOdometryPreintegration{}}, InputError);
}

// ---- LegOdometryScaleFactor: the same residual with the leg-odometry scale s as a fourth block.

struct ScaleState {
  double pose_i[7], pose_j[7], b_v[3], s[1];
  std::vector<double*> Blocks() { return {pose_i, pose_j, b_v, s}; }
};

ScaleState RandomScaleState(std::mt19937* rng) {
  std::normal_distribution<double> n01;
  State base = RandomState(rng);
  ScaleState s;
  std::copy(base.pose_i, base.pose_i + 7, s.pose_i);
  std::copy(base.pose_j, base.pose_j + 7, s.pose_j);
  std::copy(base.b_v, base.b_v + 3, s.b_v);
  s.s[0] = 0.05 * n01(*rng);
  return s;
}

TEST(LegOdometryScaleFactorTest, GradientCheckerThroughPoseManifold) {
  std::mt19937 rng(111);
  PoseManifold pose_manifold;
  const std::vector<const ceres::Manifold*> manifolds = {&pose_manifold, &pose_manifold, nullptr,
                                                         nullptr};
  for (int trial = 0; trial < 20; ++trial) {
    const LegOdometryScaleFactor factor(RandomPreintegration(&rng));
    ceres::NumericDiffOptions options;
    ceres::GradientChecker checker(&factor, &manifolds, options);
    ScaleState s = RandomScaleState(&rng);
    ceres::GradientChecker::ProbeResults results;
    EXPECT_TRUE(checker.Probe(s.Blocks().data(), 1e-7, &results))
        << results.error_log << " max relative error " << results.maximum_relative_error;
  }
}

// At s = 0 it is LegOdometryFactor (same residual, same Jacobians); the mask covers the scale.
TEST(LegOdometryScaleFactorTest, AtZeroScaleEqualsTheUnscaledFactor) {
  std::mt19937 rng(112);
  const LegOdometryPreintegration pre = RandomPreintegration(&rng);
  const LegOdometryFactor plain(pre);
  const LegOdometryScaleFactor scaled(pre);
  ScaleState s = RandomScaleState(&rng);
  s.s[0] = 0.0;
  double r0[3], r1[3], A0[21], A1[21], A2[9], B0[21], B1[21], B2[9], B3[3];
  double* ja[3] = {A0, A1, A2};
  double* jb[4] = {B0, B1, B2, B3};
  ASSERT_TRUE(plain.Evaluate(s.Blocks().data(), r0, ja));
  ASSERT_TRUE(scaled.Evaluate(s.Blocks().data(), r1, jb));
  for (int i = 0; i < 3; ++i) EXPECT_EQ(r0[i], r1[i]);
  for (int i = 0; i < 21; ++i) EXPECT_EQ(A0[i], B0[i]);
  for (int i = 0; i < 21; ++i) EXPECT_EQ(A1[i], B1[i]);
  for (int i = 0; i < 9; ++i) EXPECT_EQ(A2[i], B2[i]);
  EXPECT_GT(Eigen::Map<Eigen::Vector3d>(B3).norm(), 0.0);
  EXPECT_EQ(scaled.UsedTangentMask(1), kPosePositionMask);
  EXPECT_EQ(scaled.UsedTangentMask(3), AllTangentCoordinates(1));
}

// Known value: one sample, no rotation: J_s = (v_x, v_y, 0) Δt, and r moves by −W J_s s.
TEST(LegOdometryScaleFactorTest, KnownValueSingleSample) {
  LegOdometryPreintegration pre;
  const Eigen::Vector3d v(1.0, 2.0, 3.0);
  const double dt = 0.5, sigma = 0.2;
  pre.Add(v, sigma * sigma * Eigen::Matrix3d::Identity(), Eigen::Vector3d::Zero(), dt);
  EXPECT_TRUE(pre.d_delta_p_d_scale().isApprox(Eigen::Vector3d(0.5, 1.0, 0.0)));
  const LegOdometryScaleFactor factor(pre);
  ScaleState s;
  SetPose(Eigen::Vector3d::Zero(), Eigen::Quaterniond::Identity(), s.pose_i);
  // The legs read 0.5 / 1 / 1.5 m; the body moved 5 % further horizontally.
  SetPose(Eigen::Vector3d(0.525, 1.05, 1.5), Eigen::Quaterniond::Identity(), s.pose_j);
  Eigen::Map<Eigen::Vector3d>(s.b_v).setZero();
  s.s[0] = 0.05;
  Eigen::Vector3d r;
  ASSERT_TRUE(factor.Evaluate(s.Blocks().data(), r.data(), nullptr));
  EXPECT_LT(r.norm(), 1e-12) << r.transpose();
  s.s[0] = 0.0;
  ASSERT_TRUE(factor.Evaluate(s.Blocks().data(), r.data(), nullptr));
  EXPECT_TRUE(r.isApprox(Eigen::Vector3d(0.025, 0.05, 0.0) / (sigma * dt), 1e-12)) << r.transpose();
}

// A scale error of the legs, integrated as the smoother does, is recovered by a solve with both
// poses known (the learned displacement's role): sign and size end to end.
TEST(LegOdometryScaleFactorTest, SolvesForTheScaleOfLegsThatReadShort) {
  const BaseMotion motion;
  const Eigen::Isometry3d T_B_I = Eigen::Isometry3d::Identity();
  const double t0 = 0.3, t1 = 1.3, dt = 0.002, read = 0.95;  // the legs read 95 % of the speed
  LegOdometryPreintegration pre;
  for (double t = t0; t < t1 - 0.5 * dt; t += dt) {
    const Eigen::Matrix3d R0 = testing::TrueImuRotation(motion, T_B_I, t);
    const Eigen::Matrix3d R1 = testing::TrueImuRotation(motion, T_B_I, t + dt);
    Eigen::Vector3d v = testing::TrueImuVelocityInImu(motion, T_B_I, t);
    v.head<2>() *= read;
    pre.Add(v, 1e-4 * Eigen::Matrix3d::Identity(),
            so3::Log(Eigen::Matrix3d(R0.transpose() * R1)) / dt, dt);
  }
  ScaleState s;
  SetPose(testing::TrueImuPosition(motion, T_B_I, t0),
          Eigen::Quaterniond(testing::TrueImuRotation(motion, T_B_I, t0)), s.pose_i);
  SetPose(testing::TrueImuPosition(motion, T_B_I, t1),
          Eigen::Quaterniond(testing::TrueImuRotation(motion, T_B_I, t1)), s.pose_j);
  Eigen::Map<Eigen::Vector3d>(s.b_v).setZero();
  s.s[0] = 0.0;
  ceres::Problem problem;
  problem.AddResidualBlock(new LegOdometryScaleFactor(pre), nullptr, s.pose_i, s.pose_j, s.b_v,
                           s.s);
  problem.SetManifold(s.pose_i, new PoseManifold);
  problem.SetManifold(s.pose_j, new PoseManifold);
  problem.SetParameterBlockConstant(s.pose_i);
  problem.SetParameterBlockConstant(s.pose_j);
  problem.SetParameterBlockConstant(s.b_v);
  ceres::Solver::Options options;
  options.linear_solver_type = ceres::DENSE_QR;
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);
  // v = ṽ (1 + s) horizontally: s = 1 / 0.95 − 1 = 0.0526, up to the left-point rule's error.
  EXPECT_NEAR(s.s[0], 1.0 / read - 1.0, 2e-3) << summary.BriefReport();
}

TEST(LegOdometryScaleFactorTest, EmptyPreintegrationIsRejected) {
  EXPECT_THROW(LegOdometryScaleFactor{LegOdometryPreintegration{}}, InputError);
}

}  // namespace
}  // namespace vikd
