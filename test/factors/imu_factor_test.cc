#include "vikd/factors/imu_factor.h"

#include <ceres/autodiff_cost_function.h>
#include <ceres/ceres.h>
#include <ceres/gradient_checker.h>
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <random>
#include <vector>

#include "../imu/imu_test_trajectory.h"
#include "vikd/core/pose_manifold.h"
#include "vikd/core/so3.h"

namespace vikd {
namespace {

using testing::AnalyticTrajectory;
using testing::ConstantSample;
using Vec3 = Eigen::Vector3d;
using Vec9 = Eigen::Matrix<double, 9, 1>;
using Mat9 = Eigen::Matrix<double, 9, 9>;

constexpr Timestamp kMs = 1000000;
constexpr Timestamp kSec = 1000000000;

// ---- An independent implementation of the residual, differentiated by Ceres' autodiff ----
// Written with Eigen quaternions (not rotation matrices), the library's templated
// ExpQuat/LogQuat, and explicit normalisation of the stored quaternions, so that its Jacobian in
// the 7 stored coordinates (incl. the direction along q) is an oracle for the analytic one.
struct ImuResidualOracle {
  explicit ImuResidualOracle(const ImuPreintegrator& pre)
      : dq(pre.delta_R()),
        dv(pre.delta_v()),
        dp(pre.delta_p()),
        J(pre.bias_jacobian()),
        b_lin((Eigen::Matrix<double, 6, 1>() << pre.b_a_lin(), pre.b_g_lin()).finished()),
        dt(pre.delta_t()),
        g_W(pre.params().GravityW()),
        S(pre.SqrtInformation()) {}

  template <typename T>
  bool operator()(const T* pose_i, const T* vel_i, const T* bias_i, const T* pose_j, const T* vel_j,
                  T* residual) const {
    using V3 = Eigen::Matrix<T, 3, 1>;
    using Q = Eigen::Quaternion<T>;
    const Eigen::Map<const V3> p_i(pose_i), v_i(vel_i), p_j(pose_j), v_j(vel_j);
    Q q_i(pose_i[6], pose_i[3], pose_i[4], pose_i[5]);
    Q q_j(pose_j[6], pose_j[3], pose_j[4], pose_j[5]);
    q_i.coeffs() /= sqrt(q_i.coeffs().squaredNorm());
    q_j.coeffs() /= sqrt(q_j.coeffs().squaredNorm());
    Eigen::Matrix<T, 6, 1> db;
    for (int k = 0; k < 6; ++k) db[k] = bias_i[k] - T(b_lin[k]);
    const Eigen::Matrix<T, 9, 6> Jt = J.cast<T>();
    const V3 phi = Jt.template block<3, 3>(0, 3) * db.template tail<3>();
    const Q q_corr = dq.cast<T>() * so3::ExpQuat(phi);
    const V3 dv_corr = dv.cast<T>() + Jt.template middleRows<3>(3) * db;
    const V3 dp_corr = dp.cast<T>() + Jt.template bottomRows<3>(3) * db;
    const T dtt(dt);
    const V3 g = g_W.cast<T>();
    Eigen::Matrix<T, 9, 1> e;
    e.template head<3>() = so3::LogQuat(Q(q_corr.conjugate() * q_i.conjugate() * q_j));
    e.template segment<3>(3) = q_i.conjugate() * V3(v_j - v_i - g * dtt) - dv_corr;
    e.template tail<3>() =
        q_i.conjugate() * V3(p_j - p_i - v_i * dtt - T(0.5) * dtt * dtt * g) - dp_corr;
    Eigen::Map<Eigen::Matrix<T, 9, 1>> r(residual);
    r = S.cast<T>() * e;
    return true;
  }

