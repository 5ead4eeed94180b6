#include "vikd/imu/preintegration.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <random>
#include <vector>

#include "imu_test_trajectory.h"
#include "vikd/core/error.h"
#include "vikd/core/so3.h"

namespace vikd {
namespace {

using testing::AnalyticTrajectory;
using testing::ConstantSample;
using Vec3 = Eigen::Vector3d;

constexpr Timestamp kMs = 1000000;
constexpr Timestamp kSec = 1000000000;

ImuNoiseParams Params(ImuIntegrationScheme scheme, double g = 9.81) {
  ImuNoiseParams p;
  p.scheme = scheme;
  p.gravity_magnitude = g;
  return p;
}

class BothSchemes : public ::testing::TestWithParam<ImuIntegrationScheme> {};
INSTANTIATE_TEST_SUITE_P(Imu, BothSchemes,
                         ::testing::Values(ImuIntegrationScheme::kEuler,
                                           ImuIntegrationScheme::kMidpoint),
                         [](const auto& info) {
                           return info.param == ImuIntegrationScheme::kEuler ? "Euler" : "Midpoint";
                         });

TEST(ImuNoiseParams, DefaultsAreValid) {
  std::string why;
  EXPECT_TRUE(ImuNoiseParams().IsValid(&why)) << why;
  EXPECT_TRUE(ImuNoiseParams().IsValid(nullptr));
}

TEST(ImuNoiseParams, RejectsBadFieldsWithTheirName) {
  std::string why;
  ImuNoiseParams p;
  p.gyroscope_noise_density = 0.0;
  EXPECT_FALSE(p.IsValid(&why));
  EXPECT_THAT(why, ::testing::HasSubstr("gyroscope_noise_density"));
  p = ImuNoiseParams();
  p.accelerometer_random_walk = std::nan("");
  EXPECT_FALSE(p.IsValid(&why));
  EXPECT_THAT(why, ::testing::HasSubstr("accelerometer_random_walk"));
  p = ImuNoiseParams();
  p.gravity_magnitude = -9.81;
  EXPECT_FALSE(p.IsValid(&why));
  EXPECT_THAT(why, ::testing::HasSubstr("gravity_magnitude"));
  p = ImuNoiseParams();
  p.reintegration_threshold_bg = -1e-3;
  EXPECT_FALSE(p.IsValid(&why));
  EXPECT_THAT(why, ::testing::HasSubstr("reintegration_threshold_bg"));
  p.reintegration_threshold_bg = 0.0;  // re-integrate on any change: allowed
  EXPECT_TRUE(p.IsValid(&why)) << why;
}

// ---- Known values (z up, g = 10) ----

TEST_P(BothSchemes, KnownValueOneStep) {
  ImuPreintegrator pre(Params(GetParam(), 10.0));
  const Vec3 w(M_PI / 100, 0, 0), a(0.1, 0, 0);
  pre.Integrate({ConstantSample(0, w, a), ConstantSample(500 * kMs, w, a)}, 0, 500 * kMs);
  EXPECT_EQ(pre.num_steps(), 1);
  EXPECT_DOUBLE_EQ(pre.delta_t(), 0.5);
  EXPECT_LT(
      so3::Log(Eigen::Matrix3d(pre.delta_R().transpose() * so3::Exp(Vec3(0.005 * M_PI, 0, 0))))
          .norm(),
      1e-15);
  EXPECT_TRUE(pre.delta_p().isApprox(Vec3(0.0125, 0, 0), 1e-14)) << pre.delta_p().transpose();
  EXPECT_TRUE(pre.delta_v().isApprox(Vec3(0.05, 0, 0), 1e-14)) << pre.delta_v().transpose();
  EXPECT_TRUE(pre.IsFinalized());  // a single step already has a positive definite covariance
}

TEST_P(BothSchemes, KnownValueTwoSteps) {
  ImuPreintegrator pre(Params(GetParam(), 10.0));
  const Vec3 w(M_PI / 100, 0, 0), a(0.1, 0, 0);
  pre.Integrate(
      {ConstantSample(0, w, a), ConstantSample(500 * kMs, w, a), ConstantSample(kSec, w, a)}, 0,
      kSec);
  EXPECT_EQ(pre.num_steps(), 2);
  EXPECT_DOUBLE_EQ(pre.delta_t(), 1.0);
  EXPECT_LT(so3::Log(Eigen::Matrix3d(pre.delta_R().transpose() * so3::Exp(Vec3(0.01 * M_PI, 0, 0))))
                .norm(),
            1e-15);
  EXPECT_TRUE(pre.delta_p().isApprox(Vec3(0.05, 0, 0), 1e-14)) << pre.delta_p().transpose();
  EXPECT_TRUE(pre.delta_v().isApprox(Vec3(0.1, 0, 0), 1e-14)) << pre.delta_v().transpose();
}

// 1000 samples of 1 ms, ω = 0, a = (0, 1, 10), integrated with the bias estimate
// b̄_a = (0.2, 0, 0) and predicted with b_a = 0: the first-order correction must add the 0.2
// back (Δv, Δp are linear in b_a, so the correction is exact).
TEST_P(BothSchemes, KnownValueBiasCorrection) {
  ImuPreintegrator pre(Params(GetParam(), 10.0), Vec3(0.2, 0, 0), Vec3::Zero());
  std::vector<ImuSample> samples;
  for (int k = 0; k <= 1000; ++k)
    samples.push_back(ConstantSample(k * kMs, Vec3::Zero(), Vec3(0, 1, 10)));
  pre.Integrate(samples, 0, kSec);
  ASSERT_EQ(pre.num_steps(), 1000);
  NavState x0;  // identity, at rest, zero biases
  const NavState x1 = pre.Predict(x0);
  EXPECT_EQ(x1.t_ns, kSec);
  EXPECT_NEAR((x1.p_W_I - Vec3(0, 0.5, 0)).norm(), 0.0, 1e-12) << x1.p_W_I.transpose();
  EXPECT_NEAR((x1.v_W_I - Vec3(0, 1, 0)).norm(), 0.0, 1e-12) << x1.v_W_I.transpose();
  EXPECT_LT(x1.q_W_I.angularDistance(Eigen::Quaterniond::Identity()), 1e-15);
  // Without the correction (state bias = b̄) the x axis would see −0.2 m/s².
  NavState x0_lin = x0;
  x0_lin.b_a = Vec3(0.2, 0, 0);
  EXPECT_NEAR(pre.Predict(x0_lin).p_W_I.x(), -0.1, 1e-12);
}

TEST_P(BothSchemes, KnownValueRotationAboutGravity) {
  ImuPreintegrator pre(Params(GetParam(), 10.0));
  std::vector<ImuSample> samples;
  for (int k = 0; k <= 400; ++k) {
    samples.push_back(ConstantSample(k * 2500000, Vec3(0, 0, M_PI / 10), Vec3(0, 0, 10)));
  }
  pre.Integrate(samples, 0, kSec);
  const NavState x1 = pre.Predict(NavState());
  EXPECT_LT(x1.q_W_I.angularDistance(Eigen::Quaterniond(so3::Rz(M_PI / 10))), 1e-14);
  EXPECT_LT(x1.p_W_I.norm(), 1e-12);  // rounding of 400 steps of 10 m/s² − g
  EXPECT_LT(x1.v_W_I.norm(), 1e-12);
}

// ---- Accuracy on an analytic trajectory ----

struct PredictionError {
  double rot_rad = 0, vel = 0, pos = 0;
};

PredictionError MaxWindowError(ImuIntegrationScheme scheme, Timestamp period_ns,
                               const std::vector<Timestamp>& starts, Timestamp window_ns) {
  const AnalyticTrajectory traj;
  const std::vector<ImuSample> samples = traj.Samples(0, 12 * kSec, period_ns);
  PredictionError worst;
  for (Timestamp t_i : starts) {
    ImuPreintegrator pre(Params(scheme));
    pre.Integrate(samples, t_i, t_i + window_ns);
    const NavState pred = pre.Predict(traj.State(t_i));
    const NavState truth = traj.State(t_i + window_ns);
    worst.rot_rad = std::max(worst.rot_rad, pred.q_W_I.angularDistance(truth.q_W_I));
    worst.vel = std::max(worst.vel, (pred.v_W_I - truth.v_W_I).norm());
    worst.pos = std::max(worst.pos, (pred.p_W_I - truth.p_W_I).norm());
  }
  return worst;
}

// 1 s windows at 400 Hz, starting on and off the sample grid. The bounds are the measured
// errors (printed) with a factor ~2 of margin; docs/imu.md quotes them. Halving the rate must
// divide the midpoint error by ~4 and the Euler error by ~2 (the schemes' orders).
TEST(ImuPreintegrator, AccuracyOnAnalyticTrajectory) {
  const std::vector<Timestamp> starts = {0,          1234567891, 3 * kSec,
                                         5500000000, 7777777777, 10 * kSec};
  const PredictionError mid =
      MaxWindowError(ImuIntegrationScheme::kMidpoint, 2500000, starts, kSec);
  const PredictionError eul = MaxWindowError(ImuIntegrationScheme::kEuler, 2500000, starts, kSec);
  const PredictionError mid2 =
      MaxWindowError(ImuIntegrationScheme::kMidpoint, 5000000, starts, kSec);
  const PredictionError eul2 = MaxWindowError(ImuIntegrationScheme::kEuler, 5000000, starts, kSec);
  std::printf("[ analytic ] 1 s windows, max error  rot [rad]  vel [m/s]  pos [m]\n");
  std::printf("[ analytic ] midpoint 400 Hz  %.3e  %.3e  %.3e\n", mid.rot_rad, mid.vel, mid.pos);
  std::printf("[ analytic ] midpoint 200 Hz  %.3e  %.3e  %.3e\n", mid2.rot_rad, mid2.vel, mid2.pos);
  std::printf("[ analytic ] Euler    400 Hz  %.3e  %.3e  %.3e\n", eul.rot_rad, eul.vel, eul.pos);
  std::printf("[ analytic ] Euler    200 Hz  %.3e  %.3e  %.3e\n", eul2.rot_rad, eul2.vel, eul2.pos);
  // Measured (this machine): midpoint 6.5e-7 rad, 3.4e-6 m/s, 1.8e-6 m; Euler 8.1e-4 rad,
  // 5.2e-3 m/s, 2.1e-3 m.
  EXPECT_LT(mid.rot_rad, 1.5e-6);
  EXPECT_LT(mid.vel, 7e-6);
  EXPECT_LT(mid.pos, 4e-6);
  EXPECT_LT(eul.rot_rad, 1.6e-3);
  EXPECT_LT(eul.vel, 1e-2);
  EXPECT_LT(eul.pos, 4e-3);
  EXPECT_NEAR(mid2.vel / mid.vel, 4.0, 0.8);
  EXPECT_NEAR(eul2.vel / eul.vel, 2.0, 0.3);
}

// ---- Interpolation at the span bounds, irregular sampling ----

TEST(ImuPreintegrator, InterpolatesBoundsBetweenSamples) {
  std::vector<ImuSample> samples;
  for (int k = 0; k <= 10; ++k) {
    samples.push_back(ConstantSample(k * 10 * kMs, Vec3(0.1 * k, 0, 0), Vec3(k, 2 * k, 3 * k)));
  }
  const std::vector<ImuSample> knots = ImuKnotsInSpan(samples, 15 * kMs, 42 * kMs);
  ASSERT_EQ(knots.size(), 5u);  // 15 (interp.), 20, 30, 40, 42 (interp.)
  EXPECT_EQ(knots.front().t_ns, 15 * kMs);
  EXPECT_EQ(knots.back().t_ns, 42 * kMs);
  EXPECT_TRUE(knots.front().accel.isApprox(Vec3(1.5, 3.0, 4.5), 1e-14));
  EXPECT_TRUE(knots.back().accel.isApprox(Vec3(4.2, 8.4, 12.6), 1e-14));
  EXPECT_NEAR(knots.back().gyro.x(), 0.42, 1e-15);
  EXPECT_EQ(knots[1].t_ns, 20 * kMs);
  // Both bounds inside one sample interval.
  const std::vector<ImuSample> inner = ImuKnotsInSpan(samples, 31 * kMs, 37 * kMs);
  ASSERT_EQ(inner.size(), 2u);
  EXPECT_NEAR(inner[0].accel.x(), 3.1, 1e-14);
  EXPECT_NEAR(inner[1].accel.x(), 3.7, 1e-14);
  // Bounds on samples: no interpolation.
  EXPECT_EQ(ImuKnotsInSpan(samples, 20 * kMs, 40 * kMs).size(), 3u);
}

// With ω = 0 and a specific force linear in time, Δv = ∫ a dt is integrated exactly by the
// midpoint rule, so Δv over an off-grid span equals the closed form only if the bounds are
// interpolated (holding the nearest sample instead errs by ~1e-3 here). Irregular spacing.
TEST(ImuPreintegrator, OffGridSpanIsExactForLinearSignalWithIrregularSpacing) {
  std::mt19937 rng(11);
  std::uniform_int_distribution<Timestamp> dt_ns(8400000, 11400000);  // iCub: 8.4–11.4 ms
  const Vec3 a0(0.3, -0.2, 9.81), a1(0.5, 0.25, -0.1);
  std::vector<ImuSample> samples;
  for (Timestamp t = 0; t < 3 * kSec; t += dt_ns(rng)) {
    samples.push_back(ConstantSample(t, Vec3::Zero(), a0 + a1 * ToSeconds(t)));
  }
  const Timestamp t_i = 123456789, t_j = 2345678901;
  ImuPreintegrator pre(Params(ImuIntegrationScheme::kMidpoint));
  pre.Integrate(samples, t_i, t_j);
  EXPECT_EQ(pre.t_start(), t_i);
  EXPECT_EQ(pre.t_end(), t_j);
  const double ti = ToSeconds(t_i), tj = ToSeconds(t_j);
  const Vec3 expected = a0 * (tj - ti) + 0.5 * a1 * (tj * tj - ti * ti);
  EXPECT_LT((pre.delta_v() - expected).norm(), 1e-12) << pre.delta_v().transpose();
  EXPECT_NEAR(pre.delta_t(), tj - ti, 1e-15);
}

// Irregular 8.4–11.4 ms sampling of the analytic trajectory (~100 Hz): the midpoint error
// stays within its O(dt²) bound (measured: printed; bound with margin).
TEST(ImuPreintegrator, IrregularSamplingAccuracy) {
  const AnalyticTrajectory traj;
  std::mt19937 rng(5);
  std::uniform_int_distribution<Timestamp> dt_ns(8400000, 11400000);
  std::vector<ImuSample> samples;
  for (Timestamp t = 0; t < 6 * kSec; t += dt_ns(rng)) samples.push_back(traj.Sample(t));
  double worst_pos = 0, worst_vel = 0, worst_rot = 0;
  for (Timestamp t_i : {Timestamp{100000000}, Timestamp{1500000000}, Timestamp{4 * kSec}}) {
    ImuPreintegrator pre(Params(ImuIntegrationScheme::kMidpoint));
    pre.Integrate(samples, t_i, t_i + kSec);
    const NavState pred = pre.Predict(traj.State(t_i));
    const NavState truth = traj.State(t_i + kSec);
    worst_pos = std::max(worst_pos, (pred.p_W_I - truth.p_W_I).norm());
    worst_vel = std::max(worst_vel, (pred.v_W_I - truth.v_W_I).norm());
    worst_rot = std::max(worst_rot, pred.q_W_I.angularDistance(truth.q_W_I));
  }
  std::printf("[ irregular ] ~100 Hz midpoint 1 s: rot %.3e rad, vel %.3e m/s, pos %.3e m\n",
              worst_rot, worst_vel, worst_pos);
  // Measured: 1.0e-5 rad, 5.2e-5 m/s, 3.3e-5 m.
  EXPECT_LT(worst_rot, 2e-5);
  EXPECT_LT(worst_vel, 1e-4);
  EXPECT_LT(worst_pos, 7e-5);
}

// ---- Bad input ----

TEST(ImuPreintegrator, RejectsNonIncreasingTimestamps) {
  ImuPreintegrator pre(Params(ImuIntegrationScheme::kMidpoint));
  std::vector<ImuSample> samples;
  for (int k = 0; k <= 10; ++k)
    samples.push_back(ConstantSample(k * kMs, Vec3::Zero(), Vec3(0, 0, 9.81)));
  samples[5].t_ns = samples[4].t_ns;  // duplicate: dt = 0
  EXPECT_THROW(pre.Integrate(samples, 0, 10 * kMs), InputError);
  samples[5].t_ns = samples[4].t_ns - 1;  // backwards: dt < 0
  try {
    pre.Integrate(samples, 0, 10 * kMs);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), ::testing::HasSubstr("strictly increasing"));
    EXPECT_EQ(e.field(), "t_ns");
  }
}

