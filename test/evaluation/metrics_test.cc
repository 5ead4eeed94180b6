// Statistics, RPE pair selection and relative errors, checked against hand computations.
#include "vikd/evaluation/metrics.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>

#include "evaluation_test_util.h"

namespace vikd::evaluation {
namespace {

using ::testing::ElementsAre;
using ::testing::Pair;
using testing::Rz;

std::vector<Eigen::Vector3d> AlongX(const std::vector<double>& xs) {
  std::vector<Eigen::Vector3d> points;
  for (double x : xs) points.emplace_back(x, 0.0, 0.0);
  return points;
}

StampedPose Pose(const Eigen::Vector3d& p,
                 const Eigen::Quaterniond& q = Eigen::Quaterniond::Identity()) {
  StampedPose pose;
  pose.p = p;
  pose.q = q;
  return pose;
}

TEST(StatisticsTest, HandComputedFourValues) {
  // e = {4, 1, 2, 1}: mean 2, Σe² = 22, rmse √5.5, median (1+2)/2, population variance
  // ((2² + 1 + 0 + 1)/4) = 1.5.
  const ErrorStatistics s = ComputeStatistics({4.0, 1.0, 2.0, 1.0});
  EXPECT_EQ(s.n, 4u);
  EXPECT_DOUBLE_EQ(s.rmse, std::sqrt(5.5));
  EXPECT_DOUBLE_EQ(s.mean, 2.0);
  EXPECT_DOUBLE_EQ(s.median, 1.5);
  EXPECT_DOUBLE_EQ(s.std, std::sqrt(1.5));
  EXPECT_DOUBLE_EQ(s.min, 1.0);
  EXPECT_DOUBLE_EQ(s.max, 4.0);
}

TEST(StatisticsTest, OddCountAndSingleValue) {
  const ErrorStatistics odd = ComputeStatistics({3.0, 1.0, 2.0});
  EXPECT_DOUBLE_EQ(odd.median, 2.0);
  EXPECT_DOUBLE_EQ(odd.std, std::sqrt(2.0 / 3.0));  // population, not the sample √1
  const ErrorStatistics one = ComputeStatistics({2.0});
  EXPECT_EQ(one.n, 1u);
  EXPECT_DOUBLE_EQ(one.rmse, 2.0);
  EXPECT_DOUBLE_EQ(one.median, 2.0);
  EXPECT_DOUBLE_EQ(one.std, 0.0);
}

TEST(StatisticsTest, EmptyIsNaNWithZeroCount) {
  const ErrorStatistics s = ComputeStatistics({});
  EXPECT_EQ(s.n, 0u);
  EXPECT_TRUE(std::isnan(s.rmse) && std::isnan(s.mean) && std::isnan(s.median) &&
              std::isnan(s.std) && std::isnan(s.min) && std::isnan(s.max));
}

TEST(AbsoluteErrorsTest, AreTranslationDistances) {
  const std::vector<StampedPose> ref = {Pose({0, 0, 0}), Pose({1, 0, 0})};
  const std::vector<StampedPose> est = {Pose({0, 3, 4}, Rz(1.0)), Pose({1, 0, 0})};
  EXPECT_THAT(AbsoluteTranslationErrors(ref, est), ElementsAre(5.0, 0.0));
  EXPECT_THROW(AbsoluteTranslationErrors(ref, {}), std::invalid_argument);
}

TEST(SelectPairsByPathTest, EvenStepsStartAtTheFirstPose) {
  // evo's test_consecutive_pairs_include_initial_segment: 0..4, Δ = 2 → (0,2), (2,4).
  EXPECT_THAT(SelectPairsByPath(AlongX({0, 1, 2, 3, 4}), 2.0),
              ElementsAre(Pair(0u, 2u), Pair(2u, 4u)));
  EXPECT_THAT(SelectPairsByPath(AlongX({0, 1, 2, 3, 4, 5, 6}), 2.0),
              ElementsAre(Pair(0u, 2u), Pair(2u, 4u), Pair(4u, 6u)));
  // The tail shorter than Δ is dropped.
  EXPECT_THAT(SelectPairsByPath(AlongX({0, 1, 2, 3, 4, 5}), 2.0),
              ElementsAre(Pair(0u, 2u), Pair(2u, 4u)));
}

TEST(SelectPairsByPathTest, HandComputedUnevenSteps) {
  // Steps 0.5, 1.2, 0.3, 0.2, 2.3, 0.1, 0.4 with Δ = 1.5: the path since the start reaches
  // 1.7 at pose 2 → (0,2); then 0.3, 0.5, 2.8 at pose 5 → (2,5); then 0.1, 0.5 < Δ.
  const std::vector<Eigen::Vector3d> x = AlongX({0.0, 0.5, 1.7, 2.0, 2.2, 4.5, 4.6, 5.0});
  EXPECT_THAT(SelectPairsByPath(x, 1.5), ElementsAre(Pair(0u, 2u), Pair(2u, 5u)));
}

TEST(SelectPairsByPathTest, UsesTravelledPathNotStraightLineDistance) {
  // A U-turn: 3 m of path but only 1 m between the ends.
  const std::vector<Eigen::Vector3d> u = {Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(1, 0, 0),
                                          Eigen::Vector3d(1, 1, 0), Eigen::Vector3d(0, 1, 0)};
  EXPECT_THAT(SelectPairsByPath(u, 3.0), ElementsAre(Pair(0u, 3u)));
  // Standing still adds no path: 0, 0, 0, 1, 1, 2.
  EXPECT_THAT(SelectPairsByPath(AlongX({0, 0, 0, 1, 1, 2}), 1.0),
              ElementsAre(Pair(0u, 3u), Pair(3u, 5u)));
}

TEST(SelectPairsByPathTest, ReachingDeltaExactlyCounts) {
  // Steps of 0.25 m are exact in binary: the path reaches Δ = 0.5 exactly (≥).
  EXPECT_THAT(SelectPairsByPath(AlongX({0, 0.25, 0.5, 0.75, 1.0}), 0.5),
              ElementsAre(Pair(0u, 2u), Pair(2u, 4u)));
}

TEST(SelectPairsByPathTest, ShortPathsGiveNoPairsAndDeltaMustBePositive) {
  EXPECT_TRUE(SelectPairsByPath(AlongX({0, 1, 2}), 5.0).empty());
  EXPECT_TRUE(SelectPairsByPath({}, 5.0).empty());
  EXPECT_THROW(SelectPairsByPath(AlongX({0, 1}), 0.0), std::invalid_argument);
  EXPECT_THROW(SelectPairsByPath(AlongX({0, 1}), -1.0), std::invalid_argument);
}

TEST(AccumulatedDistancesTest, HandComputed) {
  const std::vector<Eigen::Vector3d> p = {Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(3, 4, 0),
                                          Eigen::Vector3d(3, 4, 2)};
  EXPECT_THAT(AccumulatedDistances(p), ElementsAre(0.0, 5.0, 7.0));
  EXPECT_TRUE(AccumulatedDistances({}).empty());
}

TEST(RelativeErrorTest, PureTranslationError) {
  // Reference moves 1 m, the estimate 1.1 m: e = 0.1.
  EXPECT_NEAR(RelativeTranslationError(Pose({0, 0, 0}), Pose({1, 0, 0}), Pose({0, 0, 0}),
                                       Pose({1.1, 0, 0})),
              0.1, 1e-15);
}

TEST(RelativeErrorTest, IsExpressedInTheStartFrame) {
  // Q_i heads along y (Rz 90°) and moves 1 m along world y: 1 m forward in its own frame.
  // P_i heads along x and moves (1, 0.2, 0): 1 m forward, 0.2 m left. e = ‖(0, 0.2, 0)‖.
  const Eigen::Quaterniond yaw90 = Rz(1.5707963267948966);
  EXPECT_NEAR(RelativeTranslationError(Pose({0, 0, 0}, yaw90), Pose({0, 1, 0}, yaw90),
                                       Pose({0, 0, 0}), Pose({1, 0.2, 0})),
              0.2, 1e-15);
}

TEST(RelativeErrorTest, AGloballyRotatedEstimateHasZeroError) {
  const Eigen::Quaterniond R = Rz(0.8);
  EXPECT_NEAR(
      RelativeTranslationError(Pose({0, 0, 0}), Pose({1, 0, 0}), Pose({5, 5, 5}, R),
                               Pose(Eigen::Vector3d(5, 5, 5) + R * Eigen::Vector3d(1, 0, 0), R)),
      0.0, 1e-15);
}

TEST(RelativeErrorTest, RelativeRotationOfTheReferenceMatters) {
  // Q_rel = (Rz 90°, (1,0,0)), P_rel = (I, (2,0,0)): E = Q_rel⁻¹ P_rel has translation
  // Rz(−90°)·((2,0,0) − (1,0,0)) = (0, −1, 0).
  const Eigen::Quaterniond yaw90 = Rz(1.5707963267948966);
  EXPECT_NEAR(RelativeTranslationError(Pose({0, 0, 0}), Pose({1, 0, 0}, yaw90), Pose({0, 0, 0}),
                                       Pose({2, 0, 0})),
              1.0, 1e-15);
}

}  // namespace
}  // namespace vikd::evaluation
