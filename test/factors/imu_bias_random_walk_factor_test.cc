#include "vikd/factors/imu_bias_random_walk_factor.h"

#include <ceres/ceres.h>
#include <ceres/gradient_checker.h>
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "vikd/core/error.h"

namespace vikd {
namespace {

using Vec6 = Eigen::Matrix<double, 6, 1>;

TEST(ImuBiasRandomWalkFactor, KnownValue) {
  // σ_ba = 0.01, σ_bg = 0.001, Δt = 0.25 s: σ = 0.005 and 0.0005.
  const ImuBiasRandomWalkFactor factor(0.01, 0.001, 0.25);
  Vec6 b_i, b_j;
  b_i << 0.1, 0.2, 0.3, 0.01, 0.02, 0.03;
  b_j = b_i;
  b_j[0] += 0.005;  // 1 σ
  b_j[5] -= 0.001;  // −2 σ
  const double* blocks[2] = {b_i.data(), b_j.data()};
  Vec6 r;
  ASSERT_TRUE(factor.Evaluate(blocks, r.data(), nullptr));
  Vec6 expected = Vec6::Zero();
  expected[0] = 1.0;
  expected[5] = -2.0;
  EXPECT_LT((r - expected).norm(), 1e-12) << r.transpose();
  EXPECT_DOUBLE_EQ(factor.sqrt_information_diagonal()[0], 200.0);
}

TEST(ImuBiasRandomWalkFactor, GradientChecker) {
  ImuNoiseParams params;
  const ImuBiasRandomWalkFactor factor(params, 0.05);
  ceres::NumericDiffOptions options;
  const std::vector<const ceres::Manifold*> manifolds = {nullptr, nullptr};
  ceres::GradientChecker checker(&factor, &manifolds, options);
  std::mt19937 rng(9);
  std::normal_distribution<double> n(0.0, 0.1);
  for (int k = 0; k < 5; ++k) {
    Vec6 b_i, b_j;
    for (int c = 0; c < 6; ++c) b_i[c] = n(rng), b_j[c] = n(rng);
    const double* blocks[2] = {b_i.data(), b_j.data()};
    ceres::GradientChecker::ProbeResults results;
    EXPECT_TRUE(checker.Probe(blocks, 1e-9, &results)) << results.error_log;
  }
}

TEST(ImuBiasRandomWalkFactor, WhiteningMatchesProblemCost) {
  ImuNoiseParams params;
  ImuBiasRandomWalkFactor factor(params, 0.1);
  Vec6 b_i = Vec6::Constant(0.01), b_j = Vec6::Constant(0.0105);
  ceres::Problem::Options options;
  options.cost_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem problem(options);
  problem.AddResidualBlock(&factor, nullptr, b_i.data(), b_j.data());
  double cost = 0;
  ASSERT_TRUE(
      problem.Evaluate(ceres::Problem::EvaluateOptions(), &cost, nullptr, nullptr, nullptr));
  const double* blocks[2] = {b_i.data(), b_j.data()};
  Vec6 r;
  ASSERT_TRUE(factor.Evaluate(blocks, r.data(), nullptr));
  EXPECT_GT(cost, 0.1);
  EXPECT_NEAR(cost, 0.5 * r.squaredNorm(), 1e-12 * cost);
  // ‖r‖² = Σ (Δb)² / (σ² Δt)
  const double expected =
      3 * std::pow(5e-4, 2) / (std::pow(params.accelerometer_random_walk, 2) * 0.1) +
      3 * std::pow(5e-4, 2) / (std::pow(params.gyroscope_random_walk, 2) * 0.1);
  EXPECT_NEAR(r.squaredNorm(), expected, 1e-9 * expected);
}

TEST(ImuBiasRandomWalkFactor, RejectsBadInput) {
  EXPECT_THROW(ImuBiasRandomWalkFactor(0.01, 0.001, 0.0), InputError);
  EXPECT_THROW(ImuBiasRandomWalkFactor(0.01, 0.001, -0.1), InputError);
  EXPECT_THROW(ImuBiasRandomWalkFactor(0.01, 0.001, std::nan("")), InputError);
  EXPECT_THROW(ImuBiasRandomWalkFactor(0.0, 0.001, 0.1), InputError);
  EXPECT_THROW(ImuBiasRandomWalkFactor(0.01, -1.0, 0.1), InputError);
}

}  // namespace
}  // namespace vikd