TEST(ImuPreintegrator, AppendRejectsDtNotPositiveAndKeepsState) {
  ImuPreintegrator pre(Params(ImuIntegrationScheme::kMidpoint));
  pre.Append(ConstantSample(0, Vec3(0.1, 0, 0), Vec3(0, 0, 9.81)));
  pre.Append(ConstantSample(5 * kMs, Vec3(0.1, 0, 0), Vec3(0, 0, 9.81)));
  const Vec3 v_before = pre.delta_v();
  EXPECT_THROW(pre.Append(ConstantSample(5 * kMs, Vec3::Zero(), Vec3::Zero())), InputError);
  EXPECT_THROW(pre.Append(ConstantSample(4 * kMs, Vec3::Zero(), Vec3::Zero())), InputError);
  ImuSample nan_sample = ConstantSample(6 * kMs, Vec3::Zero(), Vec3::Zero());
  nan_sample.accel.x() = std::nan("");
  EXPECT_THROW(pre.Append(nan_sample), InputError);
  EXPECT_EQ(pre.num_steps(), 1);
  EXPECT_EQ(pre.delta_v(), v_before);
  EXPECT_EQ(pre.t_end(), 5 * kMs);
  EXPECT_FALSE(pre.IsFinalized());
  EXPECT_TRUE(pre.Finalize());
}

