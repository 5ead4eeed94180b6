#include "vikd/robot/robot_model.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <iterator>
#include <random>
#include <string>
#include <vector>

#include "test_paths.h"
#include "vikd/core/error.h"

namespace vikd {
namespace {

using ::testing::HasSubstr;
using Jacobian = Eigen::Matrix<double, 3, Eigen::Dynamic>;

const std::vector<std::string> kAnymalFeet = {"LF_FOOT", "RF_FOOT", "LH_FOOT", "RH_FOOT"};
const std::vector<std::string> kUnitreeFeet = {"FR_foot", "FL_foot", "RR_foot", "RL_foot"};

std::string ProjectUrdf() { return testing::SourcePath("data/robots/anymal_c_class.urdf"); }

RobotModel ProjectRobot() { return RobotModel::FromUrdfFile(ProjectUrdf(), "base", kAnymalFeet); }

// A random joint vector inside the limits (or ±π for unlimited joints), margins kept.
Eigen::VectorXd RandomLegQ(const RobotModel& robot, int leg, std::mt19937* rng) {
  const auto& names = robot.LegJointNames(leg);
  Eigen::VectorXd q(names.size());
  for (size_t k = 0; k < names.size(); ++k) {
    double lo, hi;
    robot.JointLimits(names[k], &lo, &hi);
    if (!(lo < hi) || !std::isfinite(lo) || !std::isfinite(hi)) {
      lo = -M_PI;
      hi = M_PI;
    }
    const double margin = 0.05 * (hi - lo);
    q[k] = std::uniform_real_distribution<double>(lo + margin, hi - margin)(*rng);
  }
  return q;
}

Jacobian NumericJacobian(const RobotModel& robot, int leg, const Eigen::VectorXd& q) {
  const double h = 1e-6;
  Jacobian J(3, q.size());
  for (int k = 0; k < q.size(); ++k) {
    Eigen::VectorXd qp = q, qm = q;
    qp[k] += h;
    qm[k] -= h;
    J.col(k) = (robot.FootPosition(leg, qp) - robot.FootPosition(leg, qm)) / (2 * h);
  }
  return J;
}

// Checks the analytic Jacobian against central differences at random configurations.
void ExpectJacobianMatchesNumeric(const RobotModel& robot, unsigned seed) {
  std::mt19937 rng(seed);
  for (int leg = 0; leg < robot.NumLegs(); ++leg) {
    for (int trial = 0; trial < 20; ++trial) {
      const Eigen::VectorXd q = RandomLegQ(robot, leg, &rng);
      Jacobian J;
      const Eigen::Vector3d p = robot.FootPosition(leg, q, &J);
      EXPECT_TRUE(p.isApprox(robot.FootPosition(leg, q)));
      ASSERT_EQ(J.cols(), q.size());
      const Jacobian J_num = NumericJacobian(robot, leg, q);
      EXPECT_LT((J - J_num).cwiseAbs().maxCoeff(), 1e-8)
          << robot.FootNames()[leg] << " trial " << trial << "\nanalytic\n"
          << J << "\nnumeric\n"
          << J_num;
    }
  }
}

TEST(RobotModelTest, ProjectUrdfHasFourThreeJointLegs) {
  const RobotModel robot = ProjectRobot();
  EXPECT_EQ(robot.name(), "anymal_c_class");
  EXPECT_EQ(robot.base_frame(), "base");
  ASSERT_EQ(robot.NumLegs(), 4);
  EXPECT_EQ(robot.FootNames(), kAnymalFeet);
  EXPECT_EQ(robot.LegJointNames(0), (std::vector<std::string>{"LF_HAA", "LF_HFE", "LF_KFE"}));
  EXPECT_EQ(robot.LegJointNames(3), (std::vector<std::string>{"RH_HAA", "RH_HFE", "RH_KFE"}));
  EXPECT_EQ(robot.AllLegJointNames().size(), 12u);
  EXPECT_TRUE(robot.HasLink("imu_link"));
  EXPECT_TRUE(robot.HasJoint("LF_KFE"));
  EXPECT_FALSE(robot.HasLink("no_such_link"));
  EXPECT_FALSE(robot.HasJoint("no_such_joint"));
  double lo, hi;
  robot.JointLimits("LF_HAA", &lo, &hi);
  EXPECT_LT(lo, 0.0);
  EXPECT_GT(hi, 0.0);
}

// The foot frame turns with the leg: at q = 0 it is the link pose at zero, and its angular
// velocity (from central differences of R_B_F) is the sum of the revolute joints' axes in B
// times their rates, which is what a rolling foot integrates.
TEST(RobotModelTest, FootOrientationMatchesZeroPoseAndJointAxes) {
  const RobotModel robot = ProjectRobot();
  for (int leg = 0; leg < robot.NumLegs(); ++leg) {
    const Eigen::Matrix3d R0 = robot.FootOrientation(leg, Eigen::Vector3d::Zero());
    EXPECT_TRUE(R0.isApprox(robot.LinkPoseAtZero(kAnymalFeet[leg]).linear(), 1e-12));
  }
  std::mt19937 rng(11);
  const double h = 1e-6;
  for (int leg = 0; leg < robot.NumLegs(); ++leg) {
    const Eigen::VectorXd q = RandomLegQ(robot, leg, &rng);
    const Eigen::Vector3d dq(0.3, -1.1, 2.0);
    const Eigen::Matrix3d Rp = robot.FootOrientation(leg, q + h * dq);
    const Eigen::Matrix3d Rm = robot.FootOrientation(leg, q - h * dq);
    const Eigen::AngleAxisd turn(Rp * Rm.transpose());
    const Eigen::Vector3d omega_B = turn.angle() * turn.axis() / (2 * h);
    // Here every joint turns about the B y axis except HAA (x): the shank pitch rate is
    // dq_HFE + dq_KFE about the HAA-rotated y axis, and the roll rate is dq_HAA about x.
    const double haa = q[0];
    const Eigen::Vector3d expected =
        Eigen::Vector3d(dq[0], 0.0, 0.0) +
        (dq[1] + dq[2]) * Eigen::Vector3d(0.0, std::cos(haa), std::sin(haa));
    EXPECT_LT((omega_B - expected).norm(), 1e-6)
        << kAnymalFeet[leg] << ": " << omega_B.transpose() << " vs " << expected.transpose();
    const Eigen::Matrix3d R = robot.FootOrientation(leg, q);
    EXPECT_LT((R.transpose() * R - Eigen::Matrix3d::Identity()).norm(), 1e-12);
  }
}

// Known value: at q = 0 every leg hangs straight down; the foot is the sum of the offsets.
TEST(RobotModelTest, ProjectUrdfForwardKinematicsAtZero) {
  const RobotModel robot = ProjectRobot();
  const Eigen::Vector3d p_LF = robot.FootPosition(0, Eigen::Vector3d::Zero());
  EXPECT_TRUE(p_LF.isApprox(
      Eigen::Vector3d(0.2999 + 0.0599, 0.104 + 0.08381 + 0.1003 - 0.013, -0.285 - 0.349), 1e-12))
      << p_LF.transpose();
  const Eigen::Vector3d p_RH = robot.FootPosition(3, Eigen::Vector3d::Zero());
  EXPECT_TRUE(p_RH.isApprox(Eigen::Vector3d(-p_LF.x(), -p_LF.y(), p_LF.z()), 1e-12));
  // Knee at 90°: the shank points along the thigh's −x... i.e. a rotation about +y by +π/2
  // takes (0,0,−l) to (−l,0,0).
  const Eigen::Vector3d p_bent = robot.FootPosition(0, Eigen::Vector3d(0, 0, M_PI / 2));
  EXPECT_NEAR(p_bent.x(), 0.2999 + 0.0599 - 0.349, 1e-12);
  EXPECT_NEAR(p_bent.z(), -0.285, 1e-12);
}

TEST(RobotModelTest, ProjectUrdfSensorFrames) {
  const RobotModel robot = ProjectRobot();
  bool moves = true;
  const Eigen::Isometry3d T_B_I = robot.LinkPoseAtZero("imu_link", &moves);
  EXPECT_FALSE(moves);
  EXPECT_GT(T_B_I.translation().norm(), 0.01);  // offset from the base origin on purpose
  EXPECT_TRUE(T_B_I.linear().isApprox(Eigen::Matrix3d::Identity()));
  const Eigen::Isometry3d T_B_C =
      robot.LinkPoseAtZero("depth_camera_front_color_optical_frame", &moves);
  EXPECT_FALSE(moves);
  // Optical axes: z forward pitched 30° down, x right, y down-ish.
  const double c = std::cos(M_PI / 6), s = std::sin(M_PI / 6);
  EXPECT_TRUE(T_B_C.linear().col(2).isApprox(Eigen::Vector3d(c, 0, -s), 1e-9));
  EXPECT_TRUE(T_B_C.linear().col(0).isApprox(Eigen::Vector3d(0, -1, 0), 1e-9));
  EXPECT_TRUE(T_B_C.linear().col(1).isApprox(Eigen::Vector3d(-s, 0, -c), 1e-9));
  EXPECT_GT(T_B_C.translation().x(), 0.4);
  EXPECT_NEAR(T_B_C.linear().determinant(), 1.0, 1e-12);
  robot.LinkPoseAtZero("LF_SHANK", &moves);
  EXPECT_TRUE(moves);
  // The foot frame at zero agrees with FootPosition at zero.
  EXPECT_TRUE(robot.LinkPoseAtZero("RF_FOOT").translation().isApprox(
      robot.FootPosition(1, Eigen::Vector3d::Zero()), 1e-12));
}

TEST(RobotModelTest, JacobianMatchesNumericOnProjectUrdf) {
  ExpectJacobianMatchesNumeric(ProjectRobot(), 1);
}

TEST(RobotModelTest, JacobianMatchesNumericOnRealAnymalC) {
  VIKD_REQUIRE_SHARED("robots/anymal_c/anymal_c.urdf");
  const RobotModel robot = RobotModel::FromUrdfFile(
      testing::SharedPath("robots/anymal_c/anymal_c.urdf"), "base", kAnymalFeet);
  ASSERT_EQ(robot.NumLegs(), 4);
  EXPECT_EQ(robot.LegJointNames(2), (std::vector<std::string>{"LH_HAA", "LH_HFE", "LH_KFE"}));
  ExpectJacobianMatchesNumeric(robot, 2);
  // The real camera frame exists and is rigidly attached to the base.
  bool moves = true;
  robot.LinkPoseAtZero("depth_camera_front_color_optical_frame", &moves);
  EXPECT_FALSE(moves);
}

TEST(RobotModelTest, JacobianMatchesNumericOnUnitreeA1) {
  VIKD_REQUIRE_SHARED("robots/unitree_a1/a1.urdf");
  const RobotModel robot = RobotModel::FromUrdfFile(
      testing::SharedPath("robots/unitree_a1/a1.urdf"), "trunk", kUnitreeFeet);
  EXPECT_EQ(robot.LegJointNames(0),
            (std::vector<std::string>{"FR_hip_joint", "FR_thigh_joint", "FR_calf_joint"}));
  ExpectJacobianMatchesNumeric(robot, 3);
  // `base` is the parent of `trunk` through a fixed joint: a link above B works too.
  bool moves = true;
  const Eigen::Isometry3d T = robot.LinkPoseAtZero("base", &moves);
  EXPECT_FALSE(moves);
  EXPECT_TRUE(T.isApprox(Eigen::Isometry3d::Identity()));
}

TEST(RobotModelTest, JacobianMatchesNumericOnUnitreeGo1) {
  VIKD_REQUIRE_SHARED("robots/unitree_go1/go1.urdf");
  const RobotModel robot = RobotModel::FromUrdfFile(
      testing::SharedPath("robots/unitree_go1/go1.urdf"), "trunk", kUnitreeFeet);
  ASSERT_EQ(robot.NumLegs(), 4);
  ExpectJacobianMatchesNumeric(robot, 4);
}

TEST(RobotModelTest, JacobianMatchesNumericOnIcubBiped) {
  VIKD_REQUIRE_SHARED("robots/icub/iCubGenova04.urdf");
  const RobotModel robot = RobotModel::FromUrdfFile(
      testing::SharedPath("robots/icub/iCubGenova04.urdf"), "root_link", {"l_sole", "r_sole"});
  ASSERT_EQ(robot.NumLegs(), 2);
  EXPECT_EQ(robot.LegJointNames(0),
            (std::vector<std::string>{"l_hip_pitch", "l_hip_roll", "l_hip_yaw", "l_knee",
                                      "l_ankle_pitch", "l_ankle_roll"}));
  EXPECT_EQ(robot.LegJointNames(1).size(), 6u);
  ExpectJacobianMatchesNumeric(robot, 5);
  bool moves = true;
  robot.LinkPoseAtZero("root_link_imu_frame", &moves);
  EXPECT_FALSE(moves);
  // The head IMU sits behind the torso and neck joints.
  robot.LinkPoseAtZero("imu_frame", &moves);
  EXPECT_TRUE(moves);
  // Standing iCub: the soles are about 0.6 m below the pelvis at zero.
  EXPECT_LT(robot.FootPosition(0, Eigen::VectorXd::Zero(6)).z(), -0.4);
}

// Prismatic and continuous joints, plus a fixed joint with a rotation in the middle.
constexpr char kMixedUrdf[] = R"(<?xml version="1.0"?>
<robot name="mixed">
  <link name="root"/>
  <link name="body"/>
  <link name="slider"/>
  <link name="wheel"/>
  <link name="tilted"/>
  <link name="tip"/>
  <link name="other"/>
  <joint name="root_to_body" type="fixed">
    <parent link="root"/><child link="body"/><origin xyz="0 0 1" rpy="0 0 0"/>
  </joint>
  <joint name="lift" type="prismatic">
    <parent link="body"/><child link="slider"/><origin xyz="0.1 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 -2"/><limit lower="-0.2" upper="0.3" effort="1" velocity="1"/>
  </joint>
  <joint name="spin" type="continuous">
    <parent link="slider"/><child link="wheel"/><origin xyz="0 0 -0.5" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
  </joint>
  <joint name="wheel_to_tilted" type="fixed">
    <parent link="wheel"/><child link="tilted"/><origin xyz="0.2 0 0" rpy="0 1.5707963267948966 0"/>
  </joint>
  <joint name="tilted_to_tip" type="fixed">
    <parent link="tilted"/><child link="tip"/><origin xyz="0 0 0.3" rpy="0 0 0"/>
  </joint>
  <joint name="root_to_other" type="fixed">
    <parent link="root"/><child link="other"/><origin xyz="1 0 0" rpy="0 0 0"/>
  </joint>
</robot>)";

TEST(RobotModelTest, PrismaticAndContinuousJoints) {
  const RobotModel robot = RobotModel::FromUrdfString(kMixedUrdf, "body", {"tip"}, "mixed.urdf");
  ASSERT_EQ(robot.LegJointNames(0), (std::vector<std::string>{"lift", "spin"}));
  double lo, hi;
  robot.JointLimits("spin", &lo, &hi);
  EXPECT_TRUE(std::isinf(lo) && lo < 0);
  EXPECT_TRUE(std::isinf(hi) && hi > 0);
  robot.JointLimits("lift", &lo, &hi);
  EXPECT_DOUBLE_EQ(lo, -0.2);
  EXPECT_DOUBLE_EQ(hi, 0.3);
  // Hand computation: the slider moves along −z (axis normalised), the wheel spins about z, the
  // tip is 0.2 + 0.3 = 0.5 m from the wheel axis (the tilted frame's z is the wheel's x).
  const double d = 0.1, psi = 0.7;
  Jacobian J;
  const Eigen::Vector3d p = robot.FootPosition(0, Eigen::Vector2d(d, psi), &J);
  const Eigen::Vector3d expected(0.1 + 0.5 * std::cos(psi), 0.5 * std::sin(psi), -d - 0.5);
  EXPECT_TRUE(p.isApprox(expected, 1e-12)) << p.transpose();
  EXPECT_TRUE(J.col(0).isApprox(Eigen::Vector3d(0, 0, -1), 1e-12));
  EXPECT_TRUE(
      J.col(1).isApprox(Eigen::Vector3d(-0.5 * std::sin(psi), 0.5 * std::cos(psi), 0), 1e-12));
  ExpectJacobianMatchesNumeric(robot, 6);
  // A link that is not below the base (on a sibling branch) still has a pose at zero.
  const Eigen::Isometry3d T_B_other = robot.LinkPoseAtZero("other");
  EXPECT_TRUE(T_B_other.translation().isApprox(Eigen::Vector3d(1, 0, -1)));
}

TEST(RobotModelTest, InverseKinematicsRoundTripProjectUrdf) {
  const RobotModel robot = ProjectRobot();
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> noise(-0.15, 0.15);
  // Nominal "X" stance; targets from perturbed configurations, seeds at the nominal stance.
  const std::vector<Eigen::Vector3d> nominal = {
      {0.0, 0.6, -1.2}, {0.0, 0.6, -1.2}, {0.0, -0.6, 1.2}, {0.0, -0.6, 1.2}};
  for (int leg = 0; leg < 4; ++leg) {
    for (int trial = 0; trial < 20; ++trial) {
      const Eigen::Vector3d q_true =
          nominal[leg] + Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
      const Eigen::Vector3d target = robot.FootPosition(leg, q_true);
      Eigen::VectorXd q;
      ASSERT_TRUE(robot.InverseKinematics(leg, target, nominal[leg], &q));
      EXPECT_LT((robot.FootPosition(leg, q) - target).norm(), 1e-9);
      // A 3-DoF leg has a unique solution on the seed's knee branch.
      EXPECT_LT((q - q_true).cwiseAbs().maxCoeff(), 1e-6) << "leg " << leg;
    }
  }
}

TEST(RobotModelTest, InverseKinematicsRedundantIcubLeg) {
  VIKD_REQUIRE_SHARED("robots/icub/iCubGenova04.urdf");
  const RobotModel robot = RobotModel::FromUrdfFile(
      testing::SharedPath("robots/icub/iCubGenova04.urdf"), "root_link", {"l_sole", "r_sole"});
  std::mt19937 rng(8);
  std::uniform_real_distribution<double> noise(-0.1, 0.1);
  for (int leg = 0; leg < 2; ++leg) {
    Eigen::VectorXd seed = Eigen::VectorXd::Zero(6);
    seed[3] = -0.5;  // knee bent
    seed[0] = 0.25;
    seed[4] = -0.25;
    for (int trial = 0; trial < 10; ++trial) {
      Eigen::VectorXd q_true = seed;
      for (int k = 0; k < 6; ++k) q_true[k] += noise(rng);
      const Eigen::Vector3d target = robot.FootPosition(leg, q_true);
      Eigen::VectorXd q;
      ASSERT_TRUE(robot.InverseKinematics(leg, target, seed, &q));
      EXPECT_LT((robot.FootPosition(leg, q) - target).norm(), 1e-9);
      for (int k = 0; k < 6; ++k) {
        double lo, hi;
        robot.JointLimits(robot.LegJointNames(leg)[k], &lo, &hi);
        EXPECT_GE(q[k], lo);
        EXPECT_LE(q[k], hi);
      }
    }
  }
}

TEST(RobotModelTest, InverseKinematicsUnreachableTargetFails) {
  const RobotModel robot = ProjectRobot();
  Eigen::VectorXd q;
  const Eigen::Vector3d seed(0.0, 0.6, -1.2);
  EXPECT_FALSE(robot.InverseKinematics(0, Eigen::Vector3d(0.3, 0.2, -2.0), seed, &q));
  // The returned best effort respects the joint limits.
  ASSERT_EQ(q.size(), 3);
  for (int k = 0; k < 3; ++k) {
    double lo, hi;
    robot.JointLimits(robot.LegJointNames(0)[k], &lo, &hi);
    EXPECT_GE(q[k], lo);
    EXPECT_LE(q[k], hi);
  }
}

TEST(RobotModelTest, InverseKinematicsRespectsJointLimits) {
  const RobotModel robot = ProjectRobot();
  double lo, hi;
  robot.JointLimits("LF_HAA", &lo, &hi);
  // A target that needs more abduction than the upper HAA limit allows.
  const Eigen::Vector3d target = robot.FootPosition(0, Eigen::Vector3d(hi + 0.3, 0.6, -1.2));
  Eigen::VectorXd q;
  EXPECT_FALSE(robot.InverseKinematics(0, target, Eigen::Vector3d(0.0, 0.6, -1.2), &q));
  EXPECT_LE(q[0], hi);
}

TEST(RobotModelTest, MapJointsByNameAnyOrder) {
  const RobotModel robot = ProjectRobot();
  std::vector<std::string> names = robot.AllLegJointNames();
  std::mt19937 rng(3);
  std::shuffle(names.begin(), names.end(), rng);
  names.insert(names.begin() + 2, "unrelated_joint");
  const JointIndexMap map = robot.MapJoints(names);
  ASSERT_EQ(map.leg_columns.size(), 4u);
  Eigen::VectorXd row(names.size());
  for (int i = 0; i < row.size(); ++i) row[i] = 0.01 * i;
  for (int leg = 0; leg < 4; ++leg) {
    const Eigen::VectorXd q = RobotModel::LegVector(map, leg, row);
    ASSERT_EQ(q.size(), 3);
    for (int k = 0; k < 3; ++k) {
      EXPECT_EQ(names[map.leg_columns[leg][k]], robot.LegJointNames(leg)[k]);
      EXPECT_DOUBLE_EQ(q[k], row[map.leg_columns[leg][k]]);
    }
  }
}

TEST(RobotModelTest, MapJointsMissingJointThrows) {
  const RobotModel robot = ProjectRobot();
  std::vector<std::string> names = robot.AllLegJointNames();
  names.erase(std::find(names.begin(), names.end(), "LH_KFE"));
  try {
    robot.MapJoints(names, "my_joints.csv");
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), "my_joints.csv");
    EXPECT_THAT(e.what(), HasSubstr("LH_KFE"));
  }
}

