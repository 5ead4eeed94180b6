#include "vikd/legs/leg_odometry.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "synthetic_leg_motion.h"
#include "test_paths.h"
#include "vikd/core/error.h"

namespace vikd {
namespace {

using testing::AnymalNominalStance;
using testing::BaseMotion;
using testing::StanceScenario;
using testing::TrueImuVelocityInImu;

const std::vector<std::string> kAnymalFeet = {"LF_FOOT", "RF_FOOT", "LH_FOOT", "RH_FOOT"};

RobotModel ProjectRobot() {
  return RobotModel::FromUrdfFile(testing::SourcePath("data/robots/anymal_c_class.urdf"), "base",
                                  kAnymalFeet);
}

Eigen::Isometry3d ImuExtrinsics() {
  // Rotated and offset on purpose so that frame mistakes show.
  Eigen::Isometry3d T_B_I = Eigen::Isometry3d::Identity();
  T_B_I.linear() = (Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitZ()) *
                    Eigen::AngleAxisd(-0.3, Eigen::Vector3d::UnitX()))
                       .toRotationMatrix();
  T_B_I.translation() = Eigen::Vector3d(0.12, -0.05, 0.09);
  return T_B_I;
}

// Full joint row (names = robot.AllLegJointNames()) from per-leg vectors.
JointState MakeSample(const RobotModel& robot, Timestamp t, const std::vector<Eigen::VectorXd>& q,
                      const std::vector<Eigen::VectorXd>& dq) {
  JointState s;
  s.t_ns = t;
  const int n = static_cast<int>(robot.AllLegJointNames().size());
  s.q.resize(n);
  s.dq.resize(n);
  int col = 0;
  for (int leg = 0; leg < robot.NumLegs(); ++leg) {
    for (int k = 0; k < q[leg].size(); ++k, ++col) {
      s.q[col] = q[leg][k];
      s.dq[col] = dq[leg][k];
    }
  }
  return s;
}

std::vector<LegContact> AllStance(int n) {
  std::vector<LegContact> c(n);
  for (auto& l : c) l.stance = true;
  return c;
}

// Per leg, at several times: the stance-leg velocity equals the true IMU velocity.
void ExpectStanceVelocitiesMatchTruth(const RobotModel& robot,
                                      const std::vector<Eigen::VectorXd>& q_nominal,
                                      const Eigen::Isometry3d& T_B_I, const BaseMotion& motion,
                                      double duration_s) {
  StanceScenario scenario(robot, motion, q_nominal);
  for (int i = 0; i <= 10; ++i) {
    const double t = duration_s * i / 10.0;
    const Eigen::Vector3d omega_I = T_B_I.linear().transpose() * motion.omega_B(t);
    const Eigen::Vector3d v_true = TrueImuVelocityInImu(motion, T_B_I, t);
    for (int leg = 0; leg < robot.NumLegs(); ++leg) {
      Eigen::VectorXd q;
      ASSERT_TRUE(scenario.JointPositions(leg, t, &q)) << "leg " << leg << " t " << t;
      const Eigen::VectorXd dq = scenario.JointVelocities(leg, t, q);
      const Eigen::Vector3d v = StanceVelocityInImu(robot, leg, T_B_I, q, dq, omega_I);
      EXPECT_LT((v - v_true).norm(), 1e-6)
          << "leg " << leg << " t " << t << ": " << v.transpose() << " vs " << v_true.transpose();
    }
  }
}

TEST(LegOdometryTest, StanceVelocityEqualsTruthOnProjectRobot) {
  ExpectStanceVelocitiesMatchTruth(ProjectRobot(), AnymalNominalStance(), ImuExtrinsics(),
                                   BaseMotion(), 0.4);
}

TEST(LegOdometryTest, StanceVelocityEqualsTruthOnRealQuadrupeds) {
  VIKD_REQUIRE_SHARED("robots/anymal_c/anymal_c.urdf");
  VIKD_REQUIRE_SHARED("robots/unitree_a1/a1.urdf");
  VIKD_REQUIRE_SHARED("robots/unitree_go1/go1.urdf");
  const RobotModel anymal = RobotModel::FromUrdfFile(
      testing::SharedPath("robots/anymal_c/anymal_c.urdf"), "base", kAnymalFeet);
  // Real ANYmal joint axes differ per side: nominal stance found from the zero pose by IK to a
  // point below each hip.
  std::vector<Eigen::VectorXd> q_anymal;
  for (int leg = 0; leg < 4; ++leg) {
    const Eigen::Vector3d p0 = anymal.FootPosition(leg, Eigen::Vector3d::Zero());
    Eigen::VectorXd q;
    Eigen::Vector3d seed(0.0, leg < 2 ? 0.5 : -0.5, leg < 2 ? -1.0 : 1.0);
    // Try both knee directions; keep the one IK reaches (the file's axes decide the sign).
    Eigen::Vector3d target(p0.x(), p0.y(), -0.5);
    if (!anymal.InverseKinematics(leg, target, seed, &q)) {
      ASSERT_TRUE(anymal.InverseKinematics(leg, target, -seed, &q)) << "leg " << leg;
    }
    q_anymal.push_back(q);
  }
  ExpectStanceVelocitiesMatchTruth(anymal, q_anymal, Eigen::Isometry3d::Identity(), BaseMotion(),
                                   0.3);
  for (const char* urdf : {"robots/unitree_a1/a1.urdf", "robots/unitree_go1/go1.urdf"}) {
    const RobotModel unitree = RobotModel::FromUrdfFile(
        testing::SharedPath(urdf), "trunk", {"FR_foot", "FL_foot", "RR_foot", "RL_foot"});
    const Eigen::Vector3d q0(0.0, 0.8, -1.6);
    BaseMotion slow;
    slow.p0.z() = 0.3;
    slow.lin_velocity *= 0.5;
    slow.lin_amplitude *= 0.5;
    ExpectStanceVelocitiesMatchTruth(unitree, {q0, q0, q0, q0}, ImuExtrinsics(), slow, 0.3);
  }
}

TEST(LegOdometryTest, StanceVelocityEqualsTruthOnIcubLegs) {
  VIKD_REQUIRE_SHARED("robots/icub/iCubGenova04.urdf");
  const RobotModel icub = RobotModel::FromUrdfFile(
      testing::SharedPath("robots/icub/iCubGenova04.urdf"), "root_link", {"l_sole", "r_sole"});
  Eigen::VectorXd q0 = Eigen::VectorXd::Zero(6);
  q0[0] = 0.3;
  q0[3] = -0.6;
  q0[4] = -0.3;
  BaseMotion slow;
  slow.lin_velocity *= 0.3;
  slow.lin_amplitude *= 0.3;
  slow.yaw_rate = 0.2;
  ExpectStanceVelocitiesMatchTruth(icub, {q0, q0}, icub.LinkPoseAtZero("root_link_imu_frame"), slow,
                                   0.3);
}

// Base only rotating, feet fixed: the base origin has zero velocity only with the ω×r term.
TEST(LegOdometryTest, PureRotationNeedsOmegaCrossR) {
  const RobotModel robot = ProjectRobot();
  const BaseMotion motion = BaseMotion::PureRotation();
  StanceScenario scenario(robot, motion, AnymalNominalStance());
  for (double t : {0.05, 0.2, 0.35}) {
    const Eigen::Vector3d omega_B = motion.omega_B(t);
    ASSERT_GT(omega_B.norm(), 0.3);
    for (int leg = 0; leg < 4; ++leg) {
      Eigen::VectorXd q;
      ASSERT_TRUE(scenario.JointPositions(leg, t, &q));
      const Eigen::VectorXd dq = scenario.JointVelocities(leg, t, q);
      // T_B_I = identity: the measured velocity is the base origin's, which does not move.
      const Eigen::Vector3d v =
          StanceVelocityInImu(robot, leg, Eigen::Isometry3d::Identity(), q, dq, omega_B);
      EXPECT_LT(v.norm(), 1e-6) << "leg " << leg;
      Eigen::Matrix<double, 3, Eigen::Dynamic> J;
      robot.FootPosition(leg, q, &J);
      const Eigen::Vector3d v_without_rotation_term = -J * dq;
      EXPECT_GT(v_without_rotation_term.norm(), 0.05) << "leg " << leg;
      // ... which is exactly the missing ω × r.
      EXPECT_LT((v_without_rotation_term - omega_B.cross(robot.FootPosition(leg, q))).norm(), 1e-6);
      // An offset IMU does move: ω × p_B_I (in I).
      const Eigen::Isometry3d T_B_I = ImuExtrinsics();
      const Eigen::Vector3d v_I =
          StanceVelocityInImu(robot, leg, T_B_I, q, dq, T_B_I.linear().transpose() * omega_B);
      const Eigen::Vector3d expected =
          T_B_I.linear().transpose() * omega_B.cross(Eigen::Vector3d(T_B_I.translation()));
      EXPECT_LT((v_I - expected).norm(), 1e-6);
    }
  }
}

// Two-link planar leg (hip and knee about y, thigh l1, shank l2 along −z at zero).
constexpr char kPlanarLeg[] = R"(<robot name="planar">
  <link name="body"/><link name="thigh"/><link name="shank"/><link name="foot"/>
  <joint name="hip" type="revolute"><parent link="body"/><child link="thigh"/>
    <origin xyz="0.1 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <joint name="knee" type="revolute"><parent link="thigh"/><child link="shank"/>
    <origin xyz="0 0 -0.3" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <joint name="ankle" type="fixed"><parent link="shank"/><child link="foot"/>
    <origin xyz="0 0 -0.4" rpy="0 0 0"/></joint>
</robot>)";