TEST(ImuPreintegrator, RejectsBadSpans) {
  ImuPreintegrator pre(Params(ImuIntegrationScheme::kMidpoint));
  std::vector<ImuSample> samples;
  for (int k = 0; k <= 10; ++k)
    samples.push_back(ConstantSample(k * kMs, Vec3::Zero(), Vec3(0, 0, 9.81)));
  EXPECT_THROW(pre.Integrate(samples, 5 * kMs, 5 * kMs), InputError);  // t_j = t_i
  EXPECT_THROW(pre.Integrate(samples, 6 * kMs, 5 * kMs), InputError);  // t_j < t_i
  EXPECT_THROW(pre.Integrate(samples, -1, 5 * kMs), InputError);       // before the first
  EXPECT_THROW(pre.Integrate(samples, 0, 10 * kMs + 1), InputError);   // after the last
  EXPECT_THROW(pre.Integrate({}, 0, 1), InputError);
  EXPECT_THROW(pre.Finalize(), InputError);  // nothing integrated
  // A failed Integrate leaves the previous preintegration intact.
  pre.Integrate(samples, 0, 10 * kMs);
  EXPECT_THROW(pre.Integrate(samples, 0, 11 * kMs), InputError);
  EXPECT_EQ(pre.num_steps(), 10);
  EXPECT_TRUE(pre.IsFinalized());
}

