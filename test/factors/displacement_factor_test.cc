#include "vikd/factors/displacement_factor.h"

#include <ceres/ceres.h>
#include <ceres/gradient_checker.h>
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <memory>
#include <random>

#include "vikd/core/pose_manifold.h"
#include "vikd/core/so3.h"

namespace vikd {
namespace {

using Pose = Eigen::Matrix<double, 7, 1>;

Pose MakePose(const Eigen::Vector3d& p, const Eigen::Quaterniond& q) {
  Pose x;
  x.head<3>() = p;
  x.tail<4>() = q.normalized().coeffs();
  return x;
}

Pose RandomPose(std::mt19937& rng, double max_pitch) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const Eigen::Matrix3d R = so3::Rz(M_PI * u(rng)) *
                            so3::Exp(Eigen::Vector3d(0.0, max_pitch * u(rng), 0.0)) *
                            so3::Exp(Eigen::Vector3d(0.6 * u(rng), 0.0, 0.0));
  return MakePose(Eigen::Vector3d(3 * u(rng), 3 * u(rng), u(rng)), Eigen::Quaterniond(R));
}

bool Evaluate(const DisplacementFactor& f, const Pose& xi, const Pose& xj, Eigen::Vector3d* r,
              Eigen::Matrix<double, 3, 7, Eigen::RowMajor>* Ji = nullptr,
              Eigen::Matrix<double, 3, 7, Eigen::RowMajor>* Jj = nullptr) {
  const double* params[2] = {xi.data(), xj.data()};
  double* jac[2] = {Ji ? Ji->data() : nullptr, Jj ? Jj->data() : nullptr};
  return f.Evaluate(params, r->data(), (Ji || Jj) ? jac : nullptr);
}

// Jacobians against Ridders' differences through PoseManifold at seeded random states,
// including steep pitch (±80°) where dψ/dq is large. Some tangent entries are structurally zero:
// a right perturbation about the body x axis only changes the roll of R = Rz·Ry·Rx, so dψ/dθ_x ≡ 0.
// There the analytic value is ~1e-17 (round-off of J·PlusJacobian) and the numeric one ~1e-13,
// which Ceres' purely relative test (|a−b|/max(|a|,|b|)) reports as a 100 % error. The check
// below therefore uses Probe's Jacobians with a mixed tolerance |a−b| ≤ 1e-7·(1 + |b|); a wrong
// term is off by O(|J|).
TEST(DisplacementFactor, GradientCheckerWithPoseManifold) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  PoseManifold manifold;
  std::vector<const ceres::Manifold*> manifolds = {&manifold, &manifold};
  // Ridders' extrapolation from the default 1e-2 relative step stops early at some states
  // (errors ~1e-5 on the rotation columns); starting at 1e-4 converges, as in imu_factor_test.
  ceres::NumericDiffOptions numeric;
  numeric.ridders_relative_initial_step_size = 1e-4;
  for (int trial = 0; trial < 40; ++trial) {
    const double max_pitch = trial < 30 ? 0.5 : 1.4;
    const Pose xi = RandomPose(rng, max_pitch), xj = RandomPose(rng, max_pitch);
    const Eigen::Vector3d d_hat(u(rng), u(rng), 0.2 * u(rng));
    const Eigen::Vector3d log_sigma(-2.0 + u(rng), -2.0 + u(rng), -3.0 + u(rng));
    DisplacementFactor factor(d_hat, log_sigma);
    ceres::GradientChecker checker(&factor, &manifolds, numeric);
    ceres::GradientChecker::ProbeResults results;
    const double* params[2] = {xi.data(), xj.data()};
    checker.Probe(params, 1e-7, &results);
    ASSERT_TRUE(results.return_value) << "trial " << trial;
    ASSERT_EQ(results.local_jacobians.size(), 2u);
    for (int b = 0; b < 2; ++b) {
      const Eigen::MatrixXd& J = results.local_jacobians[b];
      const Eigen::MatrixXd& N = results.local_numeric_jacobians[b];
      ASSERT_EQ(J.rows(), 3);
      ASSERT_EQ(J.cols(), 6);
      const Eigen::MatrixXd err = (J - N).cwiseAbs();
      const Eigen::MatrixXd tol = 1e-7 * (1.0 + N.array().abs()).matrix();
      EXPECT_TRUE((err.array() <= tol.array()).all())
          << "trial " << trial << " block " << b << "\nanalytic\n"
          << J << "\nnumeric\n"
          << N << "\n"
          << results.error_log;
    }
    // The stored-coordinate Jacobian of pose_j's quaternion is exactly zero.
    EXPECT_EQ(results.jacobians[1].rightCols<4>().cwiseAbs().maxCoeff(), 0.0);
  }
}

