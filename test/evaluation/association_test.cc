// Association by nearest timestamp, with evo's semantics (evo.core.sync).
#include "vikd/evaluation/association.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <limits>
#include <random>
#include <set>
#include <stdexcept>

#include "vikd/core/error.h"

namespace vikd::evaluation {
namespace {

using ::testing::AllOf;
using ::testing::ElementsAre;
using ::testing::HasSubstr;
using ::testing::ThrowsMessage;

constexpr Timestamp kMs = 1000000;
constexpr Timestamp kT0 = 1600000000000000000;

Trajectory Stamps(const std::vector<Timestamp>& stamps, const std::string& name) {
  Trajectory t;
  t.name = name;
  for (Timestamp s : stamps) {
    StampedPose pose;
    pose.t_ns = s;
    t.poses.push_back(pose);
  }
  return t;
}

TEST(AssociationTest, MatchesNearestStampWithJitterAndMissingPoses) {
  // Reference at 200 Hz for 2 s; estimate at 20 Hz with ±2 ms jitter, some poses missing and
  // some beyond the end of the reference.
  std::vector<Timestamp> ref_stamps;
  for (int k = 0; k <= 400; ++k) ref_stamps.push_back(kT0 + k * 5 * kMs);
  std::mt19937 rng(3);
  std::uniform_int_distribution<Timestamp> jitter(-2 * kMs, 2 * kMs);
  const std::set<int> missing = {3, 7, 8};
  std::vector<Timestamp> est_stamps;
  std::vector<int> est_slot;  // the 20 Hz slot of each estimate pose
  for (int m = 0; m <= 45; ++m) {
    if (missing.count(m)) continue;
    est_stamps.push_back(kT0 + m * 50 * kMs + jitter(rng));
    est_slot.push_back(m);
  }
  const Association a = AssociateTrajectories(Stamps(ref_stamps, "ref"), Stamps(est_stamps, "est"),
                                              AssociationOptions());
  EXPECT_FALSE(a.by_index);
  // Slots 0..40 are inside the reference (2 s), 41..45 are 50 ms or more after its end.
  ASSERT_EQ(a.size(), 41u - missing.size());
  for (size_t k = 0; k < a.size(); ++k) {
    const int slot = est_slot[a.estimate_index[k]];
    EXPECT_LE(slot, 40);
    // |jitter| ≤ 2 ms < 2.5 ms: the nearest 200 Hz reference stamp is the slot's own.
    EXPECT_EQ(a.reference_index[k], static_cast<size_t>(10 * slot));
    if (k > 0) {
      EXPECT_GT(a.estimate_index[k], a.estimate_index[k - 1]);
    }
  }
}

TEST(AssociationTest, MaxDiffIsInclusiveInNanoseconds) {
  const Trajectory ref = Stamps({0, 100 * kMs}, "ref");
  const Trajectory est = Stamps({10 * kMs, 110 * kMs + 1}, "est");
  const Association a = AssociateTrajectories(ref, est, AssociationOptions());
  EXPECT_THAT(a.reference_index, ElementsAre(0u));
  EXPECT_THAT(a.estimate_index, ElementsAre(0u));
  AssociationOptions wider;
  wider.max_diff_s = 0.010000001;
  EXPECT_EQ(AssociateTrajectories(ref, est, wider).size(), 2u);
}

TEST(AssociationTest, TieGoesToTheEarlierStampLikeNumpyArgmin) {
  AssociationOptions options;
  options.max_diff_s = 0.006;
  const Association a =
      AssociateTrajectories(Stamps({0, 10 * kMs}, "ref"), Stamps({5 * kMs}, "est"), options);
  EXPECT_THAT(a.reference_index, ElementsAre(0u));
}

TEST(AssociationTest, TheShorterTrajectoryQueriesTheLongerOne) {
  // The reference is shorter, so each reference pose picks its nearest estimate pose; the
  // estimate pose at 3 ms is within max_diff of the reference pose at 0 but not chosen.
  const Trajectory ref = Stamps({0, 100 * kMs, 200 * kMs}, "ref");
  const Trajectory est = Stamps({0, 3 * kMs, 100 * kMs, 204 * kMs}, "est");
  const Association a = AssociateTrajectories(ref, est, AssociationOptions());
  EXPECT_THAT(a.reference_index, ElementsAre(0u, 1u, 2u));
  EXPECT_THAT(a.estimate_index, ElementsAre(0u, 2u, 3u));
}

TEST(AssociationTest, EqualLengthsLetTheEstimateQuery) {
  // est 0 (t = 6 ms) is nearest to ref 1 (8 ms); ref 0 (0 ms) is nearest to est 0 but it is
  // the estimate that queries on equal lengths, so ref 0 stays unmatched.
  const Trajectory ref = Stamps({0, 8 * kMs}, "ref");
  const Trajectory est = Stamps({6 * kMs, 500 * kMs}, "est");
  const Association a = AssociateTrajectories(ref, est, AssociationOptions());
  EXPECT_THAT(a.reference_index, ElementsAre(1u));
  EXPECT_THAT(a.estimate_index, ElementsAre(0u));
}

TEST(AssociationTest, TwoQueryPosesMayShareAMatchLikeEvo) {
  // The estimate (shorter) is locally denser than the reference: both of its first poses are
  // nearest to the reference pose at 1 ms. evo keeps both pairs; so do we.
  const Trajectory ref = Stamps({1 * kMs, 300 * kMs, 400 * kMs, 501 * kMs}, "ref");
  const Trajectory est = Stamps({0, 2 * kMs, 500 * kMs}, "est");
  const Association a = AssociateTrajectories(ref, est, AssociationOptions());
  EXPECT_THAT(a.reference_index, ElementsAre(0u, 0u, 3u));
  EXPECT_THAT(a.estimate_index, ElementsAre(0u, 1u, 2u));
}

TEST(AssociationTest, NoMatchIsAnErrorThatShowsBothTimeSpans) {
  EXPECT_THAT(
      [] {
        AssociateTrajectories(Stamps({0, kMs}, "ref.tum"), Stamps({5000 * kMs}, "est.tum"),
                              AssociationOptions());
      },
      ThrowsMessage<InputError>(AllOf(HasSubstr("est.tum: no pose is within max_diff = 0.01 s"),
                                      HasSubstr("reference spans [0.000000000, 0.001000000] s"),
                                      HasSubstr("estimate spans [5.000000000, 5.000000000] s"))));
  EXPECT_THAT(
      [] { AssociateTrajectories(Stamps({}, "ref"), Stamps({0}, "est"), AssociationOptions()); },
      ThrowsMessage<InputError>(HasSubstr("reference has no poses")));
}

TEST(AssociationTest, TrajectoriesWithoutTimestampsAreAssociatedByIndex) {
  Trajectory ref = Stamps({0, 1, 2}, "ref.kitti");
  Trajectory est = Stamps({0, 1, 2}, "est.kitti");
  ref.has_timestamps = false;
  est.has_timestamps = false;
  const Association a = AssociateTrajectories(ref, est, AssociationOptions());
  EXPECT_TRUE(a.by_index);
  EXPECT_THAT(a.reference_index, ElementsAre(0u, 1u, 2u));
  EXPECT_THAT(a.estimate_index, ElementsAre(0u, 1u, 2u));
  est.poses.pop_back();
  EXPECT_THAT([&] { AssociateTrajectories(ref, est, AssociationOptions()); },
              ThrowsMessage<InputError>(HasSubstr("reference has 3, estimate 2")));
}

TEST(AssociationTest, InvalidOptionsAreRejected) {
  AssociationOptions options;
  std::string why;
  EXPECT_TRUE(options.IsValid(&why));
  options.max_diff_s = -0.1;
  EXPECT_FALSE(options.IsValid(&why));
  EXPECT_THAT(why, HasSubstr("max_diff_s"));
  options.max_diff_s = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(options.IsValid(nullptr));
  EXPECT_THROW(AssociateTrajectories(Stamps({0}, "r"), Stamps({0}, "e"), options),
               std::invalid_argument);
}

}  // namespace
}  // namespace vikd::evaluation
