// Real data. (1) EuRoC MAV V1_02_medium (ADIS16448 at 200 Hz, ground truth with velocity and
// biases, T_B_I = identity). From the ground-truth state at t_i and with the ground-truth
// biases, preintegrate 1 s, predict t_j and compare with the ground truth; report the NEES
// of [δR, δv, δp] against the propagated covariance. (2) iCub walking: irregular sampling
// (dt 0.22–26.8 ms) and an extrinsic-free rotation check. Numbers go to docs/RESULTS.md.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include "test_paths.h"
#include "vikd/core/so3.h"
#include "vikd/imu/preintegration.h"
#include "vikd/io/sequence.h"

namespace vikd {
namespace {

constexpr Timestamp kSec = 1000000000;

double Quantile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  return v[static_cast<size_t>(q * (v.size() - 1) + 0.5)];
}

double Mean(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return s / v.size();
}

struct WindowStats {
  std::vector<double> pos, vel, rot, nees, nees_R, nees_v, nees_p;
};

WindowStats Evaluate(const Sequence& seq, const ImuNoiseParams& params, Timestamp window,
                     bool use_gt_bias = true) {
  const std::vector<GroundTruthState>& gt = seq.groundtruth;
  WindowStats s;
  size_t j = 0;
  for (size_t i = 0; i < gt.size(); ++i) {
    const Timestamp t_i = gt[i].t_ns;
    if (!s.pos.empty() && t_i < gt[j].t_ns) continue;  // non-overlapping windows
    if (t_i < seq.imu.front().t_ns) continue;
    while (j < gt.size() && gt[j].t_ns < t_i + window) ++j;
    if (j >= gt.size() || gt[j].t_ns > t_i + window + 2000000) break;
    if (gt[j].t_ns > seq.imu.back().t_ns) break;
    NavState x_i;
    x_i.t_ns = t_i;
    x_i.p_W_I = gt[i].p_W;
    x_i.q_W_I = gt[i].q_W.normalized();
    x_i.v_W_I = gt[i].v_W;
    if (use_gt_bias) {
      x_i.b_a = gt[i].b_a;
      x_i.b_g = gt[i].b_g;
    }
    ImuPreintegrator pre(params, x_i.b_a, x_i.b_g);
    pre.Integrate(seq.imu, t_i, gt[j].t_ns);
    const NavState pred = pre.Predict(x_i);
    const Eigen::Matrix3d R_i = x_i.q_W_I.toRotationMatrix();
    // The ImuFactor residual at the ground truth: [Log(R̂_jᵀ R_j), R_iᵀ(v_j − v̂_j), R_iᵀ(p_j −
    // p̂_j)].
    Eigen::Matrix<double, 9, 1> e;
    e << so3::Log(Eigen::Matrix3d(pred.q_W_I.toRotationMatrix().transpose() *
                                  gt[j].q_W.normalized().toRotationMatrix())),
        R_i.transpose() * (gt[j].v_W - pred.v_W_I), R_i.transpose() * (gt[j].p_W - pred.p_W_I);
    const Eigen::Matrix<double, 9, 9>& P = pre.covariance();
    s.pos.push_back((gt[j].p_W - pred.p_W_I).norm());
    s.vel.push_back((gt[j].v_W - pred.v_W_I).norm());
    s.rot.push_back(e.head<3>().norm());
    s.nees.push_back(e.dot(P.ldlt().solve(e)));
    s.nees_R.push_back(e.head<3>().dot(P.block<3, 3>(0, 0).ldlt().solve(e.head<3>())));
    s.nees_v.push_back(e.segment<3>(3).dot(P.block<3, 3>(3, 3).ldlt().solve(e.segment<3>(3))));
    s.nees_p.push_back(e.tail<3>().dot(P.block<3, 3>(6, 6).ldlt().solve(e.tail<3>())));
  }
  return s;
}

void Print(const char* name, const WindowStats& s) {
  std::printf("[ euroc ] %s: %zu windows of 1 s\n", name, s.pos.size());
  std::printf("[ euroc ]   position error [m]    median %.4f  p95 %.4f  max %.4f\n",
              Quantile(s.pos, 0.5), Quantile(s.pos, 0.95), Quantile(s.pos, 1.0));
  std::printf("[ euroc ]   velocity error [m/s]  median %.4f  p95 %.4f  max %.4f\n",
              Quantile(s.vel, 0.5), Quantile(s.vel, 0.95), Quantile(s.vel, 1.0));
  std::printf("[ euroc ]   rotation error [deg]  median %.4f  p95 %.4f  max %.4f\n",
              Quantile(s.rot, 0.5) * 180 / M_PI, Quantile(s.rot, 0.95) * 180 / M_PI,
              Quantile(s.rot, 1.0) * 180 / M_PI);
  std::printf(
      "[ euroc ]   NEES 9-dof mean %.2f (expected 9)  median %.2f | 3-dof blocks: "
      "R %.2f  v %.2f  p %.2f (expected 3)\n",
      Mean(s.nees), Quantile(s.nees, 0.5), Mean(s.nees_R), Mean(s.nees_v), Mean(s.nees_p));
}

TEST(EurocPreintegration, OneSecondWindowsAgainstGroundTruth) {
  VIKD_REQUIRE_SHARED("data/euroc_v1_02/imu.csv");
  const Sequence seq = ReadSequence(::vikd::testing::SharedPath("data/euroc_v1_02"));
  ASSERT_TRUE(seq.HasGroundTruth());
  ASSERT_TRUE(seq.groundtruth.front().has_velocity && seq.groundtruth.front().has_biases);
  ImuNoiseParams params;
  params.gyroscope_noise_density = seq.calibration.imu.gyroscope_noise_density;
  params.gyroscope_random_walk = seq.calibration.imu.gyroscope_random_walk;
  params.accelerometer_noise_density = seq.calibration.imu.accelerometer_noise_density;
  params.accelerometer_random_walk = seq.calibration.imu.accelerometer_random_walk;
  std::string why;
  ASSERT_TRUE(params.IsValid(&why)) << why;

  const WindowStats mid = Evaluate(seq, params, kSec);
  Print("midpoint", mid);
  ImuNoiseParams euler = params;
  euler.scheme = ImuIntegrationScheme::kEuler;
  const WindowStats eul = Evaluate(seq, euler, kSec);
  Print("Euler", eul);

  // Sanity of the bias convention on real data: ignoring the ground-truth biases
  // (|b_a| ≈ 0.14 m/s²) must make the prediction clearly worse.
  const WindowStats no_bias = Evaluate(seq, params, kSec, /*use_gt_bias=*/false);
  Print("midpoint, biases ignored", no_bias);

  // Noise scale k that would make the mean NEES equal its dimension (Σ ∝ k² when both
  // densities are scaled by k; the rotation block depends on the gyro alone).
  std::printf(
      "[ euroc ] implied density scale: all %.1f (9-dof), gyro %.1f (R block), "
      "accel+gyro %.1f (v block), %.1f (p block)\n",
      std::sqrt(Mean(mid.nees) / 9), std::sqrt(Mean(mid.nees_R) / 3),
      std::sqrt(Mean(mid.nees_v) / 3), std::sqrt(Mean(mid.nees_p) / 3));

  // 83 s of data: every non-overlapping 1 s window is used.
  EXPECT_GE(mid.pos.size(), 80u);
  // Error bounds: measured (docs/RESULTS.md) median 2.5 cm, p95 4.7 cm, median 4.3 cm/s and
  // 0.073 deg; bounds ~1.6x that. The ground truth is a batch estimate fused with this same IMU,
  // so 1 s of dead reckoning from it stays at the centimetre level; a sign, frame, gravity or
  // bias-convention error gives decimetres to metres (README: 18 m/s² of specific-force error
  // with the gravity sign flipped).
  EXPECT_LT(Quantile(mid.pos, 0.5), 0.04);
  EXPECT_LT(Quantile(mid.pos, 0.95), 0.08);
  EXPECT_LT(Quantile(mid.vel, 0.5), 0.07);
  EXPECT_LT(Quantile(mid.rot, 0.5), 0.15 * M_PI / 180);
  EXPECT_LT(Quantile(mid.pos, 0.5), 0.7 * Quantile(no_bias.pos, 0.5));
  // NEES: measured mean ≈ 1.1e3 against the expected 9, i.e. EuRoC's datasheet densities
  // (sensor.yaml) are ~11x too small for the in-flight errors against this ground truth (the
  // README finds the same: 0.05–0.07 m/s² of low-frequency specific-force disagreement). This
  // is a property of the data, not of the covariance propagation (CovarianceMatchesMonteCarlo
  // checks that). The range guards against a covariance that changes by > ~2x in σ.
  EXPECT_GT(Mean(mid.nees), 250.0);
  EXPECT_LT(Mean(mid.nees), 4500.0);
}

// iCub walking (12 s, IMU dt 0.22–26.8 ms, 61 stale rows dropped by the conversion): every 1 s
// window integrates without error and with a positive definite covariance. The rotation angle
// is invariant to the unknown IMU-to-base rotation (R_B_iᵀ R_B_j = R_B_I ΔR R_B_Iᵀ), so
// |Log(ΔR)| must match the Vicon base rotation angle over the window; no gyro bias is known, so
// the bound allows ~0.01 rad/s of bias (measured: printed, docs/RESULTS.md).
TEST(IcubPreintegration, IrregularSamplingAndRotationAngle) {
  VIKD_REQUIRE_SHARED("data/icub_walking_short/imu.csv");
  const std::vector<ImuSample> imu =
      ReadImuCsv(::vikd::testing::SharedPath("data/icub_walking_short/imu.csv"));
  const std::vector<GroundTruthState> gt =
      ReadGroundTruthCsv(::vikd::testing::SharedPath("data/icub_walking_short/groundtruth.csv"));
  ImuNoiseParams params;
  params.gyroscope_noise_density = 1.0e-3;  // calibration.yaml of the sequence
  params.accelerometer_noise_density = 2.0e-2;
  std::vector<double> angle_err;
  double min_dt = 1e9, max_dt = 0;
  for (size_t k = 1; k < imu.size(); ++k) {
    const double dt = DeltaSeconds(imu[k - 1].t_ns, imu[k].t_ns);
    min_dt = std::min(min_dt, dt);
    max_dt = std::max(max_dt, dt);
  }
  size_t j = 0;
  for (size_t i = 0; i < gt.size(); i += 25) {
    const Timestamp t_i = gt[i].t_ns;
    if (t_i < imu.front().t_ns) continue;
    while (j < gt.size() && gt[j].t_ns < t_i + kSec) ++j;
    if (j >= gt.size() || gt[j].t_ns > imu.back().t_ns) break;
    ImuPreintegrator pre(params);
    ASSERT_NO_THROW(pre.Integrate(imu, t_i, gt[j].t_ns));
    ASSERT_TRUE(pre.IsFinalized());
    const double imu_angle = so3::Log(pre.delta_R()).norm();
    const double gt_angle =
        so3::Log(Eigen::Matrix3d(gt[i].q_W.normalized().toRotationMatrix().transpose() *
                                 gt[j].q_W.normalized().toRotationMatrix()))
            .norm();
    angle_err.push_back(std::abs(imu_angle - gt_angle));
  }
  std::printf(
      "[ icub ] IMU dt %.2f–%.2f ms; %zu overlapping 1 s windows; |angle(ΔR) − angle(Vicon)| "
      "median %.4f rad, max %.4f rad\n",
      min_dt * 1e3, max_dt * 1e3, angle_err.size(), Quantile(angle_err, 0.5),
      Quantile(angle_err, 1.0));
  ASSERT_GE(angle_err.size(), 30u);
  EXPECT_LT(Quantile(angle_err, 0.5), 0.02);
  EXPECT_LT(Quantile(angle_err, 1.0), 0.05);
}

// Position and velocity prediction over 1 s against Vicon, from the Vicon state at the window
// start (IMU point via T_B_I, velocity by central differences), gyro bias from the first 0.5 s,
// accelerometer bias zero. Separates standing windows from walking ones (Vicon speed) to show
// how far the white-noise model of the calibration holds in motion.
TEST(IcubPreintegration, PositionPredictionStandingVsWalking) {
  VIKD_REQUIRE_SHARED("data/icub_walking/imu.csv");
  const Sequence seq = ReadSequence(::vikd::testing::SharedPath("data/icub_walking"));
  const Eigen::Isometry3d T_B_I = seq.calibration.imu.T_B_I;
  ImuNoiseParams params;
  params.gyroscope_noise_density = seq.calibration.imu.gyroscope_noise_density;
  params.accelerometer_noise_density = seq.calibration.imu.accelerometer_noise_density;
  Eigen::Vector3d b_g = Eigen::Vector3d::Zero();
  int n = 0;
  for (const ImuSample& s : seq.imu) {
    if (s.t_ns > seq.imu.front().t_ns + kSec / 2) break;
    b_g += s.gyro;
    ++n;
  }
  b_g /= n;
  const auto& gt = seq.groundtruth;
  auto imu_pose = [&](size_t k) {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = gt[k].q_W.normalized().toRotationMatrix();
    T.translation() = gt[k].p_W;
    return Eigen::Isometry3d(T * T_B_I);
  };
  std::vector<double> err_stand, err_walk, nees_stand, nees_walk;
  size_t j = 0;
  for (size_t i = 5; i + 5 < gt.size(); i += 10) {
    const Timestamp t_i = gt[i].t_ns;
    if (t_i < seq.imu.front().t_ns) continue;
    while (j < gt.size() && gt[j].t_ns < t_i + kSec) ++j;
    if (j + 5 >= gt.size() || gt[j].t_ns > seq.imu.back().t_ns) break;
    const Eigen::Isometry3d T_i = imu_pose(i), T_j = imu_pose(j);
    const Eigen::Vector3d v_i = (imu_pose(i + 3).translation() - imu_pose(i - 3).translation()) /
                                DeltaSeconds(gt[i - 3].t_ns, gt[i + 3].t_ns);
    ImuPreintegrator pre(params, Eigen::Vector3d::Zero(), b_g);
    pre.Integrate(seq.imu, t_i, gt[j].t_ns);
    NavState s;
    s.t_ns = t_i;
    s.q_W_I = Eigen::Quaterniond(T_i.linear());
    s.p_W_I = T_i.translation();
    s.v_W_I = v_i;
    s.b_g = b_g;
    const NavState p = pre.Predict(s);
    const double e = (p.p_W_I - T_j.translation()).norm();
    const double travelled = (T_j.translation() - T_i.translation()).norm();
    const Eigen::Matrix3d cov_p =
        T_i.linear() * pre.covariance().block<3, 3>(6, 6) * T_i.linear().transpose();
    const Eigen::Vector3d r = p.p_W_I - T_j.translation();
    const double nees = r.dot(cov_p.ldlt().solve(r));
    (travelled < 0.02 ? err_stand : err_walk).push_back(e);
    (travelled < 0.02 ? nees_stand : nees_walk).push_back(nees);
  }
  ASSERT_GE(err_stand.size(), 10u);
  ASSERT_GE(err_walk.size(), 10u);
  std::printf(
      "[ icub ] 1 s position prediction vs Vicon: standing %zu windows median %.3f m (NEES median "
      "%.1f, 3 expected), walking %zu windows median %.3f m (NEES median %.1f)\n",
      err_stand.size(), Quantile(err_stand, 0.5), Quantile(nees_stand, 0.5), err_walk.size(),
      Quantile(err_walk, 0.5), Quantile(nees_walk, 0.5));
  // What docs/RESULTS.md concludes from it: the calibration's white-noise densities are ~3.5x
  // too small in σ for 1 s of this IMU, standing and walking alike (measured NEES medians 34.5
  // and 42.9 against 3; position errors 0.070 / 0.079 m). The ranges guard the claim: a
  // covariance propagation that changed by ~1.5x in σ, or a frame or gravity error (metres),
  // crosses them.
  EXPECT_GT(Quantile(nees_stand, 0.5), 15.0);
  EXPECT_LT(Quantile(nees_stand, 0.5), 80.0);
  EXPECT_GT(Quantile(nees_walk, 0.5), 15.0);
  EXPECT_LT(Quantile(nees_walk, 0.5), 80.0);
  EXPECT_LT(Quantile(err_stand, 0.5), 0.11);
  EXPECT_LT(Quantile(err_walk, 0.5), 0.12);
}

}  // namespace
}  // namespace vikd