// The Jacobian is w.r.t. the stored coordinates as such (the function is defined for any
// non-zero quaternion): central differences in the 7 ambient coordinates, off the unit sphere.
TEST(DisplacementFactor, AmbientJacobianOffTheUnitSphere) {
  std::mt19937 rng(12);
  for (int trial = 0; trial < 10; ++trial) {
    Pose xi = RandomPose(rng, 0.8), xj = RandomPose(rng, 0.8);
    xi.tail<4>() *= 1.7;
    DisplacementFactor factor(Eigen::Vector3d(0.3, -0.1, 0.05), Eigen::Vector3d(-1.0, -2.0, -3.0));
    Eigen::Vector3d r;
    Eigen::Matrix<double, 3, 7, Eigen::RowMajor> Ji, Jj;
    ASSERT_TRUE(Evaluate(factor, xi, xj, &r, &Ji, &Jj));
    for (int k = 0; k < 7; ++k) {
      const double h = 1e-6;
      Pose p = xi, m = xi;
      p[k] += h;
      m[k] -= h;
      Eigen::Vector3d rp, rm;
      ASSERT_TRUE(Evaluate(factor, p, xj, &rp));
      ASSERT_TRUE(Evaluate(factor, m, xj, &rm));
      EXPECT_LT((Ji.col(k) - (rp - rm) / (2 * h)).norm(), 1e-5 * (1 + Ji.col(k).norm())) << k;
      p = xj;
      m = xj;
      p[k] += h;
      m[k] -= h;
      ASSERT_TRUE(Evaluate(factor, xi, p, &rp));
      ASSERT_TRUE(Evaluate(factor, xi, m, &rm));
      EXPECT_LT((Jj.col(k) - (rp - rm) / (2 * h)).norm(), 1e-5 * (1 + Jj.col(k).norm())) << k;
    }
  }
}

// The TangentSparsity mask: pose_j's quaternion columns are exactly zero at every state.
TEST(DisplacementFactor, TangentMaskMatchesTheZeroJacobianColumns) {
  std::mt19937 rng(13);
  const DisplacementFactor factor(Eigen::Vector3d(0.3, -0.1, 0.05),
                                  Eigen::Vector3d(-1.0, -2.0, -3.0));
  EXPECT_EQ(factor.UsedTangentMask(0), AllTangentCoordinates(6));
  EXPECT_EQ(factor.UsedTangentMask(1), kPosePositionMask);
  for (int trial = 0; trial < 20; ++trial) {
    const Pose xi = RandomPose(rng, 1.2), xj = RandomPose(rng, 1.2);
    Eigen::Vector3d r;
    Eigen::Matrix<double, 3, 7, Eigen::RowMajor> Ji, Jj;
    ASSERT_TRUE(Evaluate(factor, xi, xj, &r, &Ji, &Jj));
    EXPECT_TRUE(Jj.rightCols<4>().isZero(0.0));
    EXPECT_FALSE(Jj.leftCols<3>().isZero(0.0));
    EXPECT_FALSE(Ji.rightCols<4>().isZero(0.0));
  }
}

