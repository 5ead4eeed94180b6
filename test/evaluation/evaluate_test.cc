// The Evaluate pipeline: hand-computed APE/RPE, recovery of known transforms, RPE pair
// selection, error cases, JSON and CSV output.
#include "vikd/evaluation/evaluate.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <stdexcept>

#include "evaluation_test_util.h"
#include "test_paths.h"
#include "vikd/core/error.h"

namespace vikd::evaluation {
namespace {

using ::testing::HasSubstr;
using testing::MakeSpiral;
using testing::Rz;
using ::testing::ThrowsMessage;

constexpr Timestamp kS = 1000000000;
constexpr Timestamp kMs = 1000000;

Trajectory Line(const std::vector<Eigen::Vector3d>& positions, Timestamp dt_ns,
                const std::string& name) {
  Trajectory t;
  t.name = name;
  for (size_t k = 0; k < positions.size(); ++k) {
    StampedPose pose;
    pose.t_ns = static_cast<Timestamp>(k) * dt_ns;
    pose.p = positions[k];
    t.poses.push_back(pose);
  }
  return t;
}

// The estimate as the world of `S⁻¹` sees it: S·estimate = reference.
Trajectory TransformedCopy(const Trajectory& reference, const Sim3& S_est_from_ref,
                           Timestamp jitter_ns, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_int_distribution<Timestamp> jitter(-jitter_ns, jitter_ns);
  Trajectory estimate = ApplyAlignment(S_est_from_ref, reference);
  estimate.name = "estimate";
  for (StampedPose& pose : estimate.poses) pose.t_ns += jitter(rng);
  return estimate;
}

Sim3 MakeSim3(const Eigen::Quaterniond& q, const Eigen::Vector3d& t, double s) {
  Sim3 S;
  S.R = q.toRotationMatrix();
  S.t = t;
  S.s = s;
  return S;
}

Sim3 Inverse(const Sim3& S) {
  Sim3 inv;
  inv.R = S.R.transpose();
  inv.s = 1.0 / S.s;
  inv.t = -inv.s * (inv.R * S.t);
  return inv;
}

TEST(EvaluateTest, HandComputedApeOnFourPoses) {
  // Reference along x; estimate offsets of length 1, 1, 2, 4 → e = {1, 1, 2, 4}:
  // rmse √(22/4), mean 2, median 1.5, std √1.5, min 1, max 4.
  const Trajectory ref = Line({{0, 0, 0}, {1, 0, 0}, {2, 0, 0}, {3, 0, 0}}, 100 * kMs, "ref");
  const Trajectory est = Line({{0, 1, 0}, {1, 0, -1}, {3.2, 1.6, 0}, {3, 0, 4}}, 100 * kMs, "est");
  EvaluationOptions options;
  options.alignment = AlignmentMethod::kNone;
  options.rpe_delta_m = 1.0;
  const EvaluationResult r = Evaluate(ref, est, options);
  ASSERT_EQ(r.ape_errors.size(), 4u);
  EXPECT_NEAR(r.ape.rmse, std::sqrt(5.5), 1e-12);
  EXPECT_NEAR(r.ape.mean, 2.0, 1e-12);
  EXPECT_NEAR(r.ape.median, 1.5, 1e-12);
  EXPECT_NEAR(r.ape.std, std::sqrt(1.5), 1e-12);
  EXPECT_NEAR(r.ape.min, 1.0, 1e-12);
  EXPECT_NEAR(r.ape.max, 4.0, 1e-12);
  EXPECT_EQ(r.ape.n, 4u);
  // RPE, Δ = 1 m along the reference: marks at poses 1, 2, 3 (evo's rule), pairs (1,2), (2,3).
  // (1,2): P moves (2.2,1.6,1) vs (1,0,0): e = √(1.44+2.56+1).
  // (2,3): (−0.2,−1.6,4) vs (1,0,0): e = √(1.44+2.56+16).
  ASSERT_EQ(r.rpe.n, 2u);
  EXPECT_EQ(r.rpe_pairs[0].i, 1u);
  EXPECT_NEAR(r.rpe_pairs[0].error_m, std::sqrt(5.0), 1e-12);
  EXPECT_NEAR(r.rpe_pairs[1].error_m, std::sqrt(20.0), 1e-12);
  EXPECT_NEAR(r.rpe.max, std::sqrt(20.0), 1e-12);
  EXPECT_NEAR(r.reference_path_length_m, 3.0, 1e-15);
}

class KnownTransformTest : public ::testing::TestWithParam<AlignmentMethod> {};

TEST_P(KnownTransformTest, IsRecoveredAndGivesZeroApeAndRpe) {
  const AlignmentMethod method = GetParam();
  // The transform each method can represent exactly.
  Sim3 truth;  // maps reference coordinates into the estimate's world
  switch (method) {
    case AlignmentMethod::kSe3:
    case AlignmentMethod::kOrigin:
      truth = MakeSim3(
          Eigen::Quaterniond(Eigen::AngleAxisd(0.9, Eigen::Vector3d(1, -2, 0.5).normalized())),
          Eigen::Vector3d(10, -3, 2), 1.0);
      break;
    case AlignmentMethod::kSim3:
      truth = MakeSim3(
          Eigen::Quaterniond(Eigen::AngleAxisd(-0.4, Eigen::Vector3d(0.3, 1, 0.2).normalized())),
          Eigen::Vector3d(-1, 4, 0.3), 0.6);
      break;
    case AlignmentMethod::kPosYaw:
      truth = MakeSim3(Rz(2.5), Eigen::Vector3d(7, 1, -0.5), 1.0);
      break;
    case AlignmentMethod::kNone:
      break;
  }
  const Trajectory ref = MakeSpiral(400, 10 * kMs);  // 100 Hz, 4 s, ~14 m
  const Trajectory est = TransformedCopy(ref, truth, 3 * kMs, 11);
  EvaluationOptions options;
  options.alignment = method;
  options.rpe_delta_m = 2.0;
  const EvaluationResult r = Evaluate(ref, est, options);
  ASSERT_EQ(r.association.size(), 400u);
  EXPECT_LT(r.ape.max, 1e-9) << ToString(method);
  EXPECT_GE(r.rpe.n, 5u);
  EXPECT_LT(r.rpe.max, 1e-9) << ToString(method);
  const Sim3 expected = Inverse(truth);
  EXPECT_TRUE(r.alignment.R.isApprox(expected.R, 1e-9)) << ToString(method);
  EXPECT_TRUE(r.alignment.t.isApprox(expected.t, 1e-9) || expected.t.isZero()) << ToString(method);
  EXPECT_NEAR(r.alignment.s, expected.s, 1e-12) << ToString(method);
  ASSERT_EQ(r.estimate_aligned.size(), est.size());
  EXPECT_TRUE(r.estimate_aligned.poses[123].p.isApprox(ref.poses[123].p, 1e-9));
  EXPECT_NEAR(r.estimate_aligned.poses[123].q.angularDistance(ref.poses[123].q), 0.0, 1e-9);
}

INSTANTIATE_TEST_SUITE_P(AllMethods, KnownTransformTest,
                         ::testing::Values(AlignmentMethod::kSe3, AlignmentMethod::kSim3,
                                           AlignmentMethod::kPosYaw, AlignmentMethod::kOrigin,
                                           AlignmentMethod::kNone),
                         [](const auto& info) { return ToString(info.param); });

TEST(EvaluateTest, OnlySim3RemovesAScaleError) {
  const Trajectory ref = MakeSpiral(300, 10 * kMs);
  const Trajectory est =
      TransformedCopy(ref, MakeSim3(Rz(0.3), Eigen::Vector3d(1, 2, 0), 1.5), 0, 1);
  EvaluationOptions options;
  options.rpe_delta_m = 2.0;
  const EvaluationResult se3 = Evaluate(ref, est, options);
  EXPECT_GT(se3.ape.rmse, 0.5);
  EXPECT_GT(se3.rpe.mean, 0.5);  // the estimate moves 1.5× as far
  options.alignment = AlignmentMethod::kSim3;
  const EvaluationResult sim3 = Evaluate(ref, est, options);
  EXPECT_LT(sim3.ape.max, 1e-9);
  EXPECT_NEAR(sim3.alignment.s, 1.0 / 1.5, 1e-12);
  EXPECT_LT(sim3.rpe.max, 1e-9);  // RPE on the scale-corrected estimate (evo_rpe -as)
  options.align_rpe = false;      // plain evo_rpe: the scale error stays in the RPE
  const EvaluationResult sim3_raw_rpe = Evaluate(ref, est, options);
  EXPECT_LT(sim3_raw_rpe.ape.max, 1e-9);
  EXPECT_NEAR(sim3_raw_rpe.rpe.mean, se3.rpe.mean, 1e-9);
}

TEST(EvaluateTest, RigidAlignmentDoesNotChangeTheRpe) {
  const Trajectory ref = MakeSpiral(300, 10 * kMs);
  Trajectory est = ref;
  std::mt19937 rng(5);
  std::normal_distribution<double> noise(0.0, 0.02);
  for (StampedPose& pose : est.poses) pose.p += Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
  EvaluationOptions options;
  options.rpe_delta_m = 1.0;
  options.alignment = AlignmentMethod::kNone;
  const double rpe_none = Evaluate(ref, est, options).rpe.rmse;
  EXPECT_GT(rpe_none, 0.01);
  for (AlignmentMethod m :
       {AlignmentMethod::kSe3, AlignmentMethod::kPosYaw, AlignmentMethod::kOrigin}) {
    options.alignment = m;
    EXPECT_NEAR(Evaluate(ref, est, options).rpe.rmse, rpe_none, 1e-12) << ToString(m);
  }
}

TEST(EvaluateTest, RpePairsFromReferenceAndEstimateDifferWhenTheEstimateIsScaled) {
  // Reference: 1 m steps along x, 9 poses. Estimate: the same with 2 m steps. Δ = 2 m.
  std::vector<Eigen::Vector3d> ref_p;
  std::vector<Eigen::Vector3d> est_p;
  for (int k = 0; k <= 8; ++k) {
    ref_p.emplace_back(k, 0.1 * (k % 2), 0);  // a little zigzag keeps Umeyama well defined
    est_p.emplace_back(2 * k, 0.2 * (k % 2), 0);
  }
  const Trajectory ref = Line(ref_p, kS, "ref");
  const Trajectory est = Line(est_p, kS, "est");
  EvaluationOptions options;
  options.alignment = AlignmentMethod::kNone;
  options.rpe_delta_m = 2.0;
  const EvaluationResult from_ref = Evaluate(ref, est, options);
  // Along the reference the path reaches 2 m every 2 poses (steps √1.01): marks 2, 4, 6, 8,
  // pairs (2,4), (4,6), (6,8) (evo: the first pair starts at the first mark, not at pose 0).
  ASSERT_EQ(from_ref.rpe.n, 3u);
  for (size_t k = 0; k < 3; ++k) {
    EXPECT_EQ(from_ref.rpe_pairs[k].i, 2 * k + 2);
    EXPECT_EQ(from_ref.rpe_pairs[k].j, 2 * k + 4);
    EXPECT_NEAR(from_ref.rpe_pairs[k].error_m, 2.0, 1e-12);  // estimate 4 m vs reference 2 m
    EXPECT_EQ(from_ref.rpe_pairs[k].t_j_ns, static_cast<Timestamp>(2 * k + 4) * kS);
  }
  options.rpe_pairs_from = RpePairsFrom::kEstimate;
  const EvaluationResult from_est = Evaluate(ref, est, options);
  // Along the estimate every step is ≥ 2 m: marks 1..8, pairs (1,2), (2,3), ..., (7,8).
  ASSERT_EQ(from_est.rpe.n, 7u);
  for (size_t k = 0; k < 7; ++k) {
    EXPECT_EQ(from_est.rpe_pairs[k].i, k + 1);
    EXPECT_EQ(from_est.rpe_pairs[k].j, k + 2);
    EXPECT_NEAR(from_est.rpe_pairs[k].error_m, std::sqrt(1.0 + 0.01), 1e-12);
    EXPECT_GE(from_est.rpe_pairs[k].pair_path_m, 2.0);
    // The plot distance is along the reference whichever trajectory selected the pairs.
    EXPECT_NEAR(from_est.rpe_pairs[k].distance_m, std::sqrt(1.01) * static_cast<double>(k + 2),
                1e-12);
  }
  // With sim3 the aligned estimate has the reference's scale, so its pairs are the reference's.
  options.alignment = AlignmentMethod::kSim3;
  const EvaluationResult from_aligned = Evaluate(ref, est, options);
  ASSERT_EQ(from_aligned.rpe.n, 3u);
  EXPECT_EQ(from_aligned.rpe_pairs[0].i, 2u);
  EXPECT_EQ(from_aligned.rpe_pairs[2].j, 8u);
  EXPECT_LT(from_aligned.rpe.max, 1e-12);
}

TEST(EvaluateTest, RpeIsComputedOnTheAssociatedPoses) {
  // Reference at 100 Hz moving 1 m/s along a gentle curve for 10 s; estimate at 10 Hz.
  std::vector<Eigen::Vector3d> ref_p;
  for (int k = 0; k <= 1000; ++k) ref_p.emplace_back(0.01 * k, 0.001 * std::sin(0.01 * k), 0.0);
  const Trajectory ref = Line(ref_p, 10 * kMs, "ref");
  std::vector<Eigen::Vector3d> est_p;
  for (int k = 0; k <= 100; ++k) est_p.push_back(ref_p[10 * k]);
  const Trajectory est = Line(est_p, 100 * kMs, "est");
  EvaluationOptions options;
  options.alignment = AlignmentMethod::kNone;
  options.rpe_delta_m = 2.0;
  const EvaluationResult r = Evaluate(ref, est, options);
  ASSERT_EQ(r.association.size(), 101u);
  // Pairs index the 101 associated poses: the path reaches 2 m at every 20th associated pose
  // (the curve is slightly longer than its chord), so the marks are at 2, 4, 6, 8 and 10 s and
  // the pairs (20,40), (40,60), (60,80), (80,100).
  ASSERT_EQ(r.rpe.n, 4u);
  for (size_t k = 0; k < 4; ++k) {
    EXPECT_EQ(r.rpe_pairs[k].i, 20 * (k + 1));
    EXPECT_EQ(r.rpe_pairs[k].j, 20 * (k + 2));
    EXPECT_EQ(r.rpe_pairs[k].t_j_ns, static_cast<Timestamp>(2 * (k + 2)) * kS);
    EXPECT_LT(r.rpe_pairs[k].error_m, 1e-12);
  }
}

TEST(EvaluateTest, APathShorterThanDeltaGivesAnEmptyRpeNotAnError) {
  const Trajectory ref = MakeSpiral(50, 10 * kMs);  // ~1.6 m
  EvaluationOptions options;
  options.rpe_delta_m = 5.0;
  const EvaluationResult r = Evaluate(ref, ref, options);
  EXPECT_EQ(r.rpe.n, 0u);
  EXPECT_TRUE(std::isnan(r.rpe.rmse));
  EXPECT_EQ(r.ape.n, 50u);
  const Json json = ToJson(r);
  EXPECT_TRUE(json["rpe"]["rmse"].is_null());
  EXPECT_EQ(json["rpe"]["n"], 0);
  EXPECT_THAT(FormatReport(r, "a", "b"), HasSubstr("RPE       no pairs"));
}

TEST(EvaluateTest, TooFewAssociatedPosesIsBadInput) {
  const Trajectory ref = MakeSpiral(100, 10 * kMs);
  Trajectory est = ref;
  est.name = "est.tum";
  est.poses.resize(2);
  EXPECT_THAT(
      [&] { Evaluate(ref, est, EvaluationOptions()); },
      ThrowsMessage<InputError>(HasSubstr(
          "est.tum: only 2 pose pairs could be associated with the reference (need at least 3)")));
}

TEST(EvaluateTest, CollinearPathsCannotBeSe3AlignedButOriginWorks) {
  std::vector<Eigen::Vector3d> p;
  for (int k = 0; k < 20; ++k) p.emplace_back(0.5 * k, 0.0, 0.0);
  const Trajectory ref = Line(p, 100 * kMs, "ref");
  Trajectory est = ref;
  est.name = "line.tum";
  for (AlignmentMethod m : {AlignmentMethod::kSe3, AlignmentMethod::kSim3}) {
    EvaluationOptions options;
    options.alignment = m;
    EXPECT_THAT([&] { Evaluate(ref, est, options); },
                ThrowsMessage<InputError>(
                    HasSubstr("line.tum: field 'align': Umeyama alignment is degenerate")));
  }
  EvaluationOptions options;
  options.alignment = AlignmentMethod::kOrigin;
  EXPECT_LT(Evaluate(ref, est, options).ape.max, 1e-12);
}

TEST(EvaluateTest, BadTrajectoriesAndOptionsAreRejected) {
  const Trajectory ref = MakeSpiral(100, 10 * kMs);
  Trajectory est = ref;
  est.name = "est";
  est.poses[7].p.x() = std::numeric_limits<double>::infinity();
  EXPECT_THAT([&] { Evaluate(ref, est, EvaluationOptions()); },
              ThrowsMessage<InputError>(HasSubstr("est: field 'poses[7].p'")));
  EvaluationOptions options;
  std::string why;
  EXPECT_TRUE(options.IsValid(&why));
  options.rpe_delta_m = 0.0;
  EXPECT_FALSE(options.IsValid(&why));
  EXPECT_THAT(why, HasSubstr("rpe_delta_m"));
  EXPECT_THROW(Evaluate(ref, ref, options), std::invalid_argument);
  options = EvaluationOptions();
  options.min_associated_poses = 0;
  EXPECT_FALSE(options.IsValid(nullptr));
  options = EvaluationOptions();
  options.association.max_diff_s = -1.0;
  EXPECT_FALSE(options.IsValid(nullptr));
}

TEST(EvaluateTest, TheAlignedEstimateContainsUnassociatedPosesToo) {
  const Trajectory ref = MakeSpiral(200, 10 * kMs);
  Trajectory est = MakeSpiral(300, 10 * kMs, ref.poses.front().t_ns - 50 * 10 * kMs);
  est.name = "est";
  const EvaluationResult r = Evaluate(ref, est, EvaluationOptions());
  EXPECT_EQ(r.association.size(), 200u);
  EXPECT_EQ(r.estimate_aligned.size(), 300u);
}

TEST(EvaluateTest, IsDeterministic) {
  const Trajectory ref = MakeSpiral(300, 10 * kMs);
  const Trajectory est =
      TransformedCopy(ref, MakeSim3(Rz(0.3), Eigen::Vector3d(1, 2, 0), 1.1), 4 * kMs, 9);
  EvaluationOptions options;
  options.alignment = AlignmentMethod::kSim3;
  EXPECT_EQ(ToJson(Evaluate(ref, est, options)), ToJson(Evaluate(ref, est, options)));
}

TEST(JsonTest, OutputIsValidJsonWithTheDocumentedFields) {
  const Trajectory ref = Line({{0, 0, 0}, {1, 0, 0}, {2, 0, 0}, {3, 0, 0}}, 100 * kMs, "ref");
  const Trajectory est = Line({{0, 1, 0}, {1, 0, -1}, {3.2, 1.6, 0}, {3, 0, 4}}, 100 * kMs, "est");
  EvaluationOptions options;
  options.alignment = AlignmentMethod::kNone;
  options.rpe_delta_m = 1.0;
  const EvaluationResult r = Evaluate(ref, est, options);
  // Through text and back: what a reader of the written file sees.
  const Json json = Json::parse(ToJson(r).dump(2));
  ASSERT_TRUE(json.is_object());
  for (const char* key : {"rmse", "mean", "median", "std", "min", "max", "n"}) {
    EXPECT_TRUE(json["ape"][key].is_number()) << key;
    EXPECT_TRUE(json["rpe"][key].is_number()) << key;
  }
  EXPECT_NEAR(json["ape"]["rmse"].get<double>(), std::sqrt(5.5), 1e-12);
  EXPECT_EQ(json["ape"]["n"], 4);
  EXPECT_EQ(json["rpe"]["n"], 2);
  EXPECT_EQ(json["rpe_delta_m"], 1.0);
  EXPECT_EQ(json["rpe_pairs_from"], "reference");
  EXPECT_EQ(json["alignment"]["method"], "none");
  EXPECT_EQ(json["alignment"]["rotation"].size(), 9u);
  EXPECT_EQ(json["alignment"]["translation"].size(), 3u);
  EXPECT_EQ(json["association"]["pairs"], 4);
  EXPECT_TRUE(json["association"]["by_index"].is_boolean());
  EXPECT_NEAR(json["reference_path_length_m"].get<double>(), 3.0, 1e-12);
  EXPECT_EQ(json["dropped_duplicate_rows"]["reference"]["exact"], 0);
  EXPECT_EQ(json["dropped_duplicate_rows"]["estimate"]["conflicting"], 0);
  // Numbers survive the text round trip exactly; empty statistics are null, not NaN.
  EXPECT_EQ(json["ape"]["max"].get<double>(), r.ape.max);
  EXPECT_TRUE(Json::parse(ToJson(ErrorStatistics()).dump())["mean"].is_null());
}

TEST(RpeCsvTest, WritesOneRowPerPair) {
  const std::string dir = vikd::testing::TempDir("eval_rpe_csv");
  std::vector<RpePair> pairs(2);
  pairs[0].distance_m = 2.0;
  pairs[0].t_j_ns = 2 * kS;
  pairs[0].error_m = 0.25;
  pairs[1].distance_m = 4.5;
  pairs[1].t_j_ns = 1403636579763555527;
  pairs[1].error_m = 0.125;
  WriteRpeCsv(pairs, dir + "/rpe.csv");
  EXPECT_EQ(testing::ReadTextFile(dir + "/rpe.csv"),
            "#distance_m,t_s,error_m\n"
            "2,2.000000000,0.25\n"
            "4.5,1403636579.763555527,0.125\n");
  EXPECT_THAT([&] { WriteRpeCsv(pairs, dir + "/no/such/rpe.csv"); },
              ThrowsMessage<InputError>(HasSubstr("cannot open for writing")));
}

TEST(ReportTest, ListsTheStatisticsAndTheAlignment) {
  const Trajectory ref = MakeSpiral(300, 10 * kMs);
  const Trajectory est =
      TransformedCopy(ref, MakeSim3(Rz(0.3), Eigen::Vector3d(1, 2, 0), 1.1), 0, 2);
  EvaluationOptions options;
  options.alignment = AlignmentMethod::kSim3;
  options.rpe_delta_m = 2.0;
  const std::string report = FormatReport(Evaluate(ref, est, options), "gt.csv", "est.tum");
  EXPECT_THAT(report, HasSubstr("reference    gt.csv (300 poses)"));
  EXPECT_THAT(report, HasSubstr("sim3: rotation 17.189 deg"));
  EXPECT_THAT(report, HasSubstr("scale 0.909091"));
  EXPECT_THAT(report, HasSubstr("\nAPE           0.0000"));
  EXPECT_THAT(report, HasSubstr("\nRPE           0.0000"));
}

TEST(SharedDataTest, RecoversAKnownSimilarityOnTheEurocV102GroundTruth) {
  VIKD_REQUIRE_SHARED("data/euroc_v1_02/groundtruth.csv");
  const Trajectory gt =
      ReadEurocTrajectory(vikd::testing::SharedPath("data/euroc_v1_02/groundtruth.csv"));
  // An estimate at 20 Hz (every 10th pose of the 200 Hz ground truth), 1 ms late, in another
  // world frame and scale.
  const Sim3 truth = MakeSim3(
      Eigen::Quaterniond(Eigen::AngleAxisd(1.2, Eigen::Vector3d(0.2, 0.1, 1).normalized())),
      Eigen::Vector3d(4, -7, 1), 0.8);
  Trajectory est = ApplyAlignment(truth, gt);
  est.name = "est";
  Trajectory sub;
  sub.name = "est";
  for (size_t k = 0; k < est.size(); k += 10) {
    sub.poses.push_back(est.poses[k]);
    sub.poses.back().t_ns += 1 * kMs;
  }
  EvaluationOptions options;
  options.alignment = AlignmentMethod::kSim3;
  const EvaluationResult r = Evaluate(gt, sub, options);
  EXPECT_EQ(r.association.size(), sub.size());
  EXPECT_LT(r.ape.max, 1e-9);
  EXPECT_NEAR(r.alignment.s, 1.0 / 0.8, 1e-12);
  EXPECT_GE(r.rpe.n, 14u);  // ~76 m of path, Δ = 5 m
  EXPECT_LT(r.rpe.max, 1e-9);
}

}  // namespace
}  // namespace vikd::evaluation