// ---- Bias Jacobians, correction, re-integration ----

// The stored d(ΔR, Δv, Δp)/d(b_a, b_g) are the exact derivatives of the discrete recursion:
// compare with central differences of full re-integrations.
TEST_P(BothSchemes, BiasJacobiansMatchNumericalReintegration) {
  const AnalyticTrajectory traj;
  const std::vector<ImuSample> samples = traj.Samples(0, 2 * kSec, 2500000);
  const Vec3 b_a(0.05, -0.1, 0.08), b_g(0.01, -0.02, 0.015);
  ImuPreintegrator pre(Params(GetParam()), b_a, b_g);
  pre.Integrate(samples, 300 * kMs, 1300 * kMs);
  const double h = 1e-5;
  Eigen::Matrix<double, 9, 6> numeric;
  for (int c = 0; c < 6; ++c) {
    Eigen::Matrix<double, 6, 1> d = Eigen::Matrix<double, 6, 1>::Zero();
    d[c] = h;
    ImuPreintegrator plus(Params(GetParam()), b_a + d.head<3>(), b_g + d.tail<3>());
    ImuPreintegrator minus(Params(GetParam()), b_a - d.head<3>(), b_g - d.tail<3>());
    plus.Integrate(samples, 300 * kMs, 1300 * kMs);
    minus.Integrate(samples, 300 * kMs, 1300 * kMs);
    numeric.block<3, 1>(0, c) =
        (so3::Log(Eigen::Matrix3d(pre.delta_R().transpose() * plus.delta_R())) -
         so3::Log(Eigen::Matrix3d(pre.delta_R().transpose() * minus.delta_R()))) /
        (2 * h);
    numeric.block<3, 1>(3, c) = (plus.delta_v() - minus.delta_v()) / (2 * h);
    numeric.block<3, 1>(6, c) = (plus.delta_p() - minus.delta_p()) / (2 * h);
  }
  EXPECT_LT((numeric - pre.bias_jacobian()).norm(), 1e-8 * pre.bias_jacobian().norm())
      << "numeric\n"
      << numeric << "\nanalytic\n"
      << pre.bias_jacobian();
  EXPECT_TRUE((pre.bias_jacobian().block<3, 3>(0, 0).isZero(0.0)));  // ΔR does not depend on b_a
}

