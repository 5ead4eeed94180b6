#include "vikd/factors/leg_bias_random_walk_factor.h"

#include <ceres/ceres.h>
#include <ceres/gradient_checker.h>
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <cmath>
#include <random>
#include <vector>

#include "vikd/core/error.h"

namespace vikd {
namespace {

TEST(LegBiasRandomWalkFactorTest, GradientChecker) {
  std::mt19937 rng(301);
  std::normal_distribution<double> n01;
  const LegBiasRandomWalkFactor factor(0.01, 0.05);
  ceres::NumericDiffOptions options;
  ceres::GradientChecker checker(
      &factor, static_cast<const std::vector<const ceres::Manifold*>*>(nullptr), options);
  for (int trial = 0; trial < 10; ++trial) {
    double b_i[3], b_j[3];
    for (int k = 0; k < 3; ++k) {
      b_i[k] = 0.1 * n01(rng);
      b_j[k] = 0.1 * n01(rng);
    }
    const double* blocks[2] = {b_i, b_j};
    ceres::GradientChecker::ProbeResults results;
    EXPECT_TRUE(checker.Probe(blocks, 1e-7, &results)) << results.error_log;
  }
}

// Known value, zero at equal biases, and 0.5‖r‖² equal to the Problem's cost.
TEST(LegBiasRandomWalkFactorTest, KnownValueAndWhitening) {
  const double sigma = 0.02, dt = 0.25;
  auto* factor = new LegBiasRandomWalkFactor(sigma, dt);
  EXPECT_TRUE(factor->sqrt_information().isApprox(
      Eigen::Vector3d::Constant(1.0 / (sigma * std::sqrt(dt))), 1e-15));
  double b_i[3] = {0.1, 0.2, 0.3}, b_j[3] = {0.1, 0.2, 0.3};
  const double* blocks[2] = {b_i, b_j};
  double r[3];
  ASSERT_TRUE(factor->Evaluate(blocks, r, nullptr));
  EXPECT_EQ(Eigen::Map<Eigen::Vector3d>(r).norm(), 0.0);
  b_j[0] = 0.11;  // Δb = 0.01 over √0.25 · 0.02 = 0.01 → r = 1
  ASSERT_TRUE(factor->Evaluate(blocks, r, nullptr));
  EXPECT_NEAR(r[0], 1.0, 1e-12);
  EXPECT_EQ(r[1], 0.0);
  ceres::Problem problem;
  problem.AddResidualBlock(factor, nullptr, b_i, b_j);
  double cost = 0.0;
  ASSERT_TRUE(
      problem.Evaluate(ceres::Problem::EvaluateOptions(), &cost, nullptr, nullptr, nullptr));
  EXPECT_NEAR(cost, 0.5 * (r[0] * r[0] + r[1] * r[1] + r[2] * r[2]), 1e-12);
}

// Per-axis densities whiten each axis with its own σ (the vertical one apart).
TEST(LegBiasRandomWalkFactorTest, PerAxisDensitiesWhitenEachAxis) {
  const LegBiasRandomWalkFactor factor(Eigen::Vector3d(0.02, 0.02, 0.001), 0.25);
  double b_i[3] = {0.0, 0.0, 0.0}, b_j[3] = {0.01, -0.01, 0.001};
  const double* blocks[2] = {b_i, b_j};
  double r[3];
  double J_i[9], J_j[9];
  double* jacobians[2] = {J_i, J_j};
  ASSERT_TRUE(factor.Evaluate(blocks, r, jacobians));
  EXPECT_NEAR(r[0], 1.0, 1e-12);
  EXPECT_NEAR(r[1], -1.0, 1e-12);
  EXPECT_NEAR(r[2], 2.0, 1e-12);  // 0.001 / (0.001 · 0.5)
  EXPECT_NEAR(J_j[8], 2000.0, 1e-9);
  EXPECT_NEAR(J_i[0], -100.0, 1e-9);
  EXPECT_EQ(J_j[1], 0.0);
  EXPECT_THROW(LegBiasRandomWalkFactor(Eigen::Vector3d(0.02, 0.02, 0.0), 0.1), InputError);
}

TEST(LegBiasRandomWalkFactorTest, BadParametersAreRejected) {
  EXPECT_THROW(LegBiasRandomWalkFactor(0.0, 0.1), InputError);
  EXPECT_THROW(LegBiasRandomWalkFactor(0.01, -0.1), InputError);
  EXPECT_THROW(LegBiasRandomWalkFactor(std::nan(""), 0.1), InputError);
}

// The scale's random walk: known value, whitening, Jacobians against central differences, and
// the input check.
TEST(LegScaleRandomWalkFactorTest, KnownValueJacobiansAndWhitening) {
  const double sigma = 1e-3, dt = 0.04;
  auto* factor = new LegScaleRandomWalkFactor(sigma, dt);
  EXPECT_NEAR(factor->sqrt_information(), 1.0 / (sigma * std::sqrt(dt)), 1e-9);
  double s_i[1] = {0.03}, s_j[1] = {0.03};
  const double* blocks[2] = {s_i, s_j};
  double r[1], Ji[1], Jj[1];
  double* jac[2] = {Ji, Jj};
  ASSERT_TRUE(factor->Evaluate(blocks, r, jac));
  EXPECT_EQ(r[0], 0.0);
  s_j[0] = 0.03 + sigma * std::sqrt(dt);  // one σ of the step → r = 1
  ASSERT_TRUE(factor->Evaluate(blocks, r, jac));
  EXPECT_NEAR(r[0], 1.0, 1e-9);
  const double h = 1e-7;
  for (int b = 0; b < 2; ++b) {
    double p_i[1] = {s_i[0]}, p_j[1] = {s_j[0]}, m_i[1] = {s_i[0]}, m_j[1] = {s_j[0]};
    (b == 0 ? p_i : p_j)[0] += h;
    (b == 0 ? m_i : m_j)[0] -= h;
    const double* bp[2] = {p_i, p_j};
    const double* bm[2] = {m_i, m_j};
    double rp, rm;
    ASSERT_TRUE(factor->Evaluate(bp, &rp, nullptr));
    ASSERT_TRUE(factor->Evaluate(bm, &rm, nullptr));
    EXPECT_NEAR(jac[b][0], (rp - rm) / (2 * h), 1e-4 * factor->sqrt_information());
  }
  ceres::Problem problem;
  problem.AddResidualBlock(factor, nullptr, s_i, s_j);
  double cost = 0.0;
  ASSERT_TRUE(
      problem.Evaluate(ceres::Problem::EvaluateOptions(), &cost, nullptr, nullptr, nullptr));
  EXPECT_NEAR(cost, 0.5 * r[0] * r[0], 1e-12);
  EXPECT_THROW(LegScaleRandomWalkFactor(0.0, dt), InputError);
  EXPECT_THROW(LegScaleRandomWalkFactor(sigma, -1.0), InputError);
}

}  // namespace
}  // namespace vikd