TEST(LegOdometryTest, KnownValueTwoLinkPlanarLeg) {
  const RobotModel robot = RobotModel::FromUrdfString(kPlanarLeg, "body", {"foot"}, "planar");
  const double l1 = 0.3, l2 = 0.4, q1 = 0.5, q2 = -1.1, dq1 = 0.7, dq2 = -0.4;
  const double wy = 0.6;  // base pitching
  // Hand computation: rotation about +y by a maps (0,0,−l) to (−l sin a, 0, −l cos a).
  const Eigen::Vector3d r(0.1 - l1 * std::sin(q1) - l2 * std::sin(q1 + q2), 0.0,
                          -l1 * std::cos(q1) - l2 * std::cos(q1 + q2));
  const Eigen::Vector3d r_dot(-l1 * std::cos(q1) * dq1 - l2 * std::cos(q1 + q2) * (dq1 + dq2), 0.0,
                              l1 * std::sin(q1) * dq1 + l2 * std::sin(q1 + q2) * (dq1 + dq2));
  const Eigen::Vector3d omega(0.0, wy, 0.0);
  // ω × r for ω = (0, w, 0): (w r_z, 0, −w r_x).
  const Eigen::Vector3d expected = -r_dot - Eigen::Vector3d(wy * r.z(), 0.0, -wy * r.x());
  const Eigen::Vector3d v =
      StanceVelocityInImu(robot, 0, Eigen::Isometry3d::Identity(), Eigen::Vector2d(q1, q2),
                          Eigen::Vector2d(dq1, dq2), omega);
  EXPECT_TRUE(v.isApprox(expected, 1e-12)) << v.transpose() << " vs " << expected.transpose();
  EXPECT_TRUE(robot.FootPosition(0, Eigen::Vector2d(q1, q2)).isApprox(r, 1e-12));
}