// Below the thresholds: first-order correction, no re-integration. Above: re-integration gives
// exactly the same as integrating with the new bias from scratch. The printed correction
// errors at the default thresholds justify them (docs/imu.md).
TEST(ImuPreintegrator, ReintegrationThreshold) {
  const AnalyticTrajectory traj;
  const std::vector<ImuSample> samples = traj.Samples(0, 2 * kSec, 2500000);
  const ImuNoiseParams params = Params(ImuIntegrationScheme::kMidpoint);
  ImuPreintegrator pre(params);
  pre.Integrate(samples, 0, kSec);
  const Vec3 dir_a = Vec3(1, -2, 0.5).normalized(), dir_g = Vec3(-0.3, 1, 2).normalized();

  const Vec3 small_a = 0.9 * params.reintegration_threshold_ba * dir_a;
  const Vec3 small_g = 0.9 * params.reintegration_threshold_bg * dir_g;
  EXPECT_FALSE(pre.NeedsRepropagation(small_a, small_g));
  EXPECT_FALSE(pre.RepropagateIfNeeded(small_a, small_g));
  EXPECT_EQ(pre.b_a_lin(), Vec3::Zero());
  EXPECT_TRUE(
      pre.NeedsRepropagation(1.1 * params.reintegration_threshold_ba * dir_a, Vec3::Zero()));
  EXPECT_TRUE(
      pre.NeedsRepropagation(Vec3::Zero(), 1.1 * params.reintegration_threshold_bg * dir_g));

  // First-order error at the thresholds, against a full integration with that bias.
  ImuPreintegrator exact(params, small_a, small_g);
  exact.Integrate(samples, 0, kSec);
  const double err_R =
      so3::Log(Eigen::Matrix3d(exact.delta_R().transpose() * pre.CorrectedDeltaR(small_g))).norm();
  const double err_v = (exact.delta_v() - pre.CorrectedDeltaV(small_a, small_g)).norm();
  const double err_p = (exact.delta_p() - pre.CorrectedDeltaP(small_a, small_g)).norm();
  std::printf(
      "[ bias ] first-order error at 0.9 x thresholds, 1 s: R %.2e rad, v %.2e m/s, p %.2e m\n",
      err_R, err_v, err_p);
  // Against one second of the default noise: at most ~0.1 σ (the ratios are printed).
  const auto& cov = pre.covariance();
  const double sigma_R = std::sqrt(cov.block<3, 3>(0, 0).trace());
  const double sigma_v = std::sqrt(cov.block<3, 3>(3, 3).trace());
  const double sigma_p = std::sqrt(cov.block<3, 3>(6, 6).trace());
  std::printf("[ bias ] relative to 1 s of noise: R %.3f σ, v %.3f σ, p %.3f σ\n", err_R / sigma_R,
              err_v / sigma_v, err_p / sigma_p);
  EXPECT_LT(err_R / sigma_R, 0.1);
  EXPECT_LT(err_v / sigma_v, 0.1);
  EXPECT_LT(err_p / sigma_p, 0.1);
  EXPECT_GT(err_v, 0.0);  // the correction is not exact in b_g (else the test could not fail)

  const Vec3 big_a = 1.5 * params.reintegration_threshold_ba * dir_a;
  const Vec3 big_g = 1.5 * params.reintegration_threshold_bg * dir_g;
  EXPECT_TRUE(pre.RepropagateIfNeeded(big_a, big_g));
  EXPECT_EQ(pre.b_a_lin(), big_a);
  EXPECT_EQ(pre.b_g_lin(), big_g);
  EXPECT_TRUE(pre.IsFinalized());
  ImuPreintegrator fresh(params, big_a, big_g);
  fresh.Integrate(samples, 0, kSec);
  EXPECT_EQ(pre.delta_v(), fresh.delta_v());
  EXPECT_EQ(pre.delta_p(), fresh.delta_p());
  EXPECT_EQ(pre.delta_R(), fresh.delta_R());
  EXPECT_EQ(pre.covariance(), fresh.covariance());
  EXPECT_EQ(pre.bias_jacobian(), fresh.bias_jacobian());
  EXPECT_FALSE(pre.RepropagateIfNeeded(big_a, big_g));  // now linearized there
}