TEST(RobotModelTest, CopyAndMoveKeepTheModel) {
  const RobotModel robot = ProjectRobot();
  RobotModel copy = robot;
  RobotModel moved = std::move(copy);
  RobotModel assigned = RobotModel::FromUrdfString(kMixedUrdf, "body", {"tip"});
  assigned = moved;
  const Eigen::Vector3d q(0.1, 0.5, -1.0);
  EXPECT_TRUE(assigned.FootPosition(2, q).isApprox(robot.FootPosition(2, q)));
  EXPECT_EQ(moved.NumLegs(), 4);
}

TEST(RobotModelErrorTest, MissingFile) {
  const std::string path = testing::TempDir("robot_missing") + "/nope.urdf";
  try {
    RobotModel::FromUrdfFile(path, "base", kAnymalFeet);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), path);
    EXPECT_THAT(e.what(), HasSubstr("nope.urdf"));
  }
}

TEST(RobotModelErrorTest, MalformedXml) {
  try {
    RobotModel::FromUrdfString("<robot name='x'><link name='a'></robot", "a", {"a"}, "bad.urdf");
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), "bad.urdf");
    EXPECT_THAT(e.what(), HasSubstr("not a valid URDF"));
  }
}

// Found by fuzzing (fuzz/urdf): urdfdom accepts a joint whose parent is its own child link, and
// the walk from the foot up to the base then never ended (a hang that also grew memory).
TEST(RobotModelErrorTest, AJointLoopIsRejected) {
  std::ifstream in(ProjectUrdf());
  std::string xml((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const std::string from =
      "<joint name=\"RF_KFE\" type=\"revolute\">\n    <parent link=\"RF_THIGH\"/>";
  const size_t at = xml.find(from);
  ASSERT_NE(at, std::string::npos);
  xml.replace(at, from.size(),
              "<joint name=\"RF_KFE\" type=\"revolute\">\n    <parent link=\"RF_SHANK\"/>");
  try {
    RobotModel::FromUrdfString(xml, "base", kAnymalFeet, "loop.urdf");
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), "loop.urdf");
    EXPECT_THAT(e.what(), HasSubstr("the URDF's joints form a loop"));
    EXPECT_THAT(e.what(), HasSubstr("RF_KFE"));
  }
}