// The analytic covariance matches Monte Carlo propagation of joint and gyro noise.
TEST(LegOdometryTest, CovarianceMatchesMonteCarlo) {
  const RobotModel robot = ProjectRobot();
  const Eigen::Isometry3d T_B_I = ImuExtrinsics();
  const Eigen::Vector3d q(0.1, 0.7, -1.3), dq(0.8, -1.5, 2.0), omega(0.4, -0.6, 1.1);
  LegNoise noise;
  noise.joint_position = 0.03;  // large so the position term matters
  noise.joint_velocity = 0.05;
  noise.omega_cov = Eigen::Vector3d(1e-3, 2e-3, 5e-4).asDiagonal();
  Eigen::Matrix3d cov;
  const Eigen::Vector3d v0 = StanceVelocityInImu(robot, 1, T_B_I, q, dq, omega, &noise, &cov);
  std::mt19937 rng(11);
  std::normal_distribution<double> n01(0.0, 1.0);
  const int N = 20000;
  Eigen::Matrix3d emp = Eigen::Matrix3d::Zero();
  for (int i = 0; i < N; ++i) {
    Eigen::Vector3d eq, edq, ew;
    for (int a = 0; a < 3; ++a) {
      eq[a] = noise.joint_position * n01(rng);
      edq[a] = noise.joint_velocity * n01(rng);
      ew[a] = std::sqrt(noise.omega_cov(a, a)) * n01(rng);
    }
    const Eigen::Vector3d e =
        StanceVelocityInImu(robot, 1, T_B_I, q + eq, dq + edq, omega + ew) - v0;
    emp += e * e.transpose() / N;
  }
  // 20000 samples: relative standard error of a variance ~1 %; allow 5 % of the largest entry.
  EXPECT_LT((emp - cov).cwiseAbs().maxCoeff(), 0.05 * cov.diagonal().maxCoeff())
      << "analytic\n"
      << cov << "\nempirical\n"
      << emp;
  // Without the joint-position term the covariance would be visibly smaller.
  LegNoise no_q = noise;
  no_q.joint_position = 0.0;
  Eigen::Matrix3d cov_no_q;
  StanceVelocityInImu(robot, 1, T_B_I, q, dq, omega, &no_q, &cov_no_q);
  EXPECT_GT((cov - cov_no_q).trace(), 0.2 * cov.trace());
}

