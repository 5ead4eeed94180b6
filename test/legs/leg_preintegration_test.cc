#include "vikd/legs/leg_preintegration.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "synthetic_leg_motion.h"
#include "vikd/core/so3.h"

namespace vikd {
namespace {

using testing::BaseMotion;

Eigen::Isometry3d ImuExtrinsics() {
  Eigen::Isometry3d T_B_I = Eigen::Isometry3d::Identity();
  T_B_I.linear() =
      Eigen::AngleAxisd(-0.7, Eigen::Vector3d(0.2, 1.0, 0.3).normalized()).toRotationMatrix();
  T_B_I.translation() = Eigen::Vector3d(0.1, 0.02, -0.05);
  return T_B_I;
}

// Integrates the exact IMU velocity and rate of the synthetic motion over [t0, t1] in n steps.
LegOdometryPreintegration Integrate(const BaseMotion& motion, const Eigen::Isometry3d& T_B_I,
                                    double t0, double t1, int n,
                                    const Eigen::Vector3d& bias = Eigen::Vector3d::Zero()) {
  LegOdometryPreintegration pre;
  const double dt = (t1 - t0) / n;
  for (int k = 0; k < n; ++k) {
    const double t = t0 + k * dt;
    // Exact rotation over the step, expressed as a constant rate.
    const Eigen::Matrix3d R0 = testing::TrueImuRotation(motion, T_B_I, t);
    const Eigen::Matrix3d R1 = testing::TrueImuRotation(motion, T_B_I, t + dt);
    const Eigen::Vector3d omega = so3::Log(Eigen::Matrix3d(R0.transpose() * R1)) / dt;
    pre.Add(testing::TrueImuVelocityInImu(motion, T_B_I, t) + bias,
            1e-4 * Eigen::Matrix3d::Identity(), omega, dt);
  }
  return pre;
}

Eigen::Vector3d TrueDelta(const BaseMotion& motion, const Eigen::Isometry3d& T_B_I, double t0,
                          double t1) {
  return testing::TrueImuRotation(motion, T_B_I, t0).transpose() *
         (testing::TrueImuPosition(motion, T_B_I, t1) -
          testing::TrueImuPosition(motion, T_B_I, t0));
}

// The left-point sum converges to the true relative position at first order in Δt.
TEST(LegPreintegrationTest, ConvergesToTrueRelativePosition) {
  const BaseMotion motion;
  const Eigen::Isometry3d T_B_I = ImuExtrinsics();
  const double t0 = 0.2, t1 = 0.45;
  const Eigen::Vector3d d_true = TrueDelta(motion, T_B_I, t0, t1);
  ASSERT_GT(d_true.norm(), 0.05);
  double previous_error = 0.0;
  for (int n : {100, 200, 400}) {
    const LegOdometryPreintegration pre = Integrate(motion, T_B_I, t0, t1, n);
    const double error = (pre.delta_p() - d_true).norm();
    EXPECT_LT(error, 2e-3 * 100.0 / n) << "n " << n;
    if (previous_error > 0.0) {
      EXPECT_NEAR(previous_error / error, 2.0, 0.1);
    }
    previous_error = error;
    const Eigen::Matrix3d R_true = testing::TrueImuRotation(motion, T_B_I, t0).transpose() *
                                   testing::TrueImuRotation(motion, T_B_I, t1);
    EXPECT_LT(so3::Log(Eigen::Matrix3d(pre.delta_R().transpose() * R_true)).norm(), 1e-9);
    EXPECT_NEAR(pre.sum_dt(), t1 - t0, 1e-12);
    EXPECT_EQ(pre.num_samples(), n);
  }
}

// The model is exactly linear in b_v: DeltaP(b) equals re-integrating with v − b.
TEST(LegPreintegrationTest, VelocityBiasCorrectionIsExact) {
  const BaseMotion motion;
  const Eigen::Isometry3d T_B_I = ImuExtrinsics();
  const Eigen::Vector3d b(0.05, -0.03, 0.02);
  const LegOdometryPreintegration clean = Integrate(motion, T_B_I, 0.0, 0.3, 120);
  const LegOdometryPreintegration biased = Integrate(motion, T_B_I, 0.0, 0.3, 120, b);
  EXPECT_LT((biased.DeltaP(b) - clean.delta_p()).norm(), 1e-14);
  EXPECT_GT((biased.delta_p() - clean.delta_p()).norm(), 0.005);
  // ∂Δp/∂b_v = −Σ ΔR_ik Δt_k: approximately −Δt·I for small rotations, norm ≈ T.
  EXPECT_NEAR(biased.d_delta_p_d_bv().norm() / std::sqrt(3.0), 0.3, 0.01);
  // Linearizing at b̄_v ≠ 0 gives the same Δp(b) for any b.
  LegOdometryPreintegration at_b(b);
  LegOdometryPreintegration at_zero;
  std::mt19937 rng(3);
  std::normal_distribution<double> n01;
  for (int k = 0; k < 50; ++k) {
    const Eigen::Vector3d v(n01(rng), n01(rng), n01(rng)), w(n01(rng), n01(rng), n01(rng));
    at_b.Add(v, Eigen::Matrix3d::Identity() * 1e-4, w, 0.005);
    at_zero.Add(v, Eigen::Matrix3d::Identity() * 1e-4, w, 0.005);
  }
  const Eigen::Vector3d b_any(-0.2, 0.1, 0.3);
  EXPECT_LT((at_b.DeltaP(b_any) - at_zero.DeltaP(b_any)).norm(), 1e-13);
}

// The scale model is exact too: DeltaP(b, s) equals re-integrating with the horizontal velocity
// scaled by 1 + s, with and without a bias and at any linearization point.
TEST(LegPreintegrationTest, ScaleCorrectionIsExact) {
  std::mt19937 rng(4);
  std::normal_distribution<double> n01;
  const Eigen::Vector3d b_lin(0.02, -0.01, 0.03), b(0.05, 0.01, -0.02);
  const double scale = 0.06;
  LegOdometryPreintegration pre(b_lin), reference;
  for (int k = 0; k < 80; ++k) {
    const Eigen::Vector3d v(0.6 + 0.3 * n01(rng), 0.3 * n01(rng), 0.1 * n01(rng));
    const Eigen::Vector3d w(n01(rng), n01(rng), n01(rng));
    pre.Add(v, Eigen::Matrix3d::Identity() * 1e-4, w, 0.005);
    const Eigen::Vector3d v_true(v.x() * (1 + scale), v.y() * (1 + scale), v.z());
    reference.Add(v_true - b, Eigen::Matrix3d::Identity() * 1e-4, w, 0.005);
  }
  EXPECT_LT((pre.DeltaP(b, scale) - reference.delta_p()).norm(), 1e-13);
  EXPECT_GT((pre.DeltaP(b) - reference.delta_p()).norm(), 0.01);
  EXPECT_EQ(pre.DeltaP(b, 0.0), pre.DeltaP(b));
}

// The propagated covariance matches Monte Carlo with velocity and gyro noise.
TEST(LegPreintegrationTest, CovarianceMatchesMonteCarlo) {
  std::mt19937 rng(17);
  std::normal_distribution<double> n01;
  const int K = 40;
  const double dt = 0.01;
  const double sigma_g = 0.02;  // rad/s/√Hz (large, so the rotation term is visible)
  std::vector<Eigen::Vector3d> v(K), w(K);
  std::vector<Eigen::Matrix3d> cov_v(K);
  for (int k = 0; k < K; ++k) {
    v[k] = Eigen::Vector3d(1.0 + 0.3 * n01(rng), 0.5 * n01(rng), 0.2 * n01(rng));
    w[k] = Eigen::Vector3d(0.5 * n01(rng), 0.5 * n01(rng), 2.0 + 0.5 * n01(rng));
    const Eigen::Vector3d s(0.02, 0.03, 0.01);
    cov_v[k] = s.cwiseProduct(s).asDiagonal();
  }
  LegOdometryPreintegration nominal(Eigen::Vector3d::Zero(), sigma_g);
  for (int k = 0; k < K; ++k) nominal.Add(v[k], cov_v[k], w[k], dt);
  const int N = 10000;
  Eigen::Matrix3d emp = Eigen::Matrix3d::Zero();
  for (int i = 0; i < N; ++i) {
    LegOdometryPreintegration noisy;
    for (int k = 0; k < K; ++k) {
      Eigen::Vector3d ev, eg;
      for (int a = 0; a < 3; ++a) {
        ev[a] = std::sqrt(cov_v[k](a, a)) * n01(rng);
        eg[a] = sigma_g / std::sqrt(dt) * n01(rng);
      }
      noisy.Add(v[k] + ev, cov_v[k], w[k] + eg, dt);
    }
    const Eigen::Vector3d e = noisy.delta_p() - nominal.delta_p();
    emp += e * e.transpose() / N;
  }
  const Eigen::Matrix3d cov = nominal.covariance();
  EXPECT_LT((emp - cov).cwiseAbs().maxCoeff(), 0.06 * cov.diagonal().maxCoeff())
      << "analytic\n"
      << cov << "\nempirical\n"
      << emp;
  // The rotation noise is a visible part of it.
  LegOdometryPreintegration no_gyro;
  for (int k = 0; k < K; ++k) no_gyro.Add(v[k], cov_v[k], w[k], dt);
  EXPECT_GT(cov.trace(), 1.2 * no_gyro.covariance().trace());
}

}  // namespace
}  // namespace vikd
