#include "vikd/core/so3.h"

#include <gtest/gtest.h>

#include <random>

namespace vikd {
namespace {

using so3::Exp;
using so3::Log;

Eigen::Vector3d RandomAxis(std::mt19937& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  return Eigen::Vector3d(n(rng), n(rng), n(rng)).normalized();
}

TEST(So3, ExpLogRoundTripOverAllAngles) {
  std::mt19937 rng(1);
  for (double angle : {0.0, 1e-12, 1e-9, 1e-6, 1e-3, 0.5, 1.0, 2.0, 3.0, M_PI - 1e-6}) {
    for (int k = 0; k < 20; ++k) {
      const Eigen::Vector3d phi = angle * RandomAxis(rng);
      const Eigen::Vector3d back = Log(Exp(phi));
      EXPECT_LT((back - phi).norm(), 1e-9 * std::max(1.0, 1.0 / (M_PI - angle + 1e-3)))
          << "angle " << angle;
      EXPECT_NEAR((Exp(phi) * Exp(phi).transpose() - Eigen::Matrix3d::Identity()).norm(), 0, 1e-14);
    }
  }
}

TEST(So3, LogNearPiGivesAngleNearPi) {
  const Eigen::Vector3d axis = Eigen::Vector3d(1, 2, -0.5).normalized();
  for (double eps : {1e-3, 1e-6, 1e-9}) {
    const Eigen::Matrix3d R = Exp(Eigen::Vector3d((M_PI - eps) * axis));
    const Eigen::Vector3d phi = Log(R);
    EXPECT_NEAR(phi.norm(), M_PI - eps, 1e-7);
    EXPECT_LT((Exp(phi) - R).norm(), 1e-9);
  }
  // Exactly π: either sign of the axis is a valid logarithm.
  const Eigen::Matrix3d R_pi = Exp(Eigen::Vector3d(M_PI * axis));
  const Eigen::Vector3d phi = Log(R_pi);
  EXPECT_NEAR(phi.norm(), M_PI, 1e-9);
  EXPECT_LT((Exp(phi) - R_pi).norm(), 1e-9);
}

TEST(So3, TinyAnglesMatchFirstOrder) {
  const Eigen::Vector3d phi(1e-10, -2e-10, 3e-10);
  const Eigen::Matrix3d R = Exp(phi);
  EXPECT_LT((R - (Eigen::Matrix3d::Identity() + so3::Skew(phi))).norm(), 1e-19);
  EXPECT_LT((Log(R) - phi).norm(), 1e-20);
}

TEST(So3, RightJacobianMatchesNumeric) {
  std::mt19937 rng(2);
  for (double angle : {0.0, 1e-7, 0.3, 1.5, 3.0}) {
    const Eigen::Vector3d phi = angle * RandomAxis(rng);
    const Eigen::Matrix3d Jr = so3::RightJacobian(phi);
    Eigen::Matrix3d Jnum;
    const double h = 1e-6;
    for (int i = 0; i < 3; ++i) {
      Eigen::Vector3d d = Eigen::Vector3d::Zero();
      d[i] = h;
      // Exp(φ + d) = Exp(φ) Exp(Jr d)  =>  Jr d = Log(Exp(φ)ᵀ Exp(φ + d)).
      const Eigen::Vector3d plus =
          Log(Eigen::Matrix3d(Exp(phi).transpose() * Exp(Eigen::Vector3d(phi + d))));
      const Eigen::Vector3d minus =
          Log(Eigen::Matrix3d(Exp(phi).transpose() * Exp(Eigen::Vector3d(phi - d))));
      Jnum.col(i) = (plus - minus) / (2 * h);
    }
    EXPECT_LT((Jr - Jnum).norm(), 1e-8) << "angle " << angle;
    EXPECT_LT((so3::RightJacobianInverse(phi) * Jr - Eigen::Matrix3d::Identity()).norm(), 1e-9);
  }
}

TEST(So3, YawOfZyxRotation) {
  for (double yaw : {-3.0, -1.0, 0.0, 0.7, 3.1}) {
    const Eigen::Matrix3d R = so3::Rz(yaw) *
                              Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitY()).toRotationMatrix() *
                              Eigen::AngleAxisd(-0.2, Eigen::Vector3d::UnitX()).toRotationMatrix();
    EXPECT_NEAR(so3::Yaw(R), yaw, 1e-12);
    const Eigen::Matrix3d H = so3::HeadingOf(R);
    EXPECT_NEAR((H - so3::Rz(yaw)).norm(), 0.0, 1e-12);
  }
}

TEST(So3, OrthonormalizeProjectsOntoSO3) {
  Eigen::Matrix3d M = Exp(Eigen::Vector3d(0.1, 0.2, 0.3));
  M(0, 1) += 1e-4;
  const Eigen::Matrix3d R = so3::Orthonormalize(M);
  EXPECT_NEAR((R * R.transpose() - Eigen::Matrix3d::Identity()).norm(), 0, 1e-14);
  EXPECT_NEAR(R.determinant(), 1.0, 1e-14);
  EXPECT_LT((R - M).norm(), 1e-4);
}

}  // namespace
}  // namespace vikd