TEST(RobotModelErrorTest, UnknownBaseFrame) {
  try {
    RobotModel::FromUrdfFile(ProjectUrdf(), "trunk", kAnymalFeet);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), ProjectUrdf());
    EXPECT_EQ(e.field(), "base_frame");
    EXPECT_THAT(e.what(), HasSubstr("trunk"));
  }
}

TEST(RobotModelErrorTest, UnknownFootFrame) {
  try {
    RobotModel::FromUrdfFile(ProjectUrdf(), "base", {"LF_FOOT", "XX_FOOT"});
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "feet");
    EXPECT_THAT(e.what(), HasSubstr("XX_FOOT"));
    EXPECT_THAT(e.what(), HasSubstr("anymal_c_class.urdf"));
  }
}

TEST(RobotModelErrorTest, FootNotBelowBase) {
  // "other" hangs from the root, not from "body".
  try {
    RobotModel::FromUrdfString(kMixedUrdf, "body", {"tip", "other"}, "mixed.urdf");
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), "mixed.urdf");
    EXPECT_THAT(e.what(), HasSubstr("'other' is not below the base frame 'body'"));
  }
  // A leg link as base: the other feet are not below it.
  EXPECT_THROW(RobotModel::FromUrdfFile(ProjectUrdf(), "LF_THIGH", kAnymalFeet), InputError);
}