// Ground truth: the measurement built from the true poses gives a zero residual, whatever the
// roll and pitch (only yaw enters H_i).
TEST(DisplacementFactor, ZeroResidualAtGroundTruth) {
  std::mt19937 rng(13);
  for (int trial = 0; trial < 20; ++trial) {
    const Pose xi = RandomPose(rng, 1.0), xj = RandomPose(rng, 1.0);
    const Eigen::Matrix3d R_i =
        Eigen::Quaterniond(Eigen::Vector4d(xi.tail<4>())).toRotationMatrix();
    const Eigen::Vector3d d = so3::HeadingOf(R_i).transpose() * (xj.head<3>() - xi.head<3>());
    DisplacementFactor factor(d, Eigen::Vector3d(-3.0, -3.0, -4.0));
    Eigen::Vector3d r;
    ASSERT_TRUE(Evaluate(factor, xi, xj, &r));
    EXPECT_LT(r.norm(), 1e-10);
  }
}

// Hand-computed case: yaw 90°, so H_iᵀ (0, 2, 0.5) = (2, 0, 0.5);
// r = diag(1/0.5, 1, 1/2) ((2, 0, 0.5) − (1.5, 0.1, 0.5)) = (1, −0.1, 0).
TEST(DisplacementFactor, KnownValue) {
  const Pose xi =
      MakePose(Eigen::Vector3d(1, 1, 1),
               Eigen::Quaterniond(so3::Rz(M_PI / 2) * so3::Exp(Eigen::Vector3d(0.3, 0.2, 0.0))));
  // Roll/pitch above change the yaw of R = Rz(90°)·Exp(...) slightly: use the exact yaw-only
  // orientation for the hand computation, and check the tilted one shares the same heading.
  const Pose xi_flat = MakePose(Eigen::Vector3d(1, 1, 1), Eigen::Quaterniond(so3::Rz(M_PI / 2)));
  const Pose xj = MakePose(Eigen::Vector3d(1, 3, 1.5), Eigen::Quaterniond::Identity());
  DisplacementMeasurement m;
  m.d = Eigen::Vector3d(1.5, 0.1, 0.5);
  m.log_sigma = Eigen::Vector3d(std::log(0.5), 0.0, std::log(2.0));
  DisplacementFactor factor(m);
  Eigen::Vector3d r;
  ASSERT_TRUE(Evaluate(factor, xi_flat, xj, &r));
  EXPECT_NEAR(r.x(), 1.0, 1e-12);
  EXPECT_NEAR(r.y(), -0.1, 1e-12);
  EXPECT_NEAR(r.z(), 0.0, 1e-12);
  // Rz(ψ)·Rx(φ) has yaw ψ exactly: roll alone does not change the heading.
  const Pose xi_roll =
      MakePose(Eigen::Vector3d(1, 1, 1),
               Eigen::Quaterniond(so3::Rz(M_PI / 2) * so3::Exp(Eigen::Vector3d(0.4, 0.0, 0.0))));
  ASSERT_TRUE(Evaluate(factor, xi_roll, xj, &r));
  EXPECT_NEAR(r.x(), 1.0, 1e-12);
  EXPECT_NEAR(r.y(), -0.1, 1e-12);
  ASSERT_TRUE(Evaluate(factor, xi, xj, &r));  // finite with roll and pitch
  EXPECT_TRUE(r.allFinite());
}

// The residual is whitened: Ceres' cost is ½‖r‖².
TEST(DisplacementFactor, WhiteningCostIsHalfSquaredNorm) {
  std::mt19937 rng(14);
  Pose xi = RandomPose(rng, 0.4), xj = RandomPose(rng, 0.4);
  const Eigen::Vector3d d_hat(0.4, -0.2, 0.1), log_sigma(-1.2, -2.3, -0.7);
  ceres::Problem::Options po;
  po.cost_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  po.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem problem(po);
  DisplacementFactor factor(d_hat, log_sigma);
  PoseManifold manifold;
  problem.AddResidualBlock(&factor, nullptr, xi.data(), xj.data());
  problem.SetManifold(xi.data(), &manifold);
  problem.SetManifold(xj.data(), &manifold);
  double cost = 0.0;
  ASSERT_TRUE(
      problem.Evaluate(ceres::Problem::EvaluateOptions(), &cost, nullptr, nullptr, nullptr));
  Eigen::Vector3d r;
  ASSERT_TRUE(Evaluate(factor, xi, xj, &r));
  EXPECT_NEAR(cost, 0.5 * r.squaredNorm(), 1e-12 * (1 + cost));
  // And r equals the hand-written whitening of the raw error.
  const Eigen::Matrix3d R_i = Eigen::Quaterniond(Eigen::Vector4d(xi.tail<4>())).toRotationMatrix();
  const Eigen::Vector3d e = so3::HeadingOf(R_i).transpose() * (xj.head<3>() - xi.head<3>()) - d_hat;
  EXPECT_LT((r - (-log_sigma).array().exp().matrix().cwiseProduct(e)).norm(), 1e-12);
}

