#include "vikd/core/pose_manifold.h"

#include <ceres/manifold_test_utils.h>
#include <gtest/gtest.h>

#include <random>

#include "vikd/core/so3.h"

namespace vikd {
namespace {

Eigen::Matrix<double, 7, 1> RandomPose(std::mt19937& rng, double angle) {
  std::normal_distribution<double> n(0.0, 1.0);
  Eigen::Matrix<double, 7, 1> x;
  x.head<3>() = Eigen::Vector3d(n(rng), n(rng), n(rng));
  const Eigen::Vector3d axis = Eigen::Vector3d(n(rng), n(rng), n(rng)).normalized();
  x.tail<4>() = so3::ExpQuat(Eigen::Vector3d(angle * axis)).coeffs();
  return x;
}

// SO(3) is double covered: Minus returns the shortest rotation, so Plus(x, Minus(y, x)) gives y
// or −y. The Ceres invariants compare stored coordinates, so y is taken in x's hemisphere
// (w of x⁻¹ ⊗ y ≥ 0), which is the same rotation.
Eigen::VectorXd SameHemisphere(const Eigen::VectorXd& x, Eigen::VectorXd y) {
  const int o = static_cast<int>(x.size()) - 4;
  const Eigen::Quaterniond qx(Eigen::Vector4d(x.tail<4>())), qy(Eigen::Vector4d(y.tail<4>()));
  if ((qx.conjugate() * qy).w() < 0) y.segment<4>(o) *= -1.0;
  return y;
}

TEST(PoseManifold, CeresInvariantsHold) {
  using namespace ceres;  // NOLINT: the Ceres macro names its helpers unqualified.
  std::mt19937 rng(7);
  PoseManifold manifold;
  std::normal_distribution<double> n(0.0, 1.0);
  for (double angle : {0.0, 0.4, 2.0, 3.1}) {
    for (int k = 0; k < 5; ++k) {
      const Eigen::VectorXd x = RandomPose(rng, angle);
      const Eigen::VectorXd y = SameHemisphere(x, RandomPose(rng, angle));
      Eigen::VectorXd delta(6);
      for (int i = 0; i < 6; ++i) delta[i] = 0.5 * n(rng);
      EXPECT_THAT_MANIFOLD_INVARIANTS_HOLD(manifold, x, delta, y, 1e-9);
    }
  }
}

TEST(PoseManifold, RightQuaternionInvariantsHold) {
  using namespace ceres;  // NOLINT
  std::mt19937 rng(8);
  RightQuaternionManifold manifold;
  for (int k = 0; k < 10; ++k) {
    const Eigen::VectorXd x = RandomPose(rng, 1.0 + 0.2 * k).tail<4>();
    const Eigen::VectorXd y = SameHemisphere(x, RandomPose(rng, 0.3 * k).tail<4>());
    const Eigen::VectorXd delta = Eigen::Vector3d(0.1 * k, -0.2, 0.05);
    EXPECT_THAT_MANIFOLD_INVARIANTS_HOLD(manifold, x, delta, y, 1e-9);
  }
}

TEST(PoseManifold, MinusIsShortestRotation) {
  PoseManifold manifold;
  const double x[7] = {0, 0, 0, 0, 0, 0, 1};
  const double y[7] = {0, 0, 0, 0, 0, -std::sin(0.25), -std::cos(0.25)};  // −q of Rz(0.5)
  double d[6];
  ASSERT_TRUE(manifold.Minus(y, x, d));
  EXPECT_NEAR(d[5], 0.5, 1e-15);
}

TEST(PoseManifold, PlusIsRightPerturbationFullAngle) {
  PoseManifold manifold;
  const double x[7] = {1, 2, 3, 0, 0, std::sin(0.25), std::cos(0.25)};  // Rz(0.5)
  const double delta[6] = {0.1, 0.2, 0.3, 0.4, 0, 0};
  double y[7];
  ASSERT_TRUE(manifold.Plus(x, delta, y));
  EXPECT_DOUBLE_EQ(y[0], 1.1);
  EXPECT_DOUBLE_EQ(y[1], 2.2);
  EXPECT_DOUBLE_EQ(y[2], 3.3);
  const Eigen::Matrix3d expected =
      so3::Rz(0.5) * Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitX()).toRotationMatrix();
  const Eigen::Matrix3d got = Eigen::Map<const Eigen::Quaterniond>(y + 3).toRotationMatrix();
  EXPECT_LT((got - expected).norm(), 1e-14);
}

TEST(PoseManifold, MinusJacobianAtMatchesNumeric) {
  std::mt19937 rng(9);
  for (int k = 0; k < 10; ++k) {
    const Eigen::Matrix<double, 7, 1> x = RandomPose(rng, 2.5);
    const Eigen::Matrix<double, 7, 1> y = RandomPose(rng, 1.0);
    Eigen::Matrix<double, 6, 7, Eigen::RowMajor> J;
    ASSERT_TRUE(PoseManifold::MinusJacobianAt(y.data(), x.data(), J.data()));
    PoseManifold m;
    Eigen::Matrix<double, 6, 7> Jnum;
    const double h = 1e-7;
    for (int i = 0; i < 7; ++i) {
      Eigen::Matrix<double, 7, 1> yp = y, ym = y;
      yp[i] += h;
      ym[i] -= h;
      Eigen::Matrix<double, 6, 1> rp, rm;
      m.Minus(yp.data(), x.data(), rp.data());
      m.Minus(ym.data(), x.data(), rm.data());
      Jnum.col(i) = (rp - rm) / (2 * h);
    }
    EXPECT_LT((J - Jnum).norm(), 1e-6) << "k " << k;
  }
}

TEST(QuaternionJacobians, RotateAndLogMatchNumeric) {
  std::mt19937 rng(10);
  for (int k = 0; k < 10; ++k) {
    const Eigen::Quaterniond q(Eigen::Vector4d(RandomPose(rng, 0.3 * k).tail<4>()));
    const Eigen::Vector3d v(0.3, -1.2, 2.0);
    const Eigen::Matrix<double, 3, 4> J = RotateJacobian(q, v);
    const Eigen::Matrix<double, 3, 4> JL = LogQuatJacobian(q);
    Eigen::Matrix<double, 3, 4> Jnum, JLnum;
    const double h = 1e-7;
    for (int i = 0; i < 4; ++i) {
      Eigen::Quaterniond qp = q, qm = q;
      qp.coeffs()[i] += h;
      qm.coeffs()[i] -= h;
      auto rot = [&](const Eigen::Quaterniond& a) {
        const Eigen::Vector3d u = a.vec();
        return Eigen::Vector3d(v + 2 * a.w() * u.cross(v) + 2 * u.cross(u.cross(v)));
      };
      Jnum.col(i) = (rot(qp) - rot(qm)) / (2 * h);
      JLnum.col(i) = (so3::LogQuat(qp) - so3::LogQuat(qm)) / (2 * h);
    }
    EXPECT_LT((J - Jnum).norm(), 1e-6);
    EXPECT_LT((JL - JLnum).norm(), 1e-6) << "k " << k;
  }
}

TEST(QuaternionJacobians, ProductMatrices) {
  const Eigen::Quaterniond a = so3::ExpQuat(Eigen::Vector3d(0.1, 0.5, -0.3));
  const Eigen::Quaterniond b = so3::ExpQuat(Eigen::Vector3d(-1.1, 0.2, 0.7));
  const Eigen::Vector4d ab = (a * b).coeffs();
  EXPECT_LT((QuatLeftMatrix(a) * b.coeffs() - ab).norm(), 1e-15);
  EXPECT_LT((QuatRightMatrix(b) * a.coeffs() - ab).norm(), 1e-15);
}

}  // namespace
}  // namespace vikd