TEST(RobotModelErrorTest, DuplicateOrEmptyFeet) {
  EXPECT_THROW(RobotModel::FromUrdfFile(ProjectUrdf(), "base", {"LF_FOOT", "LF_FOOT"}), InputError);
  EXPECT_THROW(RobotModel::FromUrdfFile(ProjectUrdf(), "base", {}), InputError);
  EXPECT_THROW(RobotModel::FromUrdfFile(ProjectUrdf(), "base", {"base"}), InputError);
}

TEST(RobotModelErrorTest, UnsupportedJointTypeOnChain) {
  constexpr char kFloating[] = R"(<robot name="f">
    <link name="a"/><link name="b"/>
    <joint name="free" type="floating"><parent link="a"/><child link="b"/></joint>
  </robot>)";
  try {
    RobotModel::FromUrdfString(kFloating, "a", {"b"}, "floating.urdf");
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr("floating"));
    EXPECT_THAT(e.what(), HasSubstr("free"));
  }
}

TEST(RobotModelErrorTest, UnknownLinkOrJointInQueries) {
  const RobotModel robot = ProjectRobot();
  EXPECT_THROW(robot.LinkPoseAtZero("camera_that_does_not_exist"), InputError);
  double lo, hi;
  EXPECT_THROW(robot.JointLimits("imu_joint", &lo, &hi), InputError);  // fixed, not movable
  EXPECT_THROW(robot.JointLimits("nope", &lo, &hi), InputError);
}

}  // namespace
}  // namespace vikd
