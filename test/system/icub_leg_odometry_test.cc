// Leg odometry on the real iCub walking recording (../shared/data/icub_walking, see its README):
// base velocity from the stance legs against Vicon, and the two velocity sources (recorded dq vs
// forward-kinematics differences) over the walking bouts.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "test_paths.h"
#include "vikd/core/so3.h"
#include "vikd/io/sequence.h"
#include "vikd/legs/leg_odometry_runner.h"
#include "vikd/runner/sequence_inputs.h"

namespace vikd {
namespace {

constexpr char kSequence[] = "data/icub_walking";

struct Loaded {
  Sequence seq;
  RobotModel robot;
};

Loaded Load() {
  Sequence seq = ReadSequence(testing::SharedPath(kSequence));
  RobotModel robot = RobotModel::FromUrdfFile(
      seq.calibration.robot.urdf, seq.calibration.robot.base_frame, seq.calibration.robot.feet);
  return {std::move(seq), std::move(robot)};
}

LegOdometryRunOptions OptionsFrom(const Calibration& calib,
                                  LegOdometryOptions::VelocitySource source) {
  LegOdometryRunOptions o;
  EXPECT_EQ(calib.contacts.type, ContactCalibration::Type::kForce);
  o.contact.source = ContactOptions::Source::kForce;
  o.contact.force_threshold_n = calib.contacts.threshold_n;
  o.contact.force_hysteresis_n = calib.contacts.hysteresis_n;
  o.odometry.source = source;
  o.odometry.noise.joint_position = calib.joints.position_noise;
  o.odometry.noise.joint_velocity = calib.joints.velocity_noise;
  // Per-sample gyro noise: density × √rate.
  const double sigma_w = calib.imu.gyroscope_noise_density * std::sqrt(calib.imu.rate_hz);
  o.odometry.noise.omega_cov = sigma_w * sigma_w * Eigen::Matrix3d::Identity();
  // The IMU slip gate with the accelerometer density inflated 10x, as in
  // data/config/icub_walking.yaml: at the density measured standing, the walking pelvis IMU's
  // short-term velocity prediction rejects 5 % of good stance samples.
  o.tracker.accelerometer_noise_density = 10.0 * calib.imu.accelerometer_noise_density;
  return o;
}

// Ground-truth pose of B at t by interpolation (linear position, slerp rotation).
bool GroundTruthAt(const std::vector<GroundTruthState>& gt, Timestamp t, Eigen::Vector3d* p,
                   Eigen::Quaterniond* q) {
  const auto it = std::lower_bound(
      gt.begin(), gt.end(), t, [](const GroundTruthState& s, Timestamp x) { return s.t_ns < x; });
  if (it == gt.end() || it == gt.begin()) return false;
  const GroundTruthState& b = *it;
  const GroundTruthState& a = *(it - 1);
  const double u = static_cast<double>(t - a.t_ns) / static_cast<double>(b.t_ns - a.t_ns);
  *p = (1 - u) * a.p_W + u * b.p_W;
  *q = a.q_W.slerp(u, b.q_W);
  return true;
}

// Velocity of B in B from an IMU-frame measurement: v_B = R_B_I v_I − ω_B × p_B_I.
Eigen::Vector3d BaseVelocity(const LegVelocityMeasurement& m, const Eigen::Isometry3d& T_B_I,
                             const Eigen::Vector3d& omega_I) {
  const Eigen::Vector3d omega_B = T_B_I.linear() * omega_I;
  return T_B_I.linear() * m.v_I - omega_B.cross(Eigen::Vector3d(T_B_I.translation()));
}

Eigen::Vector3d GyroAt(const std::vector<ImuSample>& imu, Timestamp t) {
  const auto it = std::lower_bound(imu.begin(), imu.end(), t,
                                   [](const ImuSample& s, Timestamp x) { return s.t_ns < x; });
  if (it == imu.begin()) return imu.front().gyro;
  if (it == imu.end()) return imu.back().gyro;
  const ImuSample& b = *it;
  const ImuSample& a = *(it - 1);
  const double u = static_cast<double>(t - a.t_ns) / static_cast<double>(b.t_ns - a.t_ns);
  return (1 - u) * a.gyro + u * b.gyro;
}

TEST(IcubLegOdometryTest, ImuFrameFromCalibrationMatchesUrdf) {
  VIKD_REQUIRE_SHARED(kSequence);
  const Loaded d = Load();
  EXPECT_EQ(d.robot.NumLegs(), 2);
  const Eigen::Isometry3d T_B_I = d.robot.LinkPoseAtZero("root_link_imu_frame");
  EXPECT_TRUE(d.seq.calibration.imu.T_B_I.isApprox(T_B_I, 1e-12));
}

// Base velocity from the stance legs against Vicon over 0.1 s windows, per axis in B. The
// sequence README reports 0.028, 0.019, 0.011 m/s (x, y, z) for this protocol (bias not
// removed, mean over the feet in contact, 50/20 N force hysteresis) from an independent
// implementation; Vicon noise and timing jitter dominate below 0.2 s. We allow ~25 % above it.
TEST(IcubLegOdometryTest, StanceVelocityAgreesWithVicon) {
  VIKD_REQUIRE_SHARED(kSequence);
  const Loaded d = Load();
  const Sequence& seq = d.seq;
  const Eigen::Isometry3d& T_B_I = seq.calibration.imu.T_B_I;
  const LegOdometryRun run = RunLegOdometry(
      d.robot, T_B_I, LegLogsOf(seq),
      OptionsFrom(seq.calibration, LegOdometryOptions::VelocitySource::kJointVelocity));
  ASSERT_GT(run.measurements.size(), seq.joints.samples.size() * 9 / 10);
  // Velocity of B per measurement.
  std::vector<Timestamp> t_leg;
  std::vector<Eigen::Vector3d> v_leg;
  for (const LegVelocityMeasurement& m : run.measurements) {
    t_leg.push_back(m.t_ns);
    v_leg.push_back(BaseVelocity(m, T_B_I, GyroAt(seq.imu, m.t_ns)));
  }
  const std::vector<GroundTruthState>& gt = seq.groundtruth;
  Eigen::Vector3d sum_sq = Eigen::Vector3d::Zero(), sig_sq = Eigen::Vector3d::Zero();
  int windows = 0;
  size_t j = 0;
  for (size_t k = 0; k < gt.size(); ++k) {
    while (j < gt.size() && gt[j].t_ns < gt[k].t_ns + FromSeconds(0.1)) ++j;
    if (j >= gt.size()) break;
    const double dt = DeltaSeconds(gt[k].t_ns, gt[j].t_ns);
    if (dt > 0.13) continue;  // Vicon gap
    const Eigen::Quaterniond q_mid = gt[k].q_W.slerp(0.5, gt[j].q_W);
    const Eigen::Vector3d v_vicon_B = q_mid.conjugate() * ((gt[j].p_W - gt[k].p_W) / dt);
    const auto lo = std::lower_bound(t_leg.begin(), t_leg.end(), gt[k].t_ns);
    const auto hi = std::upper_bound(t_leg.begin(), t_leg.end(), gt[j].t_ns);
    const int n = static_cast<int>(hi - lo);
    if (n < 0.8 * dt / 0.0105) continue;  // leg measurements must cover the window
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (auto it = lo; it != hi; ++it) mean += v_leg[it - t_leg.begin()];
    mean /= n;
    sum_sq += (mean - v_vicon_B).cwiseAbs2();
    sig_sq += v_vicon_B.cwiseAbs2();
    ++windows;
  }
  ASSERT_GT(windows, 3000);
  const Eigen::Vector3d rms = (sum_sq / windows).cwiseSqrt();
  const Eigen::Vector3d signal = (sig_sq / windows).cwiseSqrt();
  std::printf(
      "[icub_walking] stance-leg base velocity vs Vicon, 0.1 s windows (%d): RMS error x %.4f "
      "y %.4f z %.4f m/s (signal RMS %.4f %.4f %.4f); rejected leg-samples %lld of %lld, "
      "impact leg-samples %lld\n",
      windows, rms.x(), rms.y(), rms.z(), signal.x(), signal.y(), signal.z(),
      static_cast<long long>(run.stats.leg_samples_rejected),
      static_cast<long long>(run.stats.leg_samples_evaluated),
      static_cast<long long>(run.stats.leg_samples_impact));
  EXPECT_LT(rms.x(), 0.035);
  EXPECT_LT(rms.y(), 0.025);
  EXPECT_LT(rms.z(), 0.015);
  // Meaningful: the error is well below the motion itself in the walking directions.
  EXPECT_LT(rms.y(), 0.3 * signal.y());
}

// Walking bouts from Vicon: stretches where the base moves > 3 cm/s (0.5 s windows), > 2 s long.
std::vector<std::pair<Timestamp, Timestamp>> WalkingBouts(const std::vector<GroundTruthState>& gt) {
  std::vector<std::pair<Timestamp, Timestamp>> bouts;
  bool moving = false;
  Timestamp start = 0, last_moving = 0;
  size_t j = 0;
  for (size_t k = 0; k < gt.size(); ++k) {
    while (j < gt.size() && gt[j].t_ns < gt[k].t_ns + FromSeconds(0.5)) ++j;
    if (j >= gt.size()) break;
    const double dt = DeltaSeconds(gt[k].t_ns, gt[j].t_ns);
    const Eigen::Vector3d dp = gt[j].p_W - gt[k].p_W;
    const bool m = Eigen::Vector2d(dp.x(), dp.y()).norm() / dt > 0.03;
    if (m && !moving) start = gt[k].t_ns;
    if (m) last_moving = gt[j].t_ns;
    if (!m && moving && gt[k].t_ns > last_moving) {
      if (DeltaSeconds(start, last_moving) > 2.0) bouts.emplace_back(start, last_moving);
      moving = false;
      continue;
    }
    moving = m || (moving && gt[k].t_ns <= last_moving);
  }
  if (moving && DeltaSeconds(start, last_moving) > 2.0) bouts.emplace_back(start, last_moving);
  return bouts;
}

// Displacement ratio (integrated leg displacement along the true one / true length) per bout,
// orientation from Vicon so that only the translation from the legs is tested. Recorded dq is a
// filtered estimate and under-reports motion; FK differences telescope the encoder positions.
TEST(IcubLegOdometryTest, JointVelocityVersusKinematicDifference) {
  VIKD_REQUIRE_SHARED(kSequence);
  const Loaded d = Load();
  const Sequence& seq = d.seq;
  const Eigen::Isometry3d& T_B_I = seq.calibration.imu.T_B_I;
  const auto bouts = WalkingBouts(seq.groundtruth);
  ASSERT_GE(bouts.size(), 4u);
  ASSERT_LE(bouts.size(), 6u);
  std::vector<std::vector<double>> ratios(2), coverage(2);
  for (int s = 0; s < 2; ++s) {
    const auto source = s == 0 ? LegOdometryOptions::VelocitySource::kJointVelocity
                               : LegOdometryOptions::VelocitySource::kKinematicDifference;
    // Raw velocity sources, as in the figures: no IMU slip gate, which would drop
    // samples and lower the covered time.
    LegOdometryRunOptions options = OptionsFrom(seq.calibration, source);
    options.imu_slip_gate = false;
    const LegOdometryRun run = RunLegOdometry(d.robot, T_B_I, LegLogsOf(seq), options);
    for (const auto& [ta, tb] : bouts) {
      Eigen::Vector3d p_a, p_b;
      Eigen::Quaterniond q_a, q_b;
      ASSERT_TRUE(GroundTruthAt(seq.groundtruth, ta, &p_a, &q_a));
      ASSERT_TRUE(GroundTruthAt(seq.groundtruth, tb, &p_b, &q_b));
      // Displacement of I (what the legs measure) in W from Vicon.
      const Eigen::Vector3d true_d =
          (p_b + q_b * T_B_I.translation()) - (p_a + q_a * T_B_I.translation());
      Eigen::Vector3d integrated = Eigen::Vector3d::Zero();
      double covered_s = 0.0;
      for (size_t k = 0; k + 1 < run.measurements.size(); ++k) {
        const LegVelocityMeasurement& m = run.measurements[k];
        if (m.t_ns < ta || m.t_ns >= tb) continue;
        // kJointVelocity: hold until the next measurement; kKinematicDifference: its interval.
        const double dt = s == 0 ? DeltaSeconds(m.t_ns, run.measurements[k + 1].t_ns) : m.dt_s;
        if (dt > 0.05) continue;
        Eigen::Vector3d p;
        Eigen::Quaterniond q_W_B;
        if (!GroundTruthAt(seq.groundtruth, m.t_ns, &p, &q_W_B)) continue;
        integrated += (q_W_B * T_B_I.linear()) * m.v_I * dt;
        covered_s += dt;
      }
      const Eigen::Vector2d t2(true_d.x(), true_d.y());
      const Eigen::Vector2d i2(integrated.x(), integrated.y());
      ratios[s].push_back(i2.dot(t2) / t2.squaredNorm());
      coverage[s].push_back(covered_s / DeltaSeconds(ta, tb));
    }
  }
  for (size_t b = 0; b < bouts.size(); ++b) {
    std::printf(
        "[icub_walking] bout %zu (%.1f-%.1f s): displacement ratio dq %.3f, FK difference %.3f "
        "(time covered %.3f, %.3f)\n",
        b, DeltaSeconds(seq.joints.samples.front().t_ns, bouts[b].first),
        DeltaSeconds(seq.joints.samples.front().t_ns, bouts[b].second), ratios[0][b], ratios[1][b],
        coverage[0][b], coverage[1][b]);
    // Measured (see docs/legs.md): dq 0.83-0.93, FK difference 0.92-0.98 at the calibration's
    // 50 N threshold; the bounds leave a few percent for platform differences.
    EXPECT_GT(ratios[0][b], 0.78);
    EXPECT_LT(ratios[0][b], 0.97);
    EXPECT_GT(ratios[1][b], 0.88);
    EXPECT_LT(ratios[1][b], 1.03);
  }
  // On average FK differences recover clearly more of the motion than the filtered dq (in single
  // bouts either can win by a little: foot rolling at light load affects both).
  double mean_dq = 0.0, mean_fk = 0.0;
  for (size_t b = 0; b < bouts.size(); ++b) {
    mean_dq += ratios[0][b] / bouts.size();
    mean_fk += ratios[1][b] / bouts.size();
  }
  std::printf("[icub_walking] mean displacement ratio: dq %.3f, FK difference %.3f\n", mean_dq,
              mean_fk);
  EXPECT_GT(mean_fk, mean_dq + 0.02);
}

}  // namespace
}  // namespace vikd
