// FG-IK on the real iCub walking recordings (../shared/data/icub_walking*), against plain leg
// odometry dead reckoning: stance-leg velocities integrated with gyro-propagated orientation
// from the first ground-truth pose, no fusion. Fusing the IMU must do clearly better.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <string>

#include "test_paths.h"
#include "vikd/core/so3.h"
#include "vikd/evaluation/evaluate.h"
#include "vikd/io/sequence.h"
#include "vikd/legs/leg_odometry_runner.h"
#include "vikd/robot/robot_model.h"
#include "vikd/runner/estimator_runner.h"
#include "vikd/runner/presets.h"
#include "vikd/runner/sequence_inputs.h"

namespace vikd {
namespace {

namespace ev = evaluation;

double Ape(const Sequence& seq, const ev::Trajectory& est) {
  return ev::Evaluate(ev::TrajectoryFromGroundTruth(seq.groundtruth, "groundtruth"), est,
                      ev::EvaluationOptions())
      .ape.rmse;
}

ev::Trajectory LegDeadReckoning(const Sequence& seq) {
  const Calibration& c = seq.calibration;
  const RobotModel robot = RobotModel::FromUrdfFile(c.robot.urdf, c.robot.base_frame, c.robot.feet);
  LegOdometryRunOptions lo;
  lo.contact.source = ContactOptions::Source::kForce;
  lo.contact.force_threshold_n = c.contacts.threshold_n;
  lo.contact.force_hysteresis_n = c.contacts.hysteresis_n;
  lo.odometry.noise.joint_position = c.joints.position_noise;
  lo.odometry.noise.joint_velocity = c.joints.velocity_noise;
  lo.imu_slip_gate = false;  // plain leg odometry: the IMU only gives the rotation
  Eigen::Vector3d b_g = Eigen::Vector3d::Zero();
  int n = 0;
  for (const ImuSample& s : seq.imu) {
    if (s.t_ns > seq.imu.front().t_ns + FromSeconds(0.5)) break;
    b_g += s.gyro;
    ++n;
  }
  b_g /= n;
  lo.gyro_bias = b_g;
  const LegOdometryRun run = RunLegOdometry(robot, c.imu.T_B_I, LegLogsOf(seq), lo);
  // Start from the ground-truth pose at the first IMU sample.
  const GroundTruthState& g0 = seq.groundtruth.front();
  Eigen::Isometry3d T_W_B = Eigen::Isometry3d::Identity();
  T_W_B.linear() = g0.q_W.toRotationMatrix();
  T_W_B.translation() = g0.p_W;
  Eigen::Isometry3d T_W_I = T_W_B * c.imu.T_B_I;
  const Eigen::Isometry3d T_I_G = ImuToGroundTruthFrame(c);
  ev::Trajectory out;
  out.name = "leg dead reckoning";
  size_t m = 0;
  Eigen::Vector3d v_I = Eigen::Vector3d::Zero();
  for (size_t k = 1; k < seq.imu.size(); ++k) {
    const ImuSample& a = seq.imu[k - 1];
    const ImuSample& b = seq.imu[k];
    if (a.t_ns < g0.t_ns) continue;
    while (m < run.measurements.size() && run.measurements[m].t_ns <= a.t_ns) {
      v_I = run.measurements[m++].v_I;
    }
    const double dt = DeltaSeconds(a.t_ns, b.t_ns);
    T_W_I.translation() += T_W_I.linear() * v_I * dt;
    T_W_I.linear() = T_W_I.linear() * so3::Exp(Eigen::Vector3d((a.gyro - b_g) * dt));
    const Eigen::Isometry3d T_W_G = T_W_I * T_I_G;
    out.poses.push_back(ev::StampedPose::FromIsometry(b.t_ns, T_W_G));
  }
  return out;
}

void CheckSequence(const std::string& name, double bound_m) {
  const Sequence seq = ReadSequence(testing::SharedPath("data/" + name));
  const double dr = Ape(seq, LegDeadReckoning(seq));
  EstimatorConfig plain;
  std::string why;
  ASSERT_TRUE(MakePreset("FG-IK", &plain, &why)) << why;
  EstimatorConfig tuned = plain;
  ApplyConfigYaml(testing::SourcePath("data/config/icub_walking.yaml"), &tuned);
  const RunResult r_plain = RunEstimator(seq, plain);
  const double fg_plain = Ape(seq, ev::TrajectoryFromPoses(r_plain.final_G, "FG-IK"));
  const RunResult r = RunEstimator(seq, tuned);
  const double fg = Ape(seq, ev::TrajectoryFromPoses(r.final_G, "FG-IK icub"));
  std::printf(
      "[ %s ] APE: leg dead reckoning %.4f m, FG-IK defaults %.4f m, FG-IK with "
      "data/config/icub_walking.yaml %.4f m\n",
      name.c_str(), dr, fg_plain, fg);
  EXPECT_EQ(r.statistics.Get("reinitializations"), 0);
  // The defaults integrate dq, which the iCub drives under-report on the hip pitch joints
  // (gain 0.93-0.94): a user without the file is told which key to set.
  EXPECT_GE(r_plain.statistics.Get("leg_dq_joints_disagreeing"), 1.0);
  EXPECT_LT(r_plain.statistics.Get("leg_dq_worst_gain"), 0.96);
  const auto& events = r_plain.statistics.events;
  EXPECT_TRUE(std::any_of(events.begin(), events.end(), [](const std::string& e) {
    return e.find("leg_velocity_source: kinematic_difference") != std::string::npos;
  }));
  for (const std::string& e : r.statistics.events) {
    EXPECT_EQ(e.find("leg_velocity_source"), std::string::npos) << "the file sets the key: " << e;
  }
  EXPECT_LT(fg, bound_m);
  EXPECT_LT(fg, 0.9 * dr) << "fusion must beat plain leg odometry";
}

TEST(IcubFgIk, ShortWalkBeatsLegDeadReckoning) {
  VIKD_REQUIRE_SHARED("data/icub_walking_short/imu.csv");
  CheckSequence("icub_walking_short", 0.045);
}

TEST(IcubFgIk, LongWalkBeatsLegDeadReckoning) {
  VIKD_REQUIRE_SHARED("data/icub_walking/imu.csv");
  CheckSequence("icub_walking", 0.045);
}

}  // namespace
}  // namespace vikd
