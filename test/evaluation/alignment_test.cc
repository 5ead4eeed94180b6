// Alignment: known transforms are recovered exactly; degenerate geometry is rejected.
#include "vikd/evaluation/alignment.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <random>

#include "evaluation_test_util.h"

namespace vikd::evaluation {
namespace {

using ::testing::HasSubstr;
using testing::Rz;

constexpr double kHalfPi = 1.5707963267948966;

std::vector<Eigen::Vector3d> RandomPoints(size_t n, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> xy(-10.0, 10.0);
  std::uniform_real_distribution<double> z(-1.0, 1.0);
  std::vector<Eigen::Vector3d> points;
  for (size_t k = 0; k < n; ++k) points.emplace_back(xy(rng), xy(rng), z(rng));
  return points;
}

std::vector<Eigen::Vector3d> Transform(const Sim3& S, const std::vector<Eigen::Vector3d>& x) {
  std::vector<Eigen::Vector3d> y;
  for (const Eigen::Vector3d& p : x) y.push_back(S * p);
  return y;
}

Sim3 MakeSim3(const Eigen::Matrix3d& R, const Eigen::Vector3d& t, double s) {
  Sim3 S;
  S.R = R;
  S.t = t;
  S.s = s;
  return S;
}

Eigen::Matrix3d SomeRotation() {
  return Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
}

TEST(UmeyamaTest, Se3RecoversAKnownRigidTransform) {
  const std::vector<Eigen::Vector3d> x = RandomPoints(20, 1);
  const Sim3 truth = MakeSim3(SomeRotation(), Eigen::Vector3d(1, -2, 3), 1.0);
  Sim3 S;
  std::string why;
  ASSERT_TRUE(UmeyamaAlignment(x, Transform(truth, x), false, &S, &why)) << why;
  EXPECT_TRUE(S.R.isApprox(truth.R, 1e-12));
  EXPECT_TRUE(S.t.isApprox(truth.t, 1e-12));
  EXPECT_EQ(S.s, 1.0);
  EXPECT_NEAR(S.R.determinant(), 1.0, 1e-12);
}

TEST(UmeyamaTest, Sim3RecoversAKnownSimilarity) {
  const std::vector<Eigen::Vector3d> x = RandomPoints(20, 2);
  const Sim3 truth = MakeSim3(SomeRotation(), Eigen::Vector3d(-4, 0.5, 2), 2.5);
  Sim3 S;
  std::string why;
  ASSERT_TRUE(UmeyamaAlignment(x, Transform(truth, x), true, &S, &why)) << why;
  EXPECT_NEAR(S.s, 2.5, 1e-12);
  EXPECT_TRUE(S.R.isApprox(truth.R, 1e-12));
  EXPECT_TRUE(S.t.isApprox(truth.t, 1e-12));
}

TEST(UmeyamaTest, Se3DoesNotCorrectScale) {
  const std::vector<Eigen::Vector3d> x = RandomPoints(20, 3);
  const std::vector<Eigen::Vector3d> y =
      Transform(MakeSim3(Eigen::Matrix3d::Identity(), Eigen::Vector3d::Zero(), 2.0), x);
  Sim3 S;
  ASSERT_TRUE(UmeyamaAlignment(x, y, false, &S, nullptr));
  EXPECT_EQ(S.s, 1.0);
  EXPECT_TRUE(S.R.isApprox(Eigen::Matrix3d::Identity(), 1e-12));  // best rotation is identity
  EXPECT_GT((S * x[0] - y[0]).norm(), 0.1);
}

TEST(UmeyamaTest, AMirroredPointSetGivesARotationNotAReflection) {
  std::vector<Eigen::Vector3d> x = RandomPoints(20, 4);
  std::vector<Eigen::Vector3d> y = x;
  for (Eigen::Vector3d& p : y) p.x() = -p.x();
  Sim3 S;
  ASSERT_TRUE(UmeyamaAlignment(x, y, true, &S, nullptr));
  EXPECT_NEAR(S.R.determinant(), 1.0, 1e-12);
  EXPECT_TRUE((S.R * S.R.transpose()).isApprox(Eigen::Matrix3d::Identity(), 1e-12));
}

TEST(UmeyamaTest, DegenerateGeometryIsRejectedWithAReason) {
  Sim3 S;
  std::string why;
  // Collinear: the rotation about the line is free.
  std::vector<Eigen::Vector3d> line;
  for (int k = 0; k < 10; ++k)
    line.push_back(Eigen::Vector3d(1, 2, 3) * k + Eigen::Vector3d(5, 0, 0));
  EXPECT_FALSE(UmeyamaAlignment(line, line, false, &S, &why));
  EXPECT_THAT(why, HasSubstr("collinear"));
  EXPECT_THAT(why, HasSubstr("--align=origin"));
  EXPECT_FALSE(UmeyamaAlignment(line, line, true, &S, &why));
  // All equal.
  const std::vector<Eigen::Vector3d> same(5, Eigen::Vector3d(1, 1, 1));
  EXPECT_FALSE(UmeyamaAlignment(same, same, false, &S, &why));
  EXPECT_THAT(why, HasSubstr("degenerate"));
  // Too few points.
  const std::vector<Eigen::Vector3d> two = {Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(1, 0, 0)};
  EXPECT_FALSE(UmeyamaAlignment(two, two, false, &S, &why));
  EXPECT_THAT(why, HasSubstr("at least 3 associated positions, got 2"));
  // Different sizes.
  EXPECT_FALSE(UmeyamaAlignment(line, two, false, &S, &why));
}

TEST(UmeyamaTest, ANearlyStraightWalkIsNotDegenerate) {
  // 20 m straight with 1 cm lateral sway: well conditioned enough to align exactly.
  std::vector<Eigen::Vector3d> x;
  for (int k = 0; k < 200; ++k) {
    x.emplace_back(0.1 * k, 0.01 * std::sin(0.5 * k), 0.005 * std::cos(0.3 * k));
  }
  const Sim3 truth = MakeSim3(SomeRotation(), Eigen::Vector3d(3, 2, 1), 1.0);
  Sim3 S;
  std::string why;
  ASSERT_TRUE(UmeyamaAlignment(x, Transform(truth, x), false, &S, &why)) << why;
  EXPECT_TRUE(S.R.isApprox(truth.R, 1e-9));
}

TEST(Sim3Test, AppliesScaleToPositionsThenTheRigidTransform) {
  // S = (R = Rz(90°), t = (1, 0, 0), s = 2); P = (p = (1, 0, 0), q = identity).
  const Sim3 S = MakeSim3(Rz(kHalfPi).toRotationMatrix(), Eigen::Vector3d(1, 0, 0), 2.0);
  StampedPose P;
  P.t_ns = 42;
  P.p = Eigen::Vector3d(1, 0, 0);
  const StampedPose out = S.Apply(P);
  EXPECT_EQ(out.t_ns, 42);
  EXPECT_TRUE(out.p.isApprox(Eigen::Vector3d(1, 2, 0), 1e-15));  // 2·Rz(90°)(1,0,0) + (1,0,0)
  EXPECT_NEAR(out.q.angularDistance(Rz(kHalfPi)), 0.0, 1e-15);
  Eigen::Matrix4d M = Eigen::Matrix4d::Identity();
  M.topLeftCorner<3, 3>() << 0, -2, 0, 2, 0, 0, 0, 0, 2;
  M(0, 3) = 1;
  EXPECT_TRUE(S.Matrix().isApprox(M, 1e-15));
}

TEST(PosYawTest, RecoversAKnownYawAndTranslation) {
  const std::vector<Eigen::Vector3d> x = RandomPoints(20, 5);
  const Sim3 truth = MakeSim3(Rz(1.1).toRotationMatrix(), Eigen::Vector3d(2, -3, 0.4), 1.0);
  Sim3 S;
  std::string why;
  ASSERT_TRUE(PosYawAlignment(x, Transform(truth, x), &S, &why)) << why;
  EXPECT_TRUE(S.R.isApprox(truth.R, 1e-12));
  EXPECT_TRUE(S.t.isApprox(truth.t, 1e-12));
  EXPECT_EQ(S.s, 1.0);
}

TEST(PosYawTest, HandComputedTwoPointCase) {
  // x: (0,0,0) → (1,0,0); y: (5,5,1) → (5,6,1). Yaw 90°, t = ȳ − Rz(90°)x̄ = (5,5,1).
  const std::vector<Eigen::Vector3d> x = {Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(1, 0, 0)};
  const std::vector<Eigen::Vector3d> y = {Eigen::Vector3d(5, 5, 1), Eigen::Vector3d(5, 6, 1)};
  Sim3 S;
  ASSERT_TRUE(PosYawAlignment(x, y, &S, nullptr));
  EXPECT_TRUE(S.R.isApprox(Rz(kHalfPi).toRotationMatrix(), 1e-15));
  EXPECT_TRUE(S.t.isApprox(Eigen::Vector3d(5, 5, 1), 1e-15));
}

TEST(PosYawTest, NeverRotatesAboutAHorizontalAxis) {
  // y = Rx(90°)·x: se3 finds the roll; posyaw may only yaw, and its least-squares yaw is 0 here
  // (A = Σ a_x b_x + a_y b_y = 2, B = 0).
  const std::vector<Eigen::Vector3d> x = {Eigen::Vector3d(1, 0, 0), Eigen::Vector3d(-1, 0, 0),
                                          Eigen::Vector3d(0, 1, 0), Eigen::Vector3d(0, -1, 0)};
  const Eigen::Matrix3d Rx =
      Eigen::AngleAxisd(kHalfPi, Eigen::Vector3d::UnitX()).toRotationMatrix();
  std::vector<Eigen::Vector3d> y;
  for (const auto& p : x) y.push_back(Rx * p);
  Sim3 S;
  ASSERT_TRUE(PosYawAlignment(x, y, &S, nullptr));
  EXPECT_TRUE(S.R.isApprox(Eigen::Matrix3d::Identity(), 1e-15));
  EXPECT_TRUE(S.t.isZero(1e-15));
  ASSERT_TRUE(UmeyamaAlignment(x, y, false, &S, nullptr));
  EXPECT_TRUE(S.R.isApprox(Rx, 1e-12));
}

TEST(PosYawTest, DegenerateGeometryIsRejected) {
  Sim3 S;
  std::string why;
  const std::vector<Eigen::Vector3d> vertical = {Eigen::Vector3d(1, 1, 0), Eigen::Vector3d(1, 1, 1),
                                                 Eigen::Vector3d(1, 1, 2)};
  EXPECT_FALSE(PosYawAlignment(vertical, vertical, &S, &why));
  EXPECT_THAT(why, HasSubstr("no horizontal extent"));
  const std::vector<Eigen::Vector3d> one = {Eigen::Vector3d(1, 1, 0)};
  EXPECT_FALSE(PosYawAlignment(one, one, &S, &why));
  EXPECT_THAT(why, HasSubstr("at least 2"));
}

TEST(OriginAlignmentTest, MovesTheFirstEstimatedPoseOntoTheFirstReferencePose) {
  StampedPose Q0;
  Q0.p = Eigen::Vector3d(1, 2, 3);
  Q0.q = Rz(0.5);
  StampedPose P0;
  P0.p = Eigen::Vector3d(-1, 0, 0);
  P0.q = Eigen::Quaterniond(Eigen::AngleAxisd(0.2, Eigen::Vector3d::UnitX()));
  const Sim3 S = OriginAlignment(Q0, P0);
  // T = Q0·P0⁻¹.
  const Eigen::Isometry3d T = Q0.T() * P0.T().inverse();
  EXPECT_TRUE(S.R.isApprox(T.linear(), 1e-15));
  EXPECT_TRUE(S.t.isApprox(T.translation(), 1e-15));
  const StampedPose aligned0 = S.Apply(P0);
  EXPECT_TRUE(aligned0.p.isApprox(Q0.p, 1e-15));
  EXPECT_NEAR(aligned0.q.angularDistance(Q0.q), 0.0, 1e-12);
  // A later pose keeps its motion relative to the first: S·(P0·Δ) = Q0·Δ.
  Eigen::Isometry3d delta = Eigen::Isometry3d::Identity();
  delta.linear() = Rz(0.3).toRotationMatrix();
  delta.translation() = Eigen::Vector3d(2, 0, 0.5);
  const StampedPose P1 = StampedPose::FromIsometry(1, P0.T() * delta);
  const StampedPose aligned1 = S.Apply(P1);
  const Eigen::Isometry3d expected = Q0.T() * delta;
  EXPECT_TRUE(aligned1.p.isApprox(expected.translation(), 1e-12));
}

TEST(ComputeAlignmentTest, DispatchesOnTheMethod) {
  std::vector<StampedPose> ref;
  std::vector<StampedPose> est;
  const std::vector<Eigen::Vector3d> x = RandomPoints(10, 6);
  const Sim3 truth = MakeSim3(Rz(0.4).toRotationMatrix(), Eigen::Vector3d(1, 1, 0), 1.0);
  for (const auto& p : x) {
    StampedPose e;
    e.p = p;
    est.push_back(e);
    ref.push_back(truth.Apply(e));
  }
  for (AlignmentMethod m : {AlignmentMethod::kSe3, AlignmentMethod::kSim3, AlignmentMethod::kPosYaw,
                            AlignmentMethod::kOrigin}) {
    Sim3 S;
    std::string why;
    ASSERT_TRUE(ComputeAlignment(m, ref, est, &S, &why)) << ToString(m) << ": " << why;
    EXPECT_TRUE(S.R.isApprox(truth.R, 1e-12)) << ToString(m);
    EXPECT_TRUE(S.t.isApprox(truth.t, 1e-12)) << ToString(m);
    EXPECT_NEAR(S.s, 1.0, 1e-12) << ToString(m);
  }
  Sim3 S = truth;
  ASSERT_TRUE(ComputeAlignment(AlignmentMethod::kNone, ref, est, &S, nullptr));
  EXPECT_TRUE(S.R.isIdentity() && S.t.isZero() && S.s == 1.0);
  std::string why;
  EXPECT_FALSE(ComputeAlignment(AlignmentMethod::kSe3, ref, {}, &S, &why));
  EXPECT_FALSE(ComputeAlignment(AlignmentMethod::kNone, {}, {}, &S, &why));
}

TEST(AlignmentMethodTest, NamesRoundTrip) {
  for (AlignmentMethod m : {AlignmentMethod::kSe3, AlignmentMethod::kSim3, AlignmentMethod::kPosYaw,
                            AlignmentMethod::kOrigin, AlignmentMethod::kNone}) {
    AlignmentMethod parsed = AlignmentMethod::kNone;
    ASSERT_TRUE(ParseAlignmentMethod(ToString(m), &parsed));
    EXPECT_EQ(parsed, m);
  }
  AlignmentMethod parsed;
  EXPECT_FALSE(ParseAlignmentMethod("SE3", &parsed));
  EXPECT_FALSE(ParseAlignmentMethod("4dof", &parsed));
}

TEST(ApplyAlignmentTest, KeepsNameTimestampsAndSize) {
  Trajectory t = testing::MakeSpiral(5, 1000);
  t.name = "x.tum";
  const Sim3 S = MakeSim3(Rz(0.2).toRotationMatrix(), Eigen::Vector3d(1, 0, 0), 1.0);
  const Trajectory out = ApplyAlignment(S, t);
  EXPECT_EQ(out.name, "x.tum");
  ASSERT_EQ(out.size(), 5u);
  for (size_t k = 0; k < 5; ++k) {
    EXPECT_EQ(out.poses[k].t_ns, t.poses[k].t_ns);
    EXPECT_TRUE(out.poses[k].p.isApprox(S * t.poses[k].p, 1e-15));
  }
}

}  // namespace
}  // namespace vikd::evaluation