TEST(LegOdometryTest, DisplacementFromKinematicsEqualsTruth) {
  const RobotModel robot = ProjectRobot();
  const Eigen::Isometry3d T_B_I = ImuExtrinsics();
  const BaseMotion motion;
  StanceScenario scenario(robot, motion, AnymalNominalStance());
  const double t0 = 0.1, t1 = 0.125;
  const Eigen::Matrix3d R0 = testing::TrueImuRotation(motion, T_B_I, t0);
  const Eigen::Matrix3d R1 = testing::TrueImuRotation(motion, T_B_I, t1);
  const Eigen::Vector3d d_true = R0.transpose() * (testing::TrueImuPosition(motion, T_B_I, t1) -
                                                   testing::TrueImuPosition(motion, T_B_I, t0));
  ASSERT_GT(d_true.norm(), 0.005);
  for (int leg = 0; leg < 4; ++leg) {
    Eigen::VectorXd q0, q1;
    ASSERT_TRUE(scenario.JointPositions(leg, t0, &q0));
    ASSERT_TRUE(scenario.JointPositions(leg, t1, &q1));
    const Eigen::Vector3d d =
        StanceDisplacementInImu(robot, leg, T_B_I, q0, q1, R0.transpose() * R1, t1 - t0);
    EXPECT_LT((d - d_true).norm(), 1e-10) << "leg " << leg;
  }
}

TEST(LegOdometryTest, ChiSquareQuantile) {
  // Table values of the chi-square distribution with 3 degrees of freedom.
  EXPECT_NEAR(ChiSquare3Quantile(0.95), 7.8147, 1e-3);
  EXPECT_NEAR(ChiSquare3Quantile(0.99), 11.3449, 1e-3);
  EXPECT_NEAR(ChiSquare3Quantile(0.999), 16.2662, 1e-3);
  EXPECT_NEAR(ChiSquare3Quantile(0.5), 2.3660, 1e-3);
}

