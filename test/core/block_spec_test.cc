#include "vikd/core/block_spec.h"

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <string>

namespace vikd {
namespace {

Eigen::Matrix<double, 7, 1> SomePose() {
  const Eigen::Quaterniond q =
      Eigen::AngleAxisd(0.7, Eigen::Vector3d(0.3, -0.5, 0.8).normalized()) *
      Eigen::Quaterniond::Identity();
  Eigen::Matrix<double, 7, 1> x;
  x << 1.0, -2.0, 0.5, q.x(), q.y(), q.z(), q.w();
  return x;
}

TEST(BlockSpec, ValidityOfSizes) {
  std::string why;
  EXPECT_TRUE(BlockSpec::Pose().IsValid(&why));
  EXPECT_TRUE(BlockSpec::Euclidean(3).IsValid(&why));
  EXPECT_FALSE((BlockSpec{7, 7, BlockManifold::kPose}).IsValid(&why));
  EXPECT_NE(why.find("pose"), std::string::npos);
  EXPECT_FALSE((BlockSpec{3, 2, BlockManifold::kEuclidean}).IsValid(&why));
  EXPECT_FALSE(BlockSpec::Euclidean(0).IsValid(&why));
}

TEST(BlockSpec, MinusInvertsPlus) {
  const Eigen::Matrix<double, 7, 1> x = SomePose();
  const Eigen::Matrix<double, 6, 1> delta =
      (Eigen::Matrix<double, 6, 1>() << 0.1, -0.2, 0.05, 0.02, -0.03, 0.04).finished();
  Eigen::Matrix<double, 7, 1> y;
  Eigen::Matrix<double, 6, 1> back;
  const BlockSpec pose = BlockSpec::Pose();
  ASSERT_TRUE(pose.Plus(x.data(), delta.data(), y.data()));
  ASSERT_TRUE(pose.Minus(y.data(), x.data(), back.data()));
  EXPECT_LT((back - delta).norm(), 1e-12);

  const BlockSpec e = BlockSpec::Euclidean(3);
  const Eigen::Vector3d a(1, 2, 3), d(0.5, -1, 2);
  Eigen::Vector3d b, d_back;
  Eigen::Matrix3d J;
  ASSERT_TRUE(e.Plus(a.data(), d.data(), b.data()));
  EXPECT_EQ(b, Eigen::Vector3d(1.5, 1, 5));
  ASSERT_TRUE(e.Minus(b.data(), a.data(), d_back.data(), J.data()));
  EXPECT_EQ(d_back, d);
  EXPECT_EQ(J, Eigen::Matrix3d::Identity());
}

// ∂(y ⊟ x)/∂y against central differences in the stored coordinates of y.
TEST(BlockSpec, MinusJacobianMatchesNumeric) {
  const BlockSpec pose = BlockSpec::Pose();
  const Eigen::Matrix<double, 7, 1> x = SomePose();
  const Eigen::Matrix<double, 6, 1> delta =
      (Eigen::Matrix<double, 6, 1>() << 0.3, 0.1, -0.2, 0.2, 0.1, -0.3).finished();
  Eigen::Matrix<double, 7, 1> y;
  ASSERT_TRUE(pose.Plus(x.data(), delta.data(), y.data()));
  Eigen::Matrix<double, 6, 7, Eigen::RowMajor> J;
  Eigen::Matrix<double, 6, 1> r;
  ASSERT_TRUE(pose.Minus(y.data(), x.data(), r.data(), J.data()));
  const double h = 1e-6;
  for (int c = 0; c < 7; ++c) {
    Eigen::Matrix<double, 7, 1> yp = y, ym = y;
    yp[c] += h;
    ym[c] -= h;
    Eigen::Matrix<double, 6, 1> rp, rm;
    ASSERT_TRUE(pose.Minus(yp.data(), x.data(), rp.data()));
    ASSERT_TRUE(pose.Minus(ym.data(), x.data(), rm.data()));
    EXPECT_LT(((rp - rm) / (2 * h) - J.col(c)).norm(), 1e-6) << "column " << c;
  }
}

// J_t = J_a · ∂(x ⊞ δ)/∂δ: for f(x) = x itself (J_a = I₇) it is the Plus Jacobian, checked
// against central differences of Plus.
TEST(BlockSpec, TangentJacobianIsThePlusJacobian) {
  const BlockSpec pose = BlockSpec::Pose();
  const Eigen::Matrix<double, 7, 1> x = SomePose();
  const Eigen::Matrix<double, 7, 7, Eigen::RowMajor> Ja =
      Eigen::Matrix<double, 7, 7, Eigen::RowMajor>::Identity();
  Eigen::Matrix<double, 7, 6, Eigen::RowMajor> Jt;
  ASSERT_TRUE(pose.TangentJacobian(x.data(), Ja.data(), 7, Jt.data()));
  const double h = 1e-6;
  for (int c = 0; c < 6; ++c) {
    Eigen::Matrix<double, 6, 1> d = Eigen::Matrix<double, 6, 1>::Zero();
    Eigen::Matrix<double, 7, 1> xp, xm;
    d[c] = h;
    ASSERT_TRUE(pose.Plus(x.data(), d.data(), xp.data()));
    d[c] = -h;
    ASSERT_TRUE(pose.Plus(x.data(), d.data(), xm.data()));
    EXPECT_LT(((xp - xm) / (2 * h) - Jt.col(c)).norm(), 1e-8) << "column " << c;
  }
  const BlockSpec e = BlockSpec::Euclidean(2);
  const double Je[4] = {1, 2, 3, 4};
  double Jte[4];
  ASSERT_TRUE(e.TangentJacobian(nullptr, Je, 2, Jte));
  for (int i = 0; i < 4; ++i) EXPECT_EQ(Jte[i], Je[i]);
}

}  // namespace
}  // namespace vikd