// ---- Covariance ----

// Monte Carlo: noisy samples (white noise of the configured densities, variance σ²/dt per
// sample) against the noise-free preintegration. The mean NEES of [δφ, δv, δp] must be 9
// within its sampling error, and each marginal variance within 25 %.
TEST_P(BothSchemes, CovarianceMatchesMonteCarlo) {
  const AnalyticTrajectory traj;
  ImuNoiseParams params = Params(GetParam());
  params.gyroscope_noise_density = 2e-3;  // larger than default: checks the linearization
  params.accelerometer_noise_density = 2e-2;
  const Timestamp period = 2500000;
  const double dt = ToSeconds(period);
  const std::vector<ImuSample> clean = traj.Samples(0, kSec, period);
  ImuPreintegrator ref(params);
  ref.Integrate(clean, 0, kSec);
  const Eigen::Matrix<double, 9, 9> info = ref.covariance().inverse();

  std::mt19937 rng(42);
  std::normal_distribution<double> n(0.0, 1.0);
  const double sg = params.gyroscope_noise_density / std::sqrt(dt);
  const double sa = params.accelerometer_noise_density / std::sqrt(dt);
  const int runs = 400;
  double nees_sum = 0;
  Eigen::Matrix<double, 9, 1> var = Eigen::Matrix<double, 9, 1>::Zero();
  for (int r = 0; r < runs; ++r) {
    std::vector<ImuSample> noisy = clean;
    for (ImuSample& s : noisy) {
      s.gyro += sg * Vec3(n(rng), n(rng), n(rng));
      s.accel += sa * Vec3(n(rng), n(rng), n(rng));
    }
    ImuPreintegrator pre(params);
    pre.Integrate(noisy, 0, kSec);
    Eigen::Matrix<double, 9, 1> e;
    e << so3::Log(Eigen::Matrix3d(ref.delta_R().transpose() * pre.delta_R())),
        pre.delta_v() - ref.delta_v(), pre.delta_p() - ref.delta_p();
    nees_sum += e.dot(info * e);
    var += e.cwiseAbs2();
  }
  const double nees = nees_sum / runs;
  var /= runs;
  std::printf("[ MC ] mean NEES %.3f (expected 9 ± %.2f)\n", nees, 3 * std::sqrt(18.0 / runs));
  EXPECT_NEAR(nees, 9.0, 3 * std::sqrt(18.0 / runs));
  for (int k = 0; k < 9; ++k) {
    EXPECT_NEAR(var[k] / ref.covariance()(k, k), 1.0, 0.25) << "component " << k;
  }
}