// A small solve: node j's position is recovered from node i and the measurement.
TEST(DisplacementFactor, SolveRecoversPosition) {
  const Pose xi = MakePose(Eigen::Vector3d(0.5, -1, 0.2), Eigen::Quaterniond(so3::Rz(0.9)));
  const Eigen::Vector3d p_true(1.1, -0.3, 0.25);
  Pose xj = MakePose(Eigen::Vector3d(0, 0, 0), Eigen::Quaterniond::Identity());
  const Eigen::Vector3d d = so3::Rz(0.9).transpose() * (p_true - xi.head<3>());
  Pose xi_var = xi;
  ceres::Problem problem;
  problem.AddResidualBlock(new DisplacementFactor(d, Eigen::Vector3d(-2, -2, -2)), nullptr,
                           xi_var.data(), xj.data());
  problem.SetManifold(xi_var.data(), new PoseManifold);
  problem.SetManifold(xj.data(), new PoseManifold);
  problem.SetParameterBlockConstant(xi_var.data());
  ceres::Solver::Options so;
  so.max_num_iterations = 20;
  ceres::Solver::Summary summary;
  ceres::Solve(so, &problem, &summary);
  EXPECT_LT((xj.head<3>() - p_true).norm(), 1e-7) << summary.BriefReport();
}

TEST(DisplacementFactor, PitchGuardAndNonFiniteInputReturnFalse) {
  const Pose xj = MakePose(Eigen::Vector3d(1, 0, 0), Eigen::Quaterniond::Identity());
  DisplacementFactor factor(Eigen::Vector3d(1, 0, 0), Eigen::Vector3d(-2, -2, -2));
  Eigen::Vector3d r;
  Eigen::Matrix<double, 3, 7, Eigen::RowMajor> Ji, Jj;
  const Pose vertical =
      MakePose(Eigen::Vector3d::Zero(),
               Eigen::Quaterniond(so3::Rz(0.3) * so3::Exp(Eigen::Vector3d(0, M_PI / 2, 0))));
  EXPECT_FALSE(Evaluate(factor, vertical, xj, &r, &Ji, &Jj));
  EXPECT_FALSE(HeadingWellDefined(vertical.data() + 3));
  // 89° is still evaluated.
  const Pose steep =
      MakePose(Eigen::Vector3d::Zero(),
               Eigen::Quaterniond(so3::Exp(Eigen::Vector3d(0, 89.0 * M_PI / 180, 0))));
  EXPECT_TRUE(Evaluate(factor, steep, xj, &r, &Ji, &Jj));
  // A stricter guard (cos pitch < 0.05, ~87°) rejects it.
  DisplacementFactor strict(Eigen::Vector3d(1, 0, 0), Eigen::Vector3d(-2, -2, -2), 0.05);
  EXPECT_FALSE(Evaluate(strict, steep, xj, &r));
  Pose nan_pose = xj;
  nan_pose[1] = NAN;
  EXPECT_FALSE(Evaluate(factor, nan_pose, xj, &r));
  EXPECT_FALSE(Evaluate(factor, xj, nan_pose, &r));
  Pose zero_q = xj;
  zero_q.tail<4>().setZero();
  EXPECT_FALSE(Evaluate(factor, zero_q, xj, &r));
}

}  // namespace
}  // namespace vikd