TEST(LegOdometryTest, OptionsValidation) {
  LegOdometryOptions o;
  std::string why;
  EXPECT_TRUE(o.IsValid(&why)) << why;
  o.slip_gate_probability = 1.0;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_THAT(why, ::testing::HasSubstr("slip_gate_probability"));
  o = LegOdometryOptions();
  o.model_noise_mps = 0.0;
  EXPECT_FALSE(o.IsValid(&why));
  o = LegOdometryOptions();
  o.noise.joint_velocity = -1.0;
  EXPECT_FALSE(o.IsValid(&why));
  o = LegOdometryOptions();
  o.max_difference_dt_s = 0.0;
  EXPECT_FALSE(o.IsValid(&why));
}

// Streaming odometry on the synthetic motion: fused measurement equals the truth; stats count.
TEST(LegOdometryTest, StreamingBothSourcesMatchTruth) {
  const RobotModel robot = ProjectRobot();
  const Eigen::Isometry3d T_B_I = ImuExtrinsics();
  const BaseMotion motion;
  StanceScenario scenario(robot, motion, AnymalNominalStance());
  for (auto source : {LegOdometryOptions::VelocitySource::kJointVelocity,
                      LegOdometryOptions::VelocitySource::kKinematicDifference}) {
    LegOdometryOptions options;
    options.source = source;
    LegOdometry odometry(robot, T_B_I, robot.AllLegJointNames(), options);
    const double dt = 0.0025;
    int produced = 0;
    for (int i = 0; i <= 40; ++i) {
      const double t = i * dt;
      std::vector<Eigen::VectorXd> q(4), dq(4);
      for (int leg = 0; leg < 4; ++leg) {
        ASSERT_TRUE(scenario.JointPositions(leg, t, &q[leg]));
        dq[leg] = scenario.JointVelocities(leg, t, q[leg]);
      }
      const Eigen::Vector3d omega_I = T_B_I.linear().transpose() * motion.omega_B(t);
      LegVelocityMeasurement m;
      if (!odometry.Process(MakeSample(robot, FromSeconds(t), q, dq), AllStance(4), omega_I, &m)) {
        continue;
      }
      ++produced;
      EXPECT_EQ(m.num_legs_used, 4);
      if (source == LegOdometryOptions::VelocitySource::kJointVelocity) {
        EXPECT_EQ(m.t_ns, FromSeconds(t));
        EXPECT_LT((m.v_I - TrueImuVelocityInImu(motion, T_B_I, t)).norm(), 1e-6);
      } else {
        // Mean velocity over the interval in I(t0): the displacement over dt.
        const double t0 = ToSeconds(m.t_ns);
        EXPECT_NEAR(m.dt_s, dt, 1e-9);
        const Eigen::Matrix3d R0 = testing::TrueImuRotation(motion, T_B_I, t0);
        const Eigen::Vector3d d_true =
            R0.transpose() * (testing::TrueImuPosition(motion, T_B_I, t0 + dt) -
                              testing::TrueImuPosition(motion, T_B_I, t0));
        // The gyro rotation over the interval is a trapezoid of two rates: O(dt²) error.
        EXPECT_LT((m.v_I * m.dt_s - d_true).norm(), 1e-6);
      }
    }
    EXPECT_EQ(produced, source == LegOdometryOptions::VelocitySource::kJointVelocity ? 41 : 40);
    EXPECT_EQ(odometry.stats().samples, 41);
    EXPECT_EQ(odometry.stats().measurements, produced);
    EXPECT_EQ(odometry.stats().leg_samples_rejected, 0);
  }
}

TEST(LegOdometryTest, TimestampsMustIncrease) {
  const RobotModel robot = ProjectRobot();
  LegOdometry odometry(robot, Eigen::Isometry3d::Identity(), robot.AllLegJointNames(), {});
  const std::vector<Eigen::VectorXd> q = AnymalNominalStance();
  const std::vector<Eigen::VectorXd> dq(4, Eigen::Vector3d::Zero());
  LegVelocityMeasurement m;
  EXPECT_TRUE(
      odometry.Process(MakeSample(robot, 100, q, dq), AllStance(4), Eigen::Vector3d::Zero(), &m));
  EXPECT_THROW(
      odometry.Process(MakeSample(robot, 100, q, dq), AllStance(4), Eigen::Vector3d::Zero(), &m),
      InputError);
}