TEST(ImuPreintegrator, CovarianceIsSymmetricPositiveDefiniteAndSqrtInfoWhitens) {
  const AnalyticTrajectory traj;
  ImuPreintegrator pre(Params(ImuIntegrationScheme::kMidpoint));
  pre.Integrate(traj.Samples(0, kSec, 2500000), 0, kSec);
  const auto& S = pre.covariance();
  EXPECT_EQ(S, S.transpose());
  using Matrix9d = Eigen::Matrix<double, 9, 9>;
  EXPECT_GT(Eigen::SelfAdjointEigenSolver<Matrix9d>(S).eigenvalues().minCoeff(), 0.0);
  const auto& W = pre.SqrtInformation();
  EXPECT_TRUE(W.isLowerTriangular());
  EXPECT_LT((W * S * W.transpose() - Eigen::Matrix<double, 9, 9>::Identity()).norm(), 1e-9);
  // With negligible gyro noise, 1 s of white accel noise gives σ_v² = σ_a² Δt and
  // σ_p² = σ_a² Δt³/3 per axis (rotation does not change isotropic noise).
  ImuNoiseParams accel_only = Params(ImuIntegrationScheme::kMidpoint);
  accel_only.gyroscope_noise_density = 1e-12;
  ImuPreintegrator pa(accel_only);
  pa.Integrate(traj.Samples(0, kSec, 2500000), 0, kSec);
  const double sa2 = std::pow(accel_only.accelerometer_noise_density, 2);
  for (int k = 0; k < 3; ++k) {
    EXPECT_NEAR(pa.covariance()(3 + k, 3 + k), sa2, 1e-12 * sa2);
    EXPECT_NEAR(pa.covariance()(6 + k, 6 + k), sa2 / 3.0, 1e-9 * sa2);
    EXPECT_NEAR(pa.covariance()(3 + k, 6 + k), sa2 / 2.0, 1e-9 * sa2);
  }
}

TEST(ImuPreintegrator, IncrementalAppendEqualsBatchIntegrate) {
  const AnalyticTrajectory traj;
  const std::vector<ImuSample> samples = traj.Samples(0, kSec, 2500000);
  ImuPreintegrator batch(Params(ImuIntegrationScheme::kMidpoint));
  batch.Integrate(samples, 0, kSec);
  ImuPreintegrator inc(Params(ImuIntegrationScheme::kMidpoint));
  for (const ImuSample& s : samples) inc.Append(s);
  ASSERT_TRUE(inc.Finalize());
  EXPECT_EQ(inc.delta_v(), batch.delta_v());
  EXPECT_EQ(inc.covariance(), batch.covariance());
  EXPECT_EQ(inc.SqrtInformation(), batch.SqrtInformation());
  inc.Reset();
  EXPECT_EQ(inc.num_steps(), 0);
  EXPECT_EQ(inc.delta_t(), 0.0);
}

}  // namespace
}  // namespace vikd