namespace vikd {
namespace {

// Residual models: fixed heading and dropped axes. Central differences in the ambient coordinates
// at random states; with a fixed heading pose_i's quaternion columns are exactly zero, and a
// dropped axis has an exactly zero residual and Jacobian row.
TEST(DisplacementFactorModels, FixedHeadingAndAxisWeightJacobians) {
  std::mt19937 rng(21);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int trial = 0; trial < 20; ++trial) {
    const Pose xi = RandomPose(rng, 0.6), xj = RandomPose(rng, 0.6);
    DisplacementMeasurement m;
    m.d = Eigen::Vector3d(u(rng), u(rng), 0.1 * u(rng));
    m.log_sigma = Eigen::Vector3d(-2.0, -2.5, -3.0);
    DisplacementResidualModel model;
    model.fixed_heading = trial % 2 == 0;
    model.fixed_yaw = M_PI * u(rng);
    model.axis_weight = trial % 4 < 2 ? Eigen::Vector3d(1, 0, 1) : Eigen::Vector3d(1, 1, 1);
    const DisplacementFactor factor(m, model);
    Eigen::Vector3d r;
    Eigen::Matrix<double, 3, 7, Eigen::RowMajor> Ji, Jj;
    ASSERT_TRUE(Evaluate(factor, xi, xj, &r, &Ji, &Jj));
    for (int k = 0; k < 7; ++k) {
      const double h = 1e-6;
      for (int b = 0; b < 2; ++b) {
        Pose p = b == 0 ? xi : xj, q = p;
        p[k] += h;
        q[k] -= h;
        Eigen::Vector3d rp, rm;
        ASSERT_TRUE(b == 0 ? Evaluate(factor, p, xj, &rp) : Evaluate(factor, xi, p, &rp));
        ASSERT_TRUE(b == 0 ? Evaluate(factor, q, xj, &rm) : Evaluate(factor, xi, q, &rm));
        const Eigen::Vector3d J = b == 0 ? Ji.col(k) : Jj.col(k);
        EXPECT_LT((J - (rp - rm) / (2 * h)).norm(), 1e-5 * (1 + J.norm())) << trial << " " << k;
      }
    }
    if (model.fixed_heading) {
      EXPECT_TRUE(Ji.rightCols<4>().isZero(0.0));
      EXPECT_EQ(factor.UsedTangentMask(0), kPosePositionMask);
      // The residual is the heading-frame error in Rz(fixed_yaw).
      const Eigen::Vector3d e = (xj - xi).head<3>();
      const Eigen::Vector3d expected =
          model.axis_weight.cwiseProduct((so3::Rz(model.fixed_yaw).transpose() * e - m.d)
                                             .cwiseProduct((-m.log_sigma).array().exp().matrix()));
      EXPECT_LT((r - expected).norm(), 1e-12);
    } else {
      EXPECT_FALSE(Ji.rightCols<4>().isZero(0.0));
      EXPECT_EQ(factor.UsedTangentMask(0), AllTangentCoordinates(6));
    }
    if (model.axis_weight.y() == 0.0) {
      EXPECT_EQ(r.y(), 0.0);
      EXPECT_TRUE(Ji.row(1).isZero(0.0));
      EXPECT_TRUE(Jj.row(1).isZero(0.0));
    }
  }
}

// A non-finite fixed yaw is a numerical failure, not a NaN residual.
TEST(DisplacementFactorModels, NonFiniteFixedYawReturnsFalse) {
  DisplacementMeasurement m;
  m.log_sigma = Eigen::Vector3d(-2, -2, -2);
  DisplacementResidualModel model;
  model.fixed_heading = true;
  model.fixed_yaw = std::numeric_limits<double>::quiet_NaN();
  const DisplacementFactor factor(m, model);
  const Pose x = MakePose(Eigen::Vector3d::Zero(), Eigen::Quaterniond::Identity());
  Eigen::Vector3d r;
  EXPECT_FALSE(Evaluate(factor, x, x, &r));
}

}  // namespace
}  // namespace vikd