TEST(LegOdometryTest, MissingJointColumnThrows) {
  const RobotModel robot = ProjectRobot();
  std::vector<std::string> names = robot.AllLegJointNames();
  names.pop_back();
  EXPECT_THROW(LegOdometry(robot, Eigen::Isometry3d::Identity(), names, {}), InputError);
}

TEST(LegOdometryTest, SwingLegsAndImpactsAreHandled) {
  const RobotModel robot = ProjectRobot();
  LegOdometryOptions options;
  LegOdometry odometry(robot, Eigen::Isometry3d::Identity(), robot.AllLegJointNames(), options);
  const std::vector<Eigen::VectorXd> q = AnymalNominalStance();
  const std::vector<Eigen::VectorXd> dq(4, Eigen::Vector3d::Zero());
  std::vector<LegContact> contacts(4);
  LegVelocityMeasurement m;
  EXPECT_FALSE(
      odometry.Process(MakeSample(robot, 1, q, dq), contacts, Eigen::Vector3d::Zero(), &m));
  EXPECT_EQ(odometry.stats().samples_without_stance, 1);
  contacts[0].stance = true;
  ASSERT_TRUE(odometry.Process(MakeSample(robot, 2, q, dq), contacts, Eigen::Vector3d::Zero(), &m));
  const Eigen::Matrix3d cov_settled = m.cov;
  contacts[0].impact = true;
  ASSERT_TRUE(odometry.Process(MakeSample(robot, 3, q, dq), contacts, Eigen::Vector3d::Zero(), &m));
  EXPECT_EQ(m.num_legs_used, 1);
  EXPECT_TRUE(m.legs[0].impact);
  const double impact2 = options.impact_noise_mps * options.impact_noise_mps;
  EXPECT_TRUE((m.cov - cov_settled).isApprox(impact2 * Eigen::Matrix3d::Identity(), 1e-9));
  EXPECT_EQ(odometry.stats().leg_samples_impact, 1);
}

// Fusion: information-weighted mean; slip rejection leave-one-out and against an IMU prior.
TEST(LegOdometryTest, FusionIsInformationWeighted) {
  const RobotModel robot = ProjectRobot();
  LegOdometryOptions options;
  options.inflate_on_disagreement = false;
  LegOdometry odometry(robot, Eigen::Isometry3d::Identity(), robot.AllLegJointNames(), options);
  std::vector<LegVelocityContribution> legs(2);
  legs[0].leg = 0;
  legs[0].v_I = Eigen::Vector3d(0.1, 0.0, 0.0);
  legs[0].cov = Eigen::Vector3d(0.01, 0.04, 0.01).asDiagonal();
  legs[1].leg = 1;
  legs[1].v_I = Eigen::Vector3d(0.2, 0.1, 0.0);
  legs[1].cov = Eigen::Vector3d(0.03, 0.04, 0.01).asDiagonal();
  Eigen::Vector3d v;
  Eigen::Matrix3d cov;
  double inflation;
  ASSERT_TRUE(odometry.Fuse(&legs, nullptr, &v, &cov, &inflation));
  // x: weights 1/0.01 and 1/0.03 → (0.1·100 + 0.2·33.3)/(133.3) = 0.125; y: equal weights.
  EXPECT_NEAR(v.x(), (0.1 / 0.01 + 0.2 / 0.03) / (1 / 0.01 + 1 / 0.03), 1e-12);
  EXPECT_NEAR(v.y(), 0.05, 1e-12);
  EXPECT_NEAR(cov(0, 0), 1.0 / (1 / 0.01 + 1 / 0.03), 1e-12);
  EXPECT_NEAR(cov(1, 1), 0.02, 1e-12);
  EXPECT_DOUBLE_EQ(inflation, 1.0);
}