  Eigen::Quaterniond dq;
  Vec3 dv, dp;
  Eigen::Matrix<double, 9, 6> J;
  Eigen::Matrix<double, 6, 1> b_lin;
  double dt;
  Vec3 g_W;
  Mat9 S;
};

// ---- Random states ----

struct States {
  double pose_i[7], vel_i[3], bias_i[6], pose_j[7], vel_j[3];
  std::vector<const double*> Blocks() const { return {pose_i, vel_i, bias_i, pose_j, vel_j}; }
};

Eigen::Quaterniond RandomRotation(std::mt19937& rng, double max_angle) {
  std::normal_distribution<double> n(0.0, 1.0);
  std::uniform_real_distribution<double> u(0.0, max_angle);
  return so3::ExpQuat(Vec3(u(rng) * Vec3(n(rng), n(rng), n(rng)).normalized()));
}

void SetPose(const Vec3& p, const Eigen::Quaterniond& q, double* pose) {
  Vec3::Map(pose) = p;
  Eigen::Map<Eigen::Quaterniond>(pose + 3) = q;
}

// States around the prediction of `pre` (small residual) or fully random (large residual,
// |r_R| up to ~3 rad); rotations of either node up to 3 rad, non-zero biases ≠ b̄.
States RandomStates(std::mt19937& rng, const ImuPreintegrator& pre, bool near_prediction) {
  std::normal_distribution<double> n(0.0, 1.0);
  const auto rv = [&](double s) { return Vec3(s * n(rng), s * n(rng), s * n(rng)); };
  States x;
  NavState xi;
  xi.p_W_I = rv(2.0);
  xi.q_W_I = RandomRotation(rng, 3.0);
  xi.v_W_I = rv(1.0);
  xi.b_a = pre.b_a_lin() + rv(0.05);
  xi.b_g = pre.b_g_lin() + rv(0.005);
  SetPose(xi.p_W_I, xi.q_W_I, x.pose_i);
  Eigen::Map<Vec3>(x.vel_i) = xi.v_W_I;
  Eigen::Map<Vec3>(x.bias_i) = xi.b_a;
  Eigen::Map<Vec3>(x.bias_i + 3) = xi.b_g;
  if (near_prediction) {
    const NavState xj = pre.Predict(xi);
    SetPose(xj.p_W_I + rv(0.01), xj.q_W_I * so3::ExpQuat(rv(0.01)), x.pose_j);
    Eigen::Map<Vec3>(x.vel_j) = xj.v_W_I + rv(0.01);
  } else {
    Eigen::Quaterniond q_j;
    do {  // keep |r_R| < 3 rad, away from the cut of Log at π
      q_j = RandomRotation(rng, 3.0);
    } while (
        (Eigen::Quaterniond(pre.CorrectedDeltaR(xi.b_g)).conjugate() * xi.q_W_I.conjugate() * q_j)
            .vec()
            .norm() > std::sin(1.5));
    SetPose(rv(2.0), q_j, x.pose_j);
    Eigen::Map<Vec3>(x.vel_j) = rv(1.0);
  }
  return x;
}

std::shared_ptr<ImuPreintegrator> MakePreintegration(ImuIntegrationScheme scheme,
                                                     Timestamp window_ns) {
  const AnalyticTrajectory traj;
  const Vec3 b_a(0.08, -0.05, 0.12), b_g(0.01, -0.02, 0.005);
  ImuNoiseParams params;
  params.scheme = scheme;
  auto pre = std::make_shared<ImuPreintegrator>(params, b_a, b_g);
  pre->Integrate(traj.Samples(0, 3 * kSec, 2500000, b_a, b_g), 400 * kMs + 1111,
                 400 * kMs + 1111 + window_ns);
  return pre;
}

// ---- Jacobians ----

class ImuFactorJacobians
    : public ::testing::TestWithParam<std::tuple<ImuIntegrationScheme, Timestamp>> {};
INSTANTIATE_TEST_SUITE_P(
    Imu, ImuFactorJacobians,
    ::testing::Combine(::testing::Values(ImuIntegrationScheme::kEuler,
                                         ImuIntegrationScheme::kMidpoint),
                       ::testing::Values(Timestamp{50 * kMs}, Timestamp{kSec})),
    [](const auto& info) {
      return std::string(std::get<0>(info.param) == ImuIntegrationScheme::kEuler ? "Euler"
                                                                                 : "Midpoint") +
             "_" + std::to_string(std::get<1>(info.param) / kMs) + "ms";
    });

TEST_P(ImuFactorJacobians, GradientCheckerThroughPoseManifold) {
  const auto pre = MakePreintegration(std::get<0>(GetParam()), std::get<1>(GetParam()));
  const ImuFactor factor(pre);
  PoseManifold pose_manifold;
  const std::vector<const ceres::Manifold*> manifolds = {&pose_manifold, nullptr, nullptr,
                                                         &pose_manifold, nullptr};
  // GradientChecker differentiates in the 7 ambient coordinates with Ridders' method. Its
  // default first step (1e-2 relative) is too coarse for the large whitened residuals
  // (~1e4) of the far-from-prediction cases; 1e-4 makes the extrapolation converge.
  ceres::NumericDiffOptions options;
  options.ridders_relative_initial_step_size = 1e-4;
  ceres::GradientChecker checker(&factor, &manifolds, options);
  std::mt19937 rng(2024);
  double worst = 0;
  for (int k = 0; k < 20; ++k) {
    const States x = RandomStates(rng, *pre, /*near_prediction=*/k % 2 == 0);
    // Relative precision per entry: the smallest entries (~1e-5 of their row, e.g. ∂r_p/∂b_g
    // rows) carry ~3e-6 relative finite-difference round-off, most more so in the far cases
    // (whitened residuals up to ~1e6). A wrong term is off by O(1).
    ceres::GradientChecker::ProbeResults results;
    EXPECT_TRUE(checker.Probe(x.Blocks().data(), 1e-5, &results))
        << "case " << k << ": " << results.error_log;
    worst = std::max(worst, results.maximum_relative_error);
  }
  std::printf("[ gradient checker ] worst relative error over 20 states: %.2e\n", worst);
}

// The analytic Jacobians in the 7 stored coordinates (not only their tangent projection)
// equal the autodiff Jacobians of the independent oracle, and so do the residuals.
TEST_P(ImuFactorJacobians, MatchesAutodiffOracleInStoredCoordinates) {
  const auto pre = MakePreintegration(std::get<0>(GetParam()), std::get<1>(GetParam()));
  const ImuFactor factor(pre);
  ceres::AutoDiffCostFunction<ImuResidualOracle, 9, 7, 3, 6, 7, 3> oracle(
      new ImuResidualOracle(*pre));
  const int sizes[5] = {7, 3, 6, 7, 3};
  std::mt19937 rng(77);
  for (int k = 0; k < 20; ++k) {
    States x = RandomStates(rng, *pre, k % 2 == 0);
    if (k % 4 == 1) {  // non-unit stored quaternions: both must be scale invariant
      for (int c = 3; c < 7; ++c) x.pose_i[c] *= 1.7, x.pose_j[c] *= 0.6;
    }
    Vec9 r_a, r_o;
    std::vector<std::vector<double>> J_a(5), J_o(5);
    double* jac_a[5];
    double* jac_o[5];
    for (int b = 0; b < 5; ++b) {
      J_a[b].resize(9 * sizes[b]);
      J_o[b].resize(9 * sizes[b]);
      jac_a[b] = J_a[b].data();
      jac_o[b] = J_o[b].data();
    }
    ASSERT_TRUE(factor.Evaluate(x.Blocks().data(), r_a.data(), jac_a));
    ASSERT_TRUE(oracle.Evaluate(x.Blocks().data(), r_o.data(), jac_o));
    EXPECT_LT((r_a - r_o).norm(), 1e-9 * (1.0 + r_o.norm())) << "case " << k;
    for (int b = 0; b < 5; ++b) {
      const Eigen::Map<const Eigen::MatrixXd> A(J_a[b].data(), sizes[b], 9);
      const Eigen::Map<const Eigen::MatrixXd> O(J_o[b].data(), sizes[b], 9);
      EXPECT_LT((A - O).cwiseAbs().maxCoeff(), 1e-9 * (1.0 + O.cwiseAbs().maxCoeff()))
          << "case " << k << " block " << b << "\nanalytic\n"
          << A.transpose() << "\noracle\n"
          << O.transpose();
    }
  }
}

// ---- Residual values ----

// Noise-free samples of the analytic trajectory, states at the ground truth: the residual is
// the integration-scheme error only. Midpoint at 400 Hz over 1 s: measured |r_R| ≤ 6.5e-7 rad,
// |r_v| ≤ 3.4e-6 m/s, |r_p| ≤ 1.8e-6 m (preintegration_test AccuracyOnAnalyticTrajectory);
// the bounds below are those with margin, and the whitened norm is ≪ 1 (the noise level).
TEST(ImuFactor, ZeroResidualAtGroundTruthOfNoiseFreeMotion) {
  const AnalyticTrajectory traj;
  const Vec3 b_a(0.08, -0.05, 0.12), b_g(0.01, -0.02, 0.005);
  const std::vector<ImuSample> samples = traj.Samples(0, 8 * kSec, 2500000, b_a, b_g);
  for (Timestamp t_i : {Timestamp{0}, Timestamp{2 * kSec + 333}, Timestamp{6 * kSec}}) {
    const Timestamp t_j = t_i + kSec;
    auto pre = std::make_shared<ImuPreintegrator>(ImuNoiseParams(), b_a, b_g);
    pre->Integrate(samples, t_i, t_j);
    const ImuFactor factor(pre);
    const NavState xi = traj.State(t_i, b_a, b_g), xj = traj.State(t_j, b_a, b_g);
    States x;
    SetPose(xi.p_W_I, xi.q_W_I, x.pose_i);
    SetPose(xj.p_W_I, xj.q_W_I, x.pose_j);
    Eigen::Map<Vec3>(x.vel_i) = xi.v_W_I;
    Eigen::Map<Vec3>(x.vel_j) = xj.v_W_I;
    Eigen::Map<Vec3>(x.bias_i) = b_a;
    Eigen::Map<Vec3>(x.bias_i + 3) = b_g;
    Vec9 e, r;
    ASSERT_TRUE(factor.UnwhitenedResidual(x.Blocks().data(), &e));
    ASSERT_TRUE(factor.Evaluate(x.Blocks().data(), r.data(), nullptr));
    EXPECT_LT(e.head<3>().norm(), 1.5e-6);
    EXPECT_LT(e.segment<3>(3).norm(), 7e-6);
    EXPECT_LT(e.tail<3>().norm(), 4e-6);
    EXPECT_LT(r.norm(), 0.05) << r.transpose();
  }
}

// Known values, g = 10: one step of a = (0.1, 0, 0), ω = (π/100, 0, 0) over 0.5 s from rest at
// the identity. The j-state below is the exact solution, so r = 0; moving p_j by 1 cm along
// z of frame i gives r_p = (0, 0, 0.01) exactly.
TEST(ImuFactor, KnownValues) {
  ImuNoiseParams params;
  params.gravity_magnitude = 10.0;
  const Vec3 w(M_PI / 100, 0, 0), a(0.1, 0, 0);
  auto pre = std::make_shared<ImuPreintegrator>(params);
  pre->Integrate({ConstantSample(0, w, a), ConstantSample(500 * kMs, w, a)}, 0, 500 * kMs);
  const ImuFactor factor(pre);
  States x{};
  SetPose(Vec3::Zero(), Eigen::Quaterniond::Identity(), x.pose_i);
  // p_j = ½ g Δt² + Δp = (0.0125, 0, −1.25), v_j = g Δt + Δv = (0.05, 0, −5).
  SetPose(Vec3(0.0125, 0, -1.25), so3::ExpQuat(Vec3(0.005 * M_PI, 0, 0)), x.pose_j);
  Eigen::Map<Vec3>(x.vel_j) = Vec3(0.05, 0, -5);
  Vec9 e;
  ASSERT_TRUE(factor.UnwhitenedResidual(x.Blocks().data(), &e));
  EXPECT_LT(e.norm(), 1e-14) << e.transpose();
  x.pose_j[2] += 0.01;
  ASSERT_TRUE(factor.UnwhitenedResidual(x.Blocks().data(), &e));
  Vec9 expected = Vec9::Zero();
  expected[8] = 0.01;
  EXPECT_LT((e - expected).norm(), 1e-14) << e.transpose();

  // Rotation about gravity at rest: ω = (0, 0, π/10), a = (0, 0, 10) for 1 s.
  auto pre2 = std::make_shared<ImuPreintegrator>(params);
  std::vector<ImuSample> samples;
  for (int k = 0; k <= 400; ++k) {
    samples.push_back(ConstantSample(k * 2500000, Vec3(0, 0, M_PI / 10), Vec3(0, 0, 10)));
  }
  pre2->Integrate(samples, 0, kSec);
  States y{};
  SetPose(Vec3(1, 2, 3), Eigen::Quaterniond::Identity(), y.pose_i);
  SetPose(Vec3(1, 2, 3), Eigen::Quaterniond(so3::Rz(M_PI / 10)), y.pose_j);
  ASSERT_TRUE(ImuFactor(pre2).UnwhitenedResidual(y.Blocks().data(), &e));
  EXPECT_LT(e.norm(), 1e-12) << e.transpose();
}

// 0.5‖r‖² is the cost that ceres::Problem::Evaluate reports (whitening by L⁻¹, L Lᵀ = Σ), and
// ‖r‖² = eᵀ Σ⁻¹ e.
TEST(ImuFactor, WhiteningMatchesProblemCost) {
  const auto pre = MakePreintegration(ImuIntegrationScheme::kMidpoint, 200 * kMs);
  std::mt19937 rng(3);
  States x = RandomStates(rng, *pre, true);
  ceres::Problem::Options options;
  options.cost_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  options.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem problem(options);
  ImuFactor factor(pre);
  PoseManifold manifold;
  problem.AddResidualBlock(&factor, nullptr, x.pose_i, x.vel_i, x.bias_i, x.pose_j, x.vel_j);
  problem.SetManifold(x.pose_i, &manifold);
  problem.SetManifold(x.pose_j, &manifold);
  double cost = 0;
  ASSERT_TRUE(
      problem.Evaluate(ceres::Problem::EvaluateOptions(), &cost, nullptr, nullptr, nullptr));
  Vec9 r, e;
  ASSERT_TRUE(factor.Evaluate(x.Blocks().data(), r.data(), nullptr));
  ASSERT_TRUE(factor.UnwhitenedResidual(x.Blocks().data(), &e));
  EXPECT_GT(cost, 1.0);  // a non-trivial case
  EXPECT_NEAR(cost, 0.5 * r.squaredNorm(), 1e-12 * cost);
  EXPECT_NEAR(r.squaredNorm(), e.dot(pre->covariance().inverse() * e), 1e-8 * r.squaredNorm());
}

TEST(ImuFactor, ReturnsFalseForInvalidQuaternion) {
  const auto pre = MakePreintegration(ImuIntegrationScheme::kMidpoint, 100 * kMs);
  const ImuFactor factor(pre);
  std::mt19937 rng(4);
  States x = RandomStates(rng, *pre, true);
  for (int c = 3; c < 7; ++c) x.pose_j[c] = 0.0;
  Vec9 r;
  EXPECT_FALSE(factor.Evaluate(x.Blocks().data(), r.data(), nullptr));
  x = RandomStates(rng, *pre, true);
  x.pose_i[4] = std::nan("");
  EXPECT_FALSE(factor.Evaluate(x.Blocks().data(), r.data(), nullptr));
}

// Solving: with node i and the bias held constant, the solver moves a perturbed node j back
// onto the prediction (the Jacobians drive a real optimisation through PoseManifold).
TEST(ImuFactor, SolverRecoversPredictedNode) {
  const auto pre = MakePreintegration(ImuIntegrationScheme::kMidpoint, 500 * kMs);
  std::mt19937 rng(8);
  States x = RandomStates(rng, *pre, true);
  NavState xi;
  xi.p_W_I = Eigen::Map<const Vec3>(x.pose_i);
  xi.q_W_I = Eigen::Map<const Eigen::Quaterniond>(x.pose_i + 3);
  xi.v_W_I = Eigen::Map<const Vec3>(x.vel_i);
  xi.b_a = Eigen::Map<const Vec3>(x.bias_i);
  xi.b_g = Eigen::Map<const Vec3>(x.bias_i + 3);
  const NavState expected = pre->Predict(xi);
  SetPose(expected.p_W_I + Vec3(0.3, -0.2, 0.1),
          expected.q_W_I * so3::ExpQuat(Vec3(0.4, -0.3, 0.2)), x.pose_j);
  Eigen::Map<Vec3>(x.vel_j) = expected.v_W_I + Vec3(0.5, 0.2, -0.1);
  ceres::Problem problem;
  problem.AddResidualBlock(new ImuFactor(pre), nullptr, x.pose_i, x.vel_i, x.bias_i, x.pose_j,
                           x.vel_j);
  problem.SetManifold(x.pose_i, new PoseManifold);
  problem.SetManifold(x.pose_j, new PoseManifold);
  for (double* b : {x.pose_i, x.vel_i, x.bias_i}) problem.SetParameterBlockConstant(b);
  ceres::Solver::Options options;
  options.max_num_iterations = 20;
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);
  EXPECT_LT(summary.final_cost, 1e-12) << summary.BriefReport();  // from ~1e7
  EXPECT_LT((Eigen::Map<const Vec3>(x.pose_j) - expected.p_W_I).norm(), 1e-9);
  EXPECT_LT(Eigen::Map<const Eigen::Quaterniond>(x.pose_j + 3).angularDistance(expected.q_W_I),
            1e-9);
  EXPECT_LT((Eigen::Map<const Vec3>(x.vel_j) - expected.v_W_I).norm(), 1e-9);
}

// The estimator's workflow: the factor shares the preintegration; between solves the
// estimator re-integrates at the new bias (RepropagateIfNeeded) and the factor sees it.
TEST(ImuFactor, SeesReintegrationDoneBetweenSolves) {
  const AnalyticTrajectory traj;
  const Vec3 b_a(0.1, -0.1, 0.2), b_g(0.03, -0.02, 0.02);  // true biases in the samples
  const std::vector<ImuSample> samples = traj.Samples(0, 3 * kSec, 2500000, b_a, b_g);
  auto pre = std::make_shared<ImuPreintegrator>(ImuNoiseParams());  // b̄ = 0: far off
  pre->Integrate(samples, kSec, 2 * kSec);
  const ImuFactor factor(pre);
  const NavState xi = traj.State(kSec, b_a, b_g), xj = traj.State(2 * kSec, b_a, b_g);
  States x;
  SetPose(xi.p_W_I, xi.q_W_I, x.pose_i);
  SetPose(xj.p_W_I, xj.q_W_I, x.pose_j);
  Eigen::Map<Vec3>(x.vel_i) = xi.v_W_I;
  Eigen::Map<Vec3>(x.vel_j) = xj.v_W_I;
  Eigen::Map<Vec3>(x.bias_i) = b_a;
  Eigen::Map<Vec3>(x.bias_i + 3) = b_g;
  Vec9 before, after;
  ASSERT_TRUE(factor.Evaluate(x.Blocks().data(), before.data(), nullptr));
  ASSERT_TRUE(pre->RepropagateIfNeeded(b_a, b_g));
  ASSERT_TRUE(factor.Evaluate(x.Blocks().data(), after.data(), nullptr));
  std::printf("[ reintegration ] whitened |r| at truth: first-order %.3g, re-integrated %.3g\n",
              before.norm(), after.norm());
  EXPECT_GT(before.norm(), 0.2);  // first-order correction of a 0.04 rad/s bias error is poor
  EXPECT_LT(after.norm(), 0.05);
}

}  // namespace
}  // namespace vikd
