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

// evo's rule (evo/core/filters.py, filter_pairs_by_path, all_pairs = False): walking from
// pose 0, every pose at which the path since the previous mark reaches Δ is a mark; pairs join
// consecutive marks. Pose 0 is never a mark (Δ > 0), so no pair starts at pose 0.

TEST(SelectPairsByPathTest, MatchesEvoOnHandComputedUnevenSteps) {
  // Ten poses along x, steps 0.5, 0.75, 0.25, 1, 0.125, 0.375, 0.875, 0.125, 1 (exact in
  // binary), Δ = 1. Path since the last mark: 0.5, 1.25 at pose 2 → mark 2; 0.25, 1.25 at
  // pose 4 → mark 4; 0.125, 0.5, 1.375 at pose 7 → mark 7; 0.125, 1.125 at pose 9 → mark 9.
  // Pairs (2,4), (4,7), (7,9). (Starting a pair at pose 0 would add (0,2): one pair too many,
  // the defect seen on evo's KITTI_00 data, 354 pairs instead of 353.)
  const std::vector<Eigen::Vector3d> x =
      AlongX({0.0, 0.5, 1.25, 1.5, 2.5, 2.625, 3.0, 3.875, 4.0, 5.0});
  EXPECT_THAT(SelectPairsByPath(x, 1.0), ElementsAre(Pair(2u, 4u), Pair(4u, 7u), Pair(7u, 9u)));
}

TEST(SelectPairsByPathTest, EvenStepsStartAtTheFirstMarkNotAtPoseZero) {
  // 0..4, Δ = 2: marks 2, 4 → one pair (2,4).
  EXPECT_THAT(SelectPairsByPath(AlongX({0, 1, 2, 3, 4}), 2.0), ElementsAre(Pair(2u, 4u)));
  // 0..6: marks 2, 4, 6.
  EXPECT_THAT(SelectPairsByPath(AlongX({0, 1, 2, 3, 4, 5, 6}), 2.0),
              ElementsAre(Pair(2u, 4u), Pair(4u, 6u)));
  // 0..5: the tail after the last mark (5 − 4 = 1 < Δ) is dropped.
  EXPECT_THAT(SelectPairsByPath(AlongX({0, 1, 2, 3, 4, 5}), 2.0), ElementsAre(Pair(2u, 4u)));
}

TEST(SelectPairsByPathTest, UsesTravelledPathNotStraightLineDistance) {
  // Around a square: 1 m steps, Δ = 2 m. Marks at poses 2 and 4: 2 m of path, √2 m apart.
  const std::vector<Eigen::Vector3d> u = {Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(1, 0, 0),
                                          Eigen::Vector3d(1, 1, 0), Eigen::Vector3d(0, 1, 0),
                                          Eigen::Vector3d(0, 0, 0)};
  EXPECT_THAT(SelectPairsByPath(u, 2.0), ElementsAre(Pair(2u, 4u)));
  // Standing still adds no path: 0, 0, 0, 1, 1, 2, 2, 3 with Δ = 1 → marks 3, 5, 7.
  EXPECT_THAT(SelectPairsByPath(AlongX({0, 0, 0, 1, 1, 2, 2, 3}), 1.0),
              ElementsAre(Pair(3u, 5u), Pair(5u, 7u)));
}

TEST(SelectPairsByPathTest, ReachingDeltaExactlyCounts) {
  // Steps of 0.25 m are exact in binary: the path reaches Δ = 0.5 exactly (≥) at 2, 4, 6.
  EXPECT_THAT(SelectPairsByPath(AlongX({0, 0.25, 0.5, 0.75, 1.0, 1.25, 1.5}), 0.5),
              ElementsAre(Pair(2u, 4u), Pair(4u, 6u)));
}

TEST(SelectPairsByPathTest, OneMarkGivesNoPair) {
  // The path reaches Δ once (at pose 2) but not a second time: no pair, as in evo.
  EXPECT_TRUE(SelectPairsByPath(AlongX({0, 1, 2, 3}), 2.0).empty());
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
