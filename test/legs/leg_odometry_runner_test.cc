#include "vikd/legs/leg_odometry_runner.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include "synthetic_leg_motion.h"
#include "test_paths.h"
#include "vikd/core/error.h"

namespace vikd {
namespace {

using testing::BaseMotion;

const std::vector<std::string> kFeet = {"LF_FOOT", "RF_FOOT", "LH_FOOT", "RH_FOOT"};

// Synthetic logs: 400 Hz joints (q, dq, tau) and IMU, contact probabilities at 200 Hz. Legs LF
// and RH stay in stance; RF and LH swing between 0.1 and 0.2 s (foot lifted along a bump), so
// odometry must exclude them there.
struct SyntheticLogs {
  std::vector<std::string> joint_names;
  std::vector<JointState> joints;
  std::vector<std::string> contact_feet;
  std::vector<ContactState> contacts;
  std::vector<ImuSample> imu;
  std::vector<std::vector<bool>> stance;  // [joint sample][leg]
  LegLogs View() const { return {&joint_names, &joints, &contact_feet, &contacts, &imu}; }
};

bool Swinging(int leg, double t) { return (leg == 1 || leg == 2) && t > 0.1 && t < 0.2; }

SyntheticLogs MakeLogs(const RobotModel& robot, const Eigen::Isometry3d& T_B_I,
                       const BaseMotion& motion) {
  testing::StanceScenario scenario(robot, motion, testing::AnymalNominalStance());
  SyntheticLogs logs;
  logs.joint_names = robot.AllLegJointNames();
  logs.contact_feet = {"RH_FOOT", "LF_FOOT", "LH_FOOT", "RF_FOOT"};  // not the robot's order
  const double dt = 0.0025;
  for (int i = 0; i <= 120; ++i) {
    const double t = i * dt;
    JointState s;
    s.t_ns = FromSeconds(t);
    s.q.resize(12);
    s.dq.resize(12);
    s.tau.resize(12);
    std::vector<bool> stance(4);
    const Eigen::Matrix3d R_W_B = motion.R_W_B(t);
    for (int leg = 0; leg < 4; ++leg) {
      Eigen::VectorXd q, dq;
      stance[leg] = !Swinging(leg, t);
      EXPECT_TRUE(scenario.JointPositions(leg, t, &q));
      dq = scenario.JointVelocities(leg, t, q);
      if (!stance[leg]) {
        // Swing: the foot moves in B; joint velocities of a lifted foot, not of a fixed one.
        const double phase = (t - 0.1) / 0.1;
        const Eigen::Vector3d lift(0.0, 0.0, 0.05 * std::sin(M_PI * phase));
        Eigen::VectorXd q_swing;
        EXPECT_TRUE(robot.InverseKinematics(leg, scenario.FootInBase(leg, t) + lift, q, &q_swing));
        q = q_swing;
        dq = dq + Eigen::Vector3d(0.5, -1.0, 2.0);  // clearly not a stance leg's velocity
      }
      Eigen::Matrix<double, 3, Eigen::Dynamic> J;
      robot.FootPosition(leg, q, &J);
      // Stance legs hold a quarter of 50 kg against gravity; swing legs carry ~nothing.
      const Eigen::Vector3d f_B = R_W_B.transpose() * Eigen::Vector3d(0, 0, 0.25 * 50 * 9.81);
      const Eigen::Vector3d tau =
          stance[leg] ? Eigen::Vector3d(-J.transpose() * f_B) : Eigen::Vector3d(0.3, -0.2, 0.1);
      s.q.segment<3>(3 * leg) = q;
      s.dq.segment<3>(3 * leg) = dq;
      s.tau.segment<3>(3 * leg) = tau;
    }
    logs.joints.push_back(s);
    logs.stance.push_back(stance);
    ImuSample imu;
    imu.t_ns = s.t_ns;
    imu.gyro = T_B_I.linear().transpose() * motion.omega_B(t);
    imu.accel = (R_W_B * T_B_I.linear()).transpose() * Eigen::Vector3d(0, 0, 9.81);
    logs.imu.push_back(imu);
    if (i % 2 == 0) {
      ContactState c;
      c.t_ns = s.t_ns;
      c.values.resize(4);
      const int robot_leg_of_column[4] = {3, 0, 2, 1};
      for (int col = 0; col < 4; ++col)
        c.values[col] = stance[robot_leg_of_column[col]] ? 0.9 : 0.1;
      logs.contacts.push_back(c);
    }
  }
  return logs;
}

void ExpectRunMatchesTruth(const LegOdometryRun& run, const SyntheticLogs& logs,
                           const BaseMotion& motion, const Eigen::Isometry3d& T_B_I,
                           int max_contact_lag_samples) {
  ASSERT_EQ(run.sample_t_ns.size(), logs.joints.size());
  int mismatched = 0, false_stance = 0;
  for (size_t i = 0; i < run.contacts.size(); ++i) {
    for (int leg = 0; leg < 4; ++leg) {
      mismatched += run.contacts[i][leg].stance != logs.stance[i][leg];
      false_stance += run.contacts[i][leg].stance && !logs.stance[i][leg];
    }
  }
  // Contact sample at half the joint rate: a change is seen at most one joint sample late.
  EXPECT_LE(mismatched, 4 * max_contact_lag_samples);
  int checked = 0;
  for (const LegVelocityMeasurement& m : run.measurements) {
    const double t = ToSeconds(m.t_ns);
    // Skip the samples next to a contact change (held contact value may lag).
    if (std::abs(t - 0.1) < 0.006 || std::abs(t - 0.2) < 0.006) continue;
    EXPECT_LT((m.v_I - testing::TrueImuVelocityInImu(motion, T_B_I, t)).norm(), 1e-6) << "t " << t;
    EXPECT_EQ(m.num_legs_used, (t > 0.1 && t < 0.2) ? 2 : 4) << "t " << t;
    ++checked;
  }
  EXPECT_GT(checked, 100);
  // A swing leg held in stance by a late contact sample moves against the others: the
  // leave-one-out slip test must exclude exactly those.
  EXPECT_EQ(run.stats.leg_samples_rejected, false_stance);
}

TEST(LegOdometryRunnerTest, ProbabilityContactsFromCsvColumnsByName) {
  const RobotModel robot = RobotModel::FromUrdfFile(
      testing::SourcePath("data/robots/anymal_c_class.urdf"), "base", kFeet);
  const Eigen::Isometry3d T_B_I = robot.LinkPoseAtZero("imu_link");
  const BaseMotion motion;
  const SyntheticLogs logs = MakeLogs(robot, T_B_I, motion);
  LegOdometryRunOptions options;
  options.odometry.impact_noise_mps = 0.0;
  const LegOdometryRun run = RunLegOdometry(robot, T_B_I, logs.View(), options);
  ExpectRunMatchesTruth(run, logs, motion, T_B_I, 1);
  // Touchdowns at 0.2 s are flagged as impacts for impact_window_s.
  int impacts = 0;
  for (const auto& legs : run.contacts) impacts += legs[1].impact;
  EXPECT_GT(impacts, 5);
  EXPECT_LE(impacts, 13);  // 30 ms at 400 Hz
}

TEST(LegOdometryRunnerTest, TorqueContactsWithoutContactsCsv) {
  const RobotModel robot = RobotModel::FromUrdfFile(
      testing::SourcePath("data/robots/anymal_c_class.urdf"), "base", kFeet);
  const Eigen::Isometry3d T_B_I = robot.LinkPoseAtZero("imu_link");
  const BaseMotion motion;
  SyntheticLogs logs = MakeLogs(robot, T_B_I, motion);
  logs.contacts.clear();
  logs.contact_feet.clear();
  LegOdometryRunOptions options;
  options.contact.source = ContactOptions::Source::kTorque;
  options.contact.force_threshold_n = 40.0;
  options.contact.force_hysteresis_n = 20.0;
  options.odometry.impact_noise_mps = 0.0;
  const LegOdometryRun run = RunLegOdometry(robot, T_B_I, logs.View(), options);
  ExpectRunMatchesTruth(run, logs, motion, T_B_I, 0);
  // With the orientation given instead of the accelerometer tilt, the same.
  options.R_W_B_at = [&motion](Timestamp t) { return motion.R_W_B(ToSeconds(t)); };
  ExpectRunMatchesTruth(RunLegOdometry(robot, T_B_I, logs.View(), options), logs, motion, T_B_I, 0);
  // Torque source without tau columns is an input error.
  for (auto& s : logs.joints) s.tau.resize(0);
  EXPECT_THROW(RunLegOdometry(robot, T_B_I, logs.View(), options), InputError);
}

// A stance foot sliding in W (contact still reported) at 0.3 m/s, with realistic joint noise:
// the slip test must catch it almost always and rarely reject a foot that holds.
TEST(LegOdometryRunnerTest, SlipRejectionRatesWithJointNoise) {
  const RobotModel robot = RobotModel::FromUrdfFile(
      testing::SourcePath("data/robots/anymal_c_class.urdf"), "base", kFeet);
  const Eigen::Isometry3d T_B_I = robot.LinkPoseAtZero("imu_link");
  const BaseMotion motion;
  testing::StanceScenario scenario(robot, motion, testing::AnymalNominalStance());
  const double slip_speed = 0.3, t_slip0 = 0.05, t_slip1 = 0.25;
  auto slip = [&](double t) {  // displacement of the LF foot in W
    const double u = std::clamp(t, t_slip0, t_slip1) - t_slip0;
    return Eigen::Vector3d(slip_speed * u, 0.0, 0.0);
  };
  auto target = [&](int leg, double t) {
    Eigen::Vector3d p_W = scenario.FootInWorld(leg);
    if (leg == 0) p_W += slip(t);
    return Eigen::Vector3d(motion.R_W_B(t).transpose() * (p_W - motion.p_W_B(t)));
  };
  LegOdometryOptions options;
  std::mt19937 rng(77);
  std::normal_distribution<double> nq(0.0, options.noise.joint_position),
      ndq(0.0, options.noise.joint_velocity);
  LegOdometry odometry(robot, T_B_I, robot.AllLegJointNames(), options);
  std::vector<LegContact> contacts(4);
  for (auto& c : contacts) c.stance = true;
  int slip_samples = 0, slip_rejected = 0, hold_samples = 0, hold_rejected = 0;
  const double dt = 0.0025;
  for (int i = 0; i <= 120; ++i) {
    const double t = i * dt;
    JointState s;
    s.t_ns = FromSeconds(t);
    s.q.resize(12);
    s.dq.resize(12);
    for (int leg = 0; leg < 4; ++leg) {
      Eigen::VectorXd q;
      ASSERT_TRUE(robot.InverseKinematics(leg, target(leg, t), testing::AnymalNominalStance()[leg],
                                          &q, 1e-13, 200));
      const double h = 1e-5;
      Eigen::Matrix<double, 3, Eigen::Dynamic> J;
      robot.FootPosition(leg, q, &J);
      const Eigen::Vector3d r_dot = (target(leg, t + h) - target(leg, t - h)) / (2 * h);
      const Eigen::Vector3d dq = J.fullPivLu().solve(r_dot);
      for (int k = 0; k < 3; ++k) {
        s.q[3 * leg + k] = q[k] + nq(rng);
        s.dq[3 * leg + k] = dq[k] + ndq(rng);
      }
    }
    LegVelocityMeasurement m;
    ASSERT_TRUE(odometry.Process(s, contacts, T_B_I.linear().transpose() * motion.omega_B(t), &m));
    const bool slipping = t > t_slip0 + 1e-9 && t < t_slip1 - 1e-9;
    // At the slip's start and end the (central-difference) joint velocity sees half the slip.
    const bool boundary = std::abs(t - t_slip0) < 1e-9 || std::abs(t - t_slip1) < 1e-9;
    for (const LegVelocityContribution& c : m.legs) {
      if (c.leg == 0 && boundary) continue;
      if (c.leg == 0 && slipping) {
        ++slip_samples;
        slip_rejected += c.rejected;
      } else {
        ++hold_samples;
        hold_rejected += c.rejected;
      }
    }
    // The fused velocity stays on the truth within a few sigma.
    EXPECT_LT((m.v_I - testing::TrueImuVelocityInImu(motion, T_B_I, t)).norm(), 0.06) << "t " << t;
  }
  const double true_rate = static_cast<double>(slip_rejected) / slip_samples;
  const double false_rate = static_cast<double>(hold_rejected) / hold_samples;
  std::printf(
      "[synthetic slip 0.3 m/s] true rejection %.3f (%d samples), false rejection %.4f "
      "(%d samples)\n",
      true_rate, slip_samples, false_rate, hold_samples);
  EXPECT_GT(true_rate, 0.95);
  EXPECT_LT(false_rate, 0.01);
  EXPECT_GE(odometry.stats().leg_samples_rejected, slip_rejected + hold_rejected);
  EXPECT_LE(odometry.stats().leg_samples_rejected, slip_rejected + hold_rejected + 2);
}

TEST(LegOdometryRunnerTest, MissingInputsAreInputErrors) {
  const RobotModel robot = RobotModel::FromUrdfFile(
      testing::SourcePath("data/robots/anymal_c_class.urdf"), "base", kFeet);
  const Eigen::Isometry3d T_B_I = Eigen::Isometry3d::Identity();
  SyntheticLogs logs = MakeLogs(robot, T_B_I, BaseMotion());
  LegOdometryRunOptions options;
  SyntheticLogs no_foot = logs;
  no_foot.contact_feet[2] = "XX_FOOT";
  try {
    RunLegOdometry(robot, T_B_I, no_foot.View(), options);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "LH_FOOT");
  }
  SyntheticLogs no_imu = logs;
  no_imu.imu.clear();
  EXPECT_THROW(RunLegOdometry(robot, T_B_I, no_imu.View(), options), InputError);
  SyntheticLogs no_contacts = logs;
  no_contacts.contacts.clear();
  EXPECT_THROW(RunLegOdometry(robot, T_B_I, no_contacts.View(), options), InputError);
  std::string why;
  options.max_contact_age_s = 0.0;
  EXPECT_FALSE(options.IsValid(&why));
}

}  // namespace
}  // namespace vikd