std::vector<LegVelocityContribution> NoisyLegs(int n, const Eigen::Vector3d& v, double sigma,
                                               std::mt19937* rng) {
  std::normal_distribution<double> noise(0.0, sigma);
  std::vector<LegVelocityContribution> legs(n);
  for (int k = 0; k < n; ++k) {
    legs[k].leg = k;
    legs[k].v_I = v + Eigen::Vector3d(noise(*rng), noise(*rng), noise(*rng));
    legs[k].cov = sigma * sigma * Eigen::Matrix3d::Identity();
  }
  return legs;
}

TEST(LegOdometryTest, SlippingLegRejectedLeaveOneOut) {
  const RobotModel robot = ProjectRobot();
  LegOdometry odometry(robot, Eigen::Isometry3d::Identity(), robot.AllLegJointNames(), {});
  std::mt19937 rng(21);
  const Eigen::Vector3d v_true(0.4, -0.1, 0.02);
  int false_rejections = 0, missed = 0;
  const int trials = 200;
  for (int i = 0; i < trials; ++i) {
    std::vector<LegVelocityContribution> legs = NoisyLegs(4, v_true, 0.02, &rng);
    const int slipping = i % 4;
    legs[slipping].v_I += Eigen::Vector3d(0.3, 0.2, 0.0);  // foot sliding at 0.36 m/s
    Eigen::Vector3d v;
    Eigen::Matrix3d cov;
    double inflation;
    ASSERT_TRUE(odometry.Fuse(&legs, nullptr, &v, &cov, &inflation));
    for (int k = 0; k < 4; ++k) {
      if (k == slipping && !legs[k].rejected) ++missed;
      if (k != slipping && legs[k].rejected) ++false_rejections;
    }
    if (legs[slipping].rejected) {
      EXPECT_LT((v - v_true).norm(), 0.1);
    }
  }
  EXPECT_EQ(missed, 0);
  // Gate p = 0.999 per test; a few sequential tests per sample.
  EXPECT_LE(false_rejections, 3);
  EXPECT_EQ(odometry.stats().leg_samples_evaluated, 4 * trials);
  EXPECT_EQ(odometry.stats().leg_samples_rejected, trials - missed + false_rejections);
  for (int k = 0; k < 4; ++k) EXPECT_GE(odometry.stats().rejected_per_leg[k], trials / 4);
}

TEST(LegOdometryTest, TwoLegsNeedThePriorToRejectButInflateWithout) {
  const RobotModel robot = ProjectRobot();
  LegOdometry odometry(robot, Eigen::Isometry3d::Identity(), robot.AllLegJointNames(), {});
  std::mt19937 rng(22);
  const Eigen::Vector3d v_true(0.4, -0.1, 0.02);
  std::vector<LegVelocityContribution> legs = NoisyLegs(2, v_true, 0.02, &rng);
  legs[1].v_I += Eigen::Vector3d(0.0, 0.5, 0.0);
  Eigen::Vector3d v;
  Eigen::Matrix3d cov;
  double inflation;
  // Without a prior it is ambiguous: both kept, covariance inflated by the spread.
  ASSERT_TRUE(odometry.Fuse(&legs, nullptr, &v, &cov, &inflation));
  EXPECT_FALSE(legs[0].rejected);
  EXPECT_FALSE(legs[1].rejected);
  EXPECT_GT(inflation, 10.0);
  EXPECT_GT(legs[0].slip_chi2, 16.0);
  // With an IMU-predicted velocity the slipping leg is identified.
  VelocityPrior prior;
  prior.v_I = v_true;
  prior.cov = 0.03 * 0.03 * Eigen::Matrix3d::Identity();
  ASSERT_TRUE(odometry.Fuse(&legs, &prior, &v, &cov, &inflation));
  EXPECT_FALSE(legs[0].rejected);
  EXPECT_TRUE(legs[1].rejected);
  EXPECT_LT((v - v_true).norm(), 0.06);
  EXPECT_DOUBLE_EQ(inflation, 1.0);
  // All legs disagreeing with the prior: no measurement.
  prior.v_I = v_true + Eigen::Vector3d(1.0, 0, 0);
  EXPECT_FALSE(odometry.Fuse(&legs, &prior, &v, &cov, &inflation));
}

}  // namespace
}  // namespace vikd
