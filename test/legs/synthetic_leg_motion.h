// Analytic base motion with stance feet fixed in W, for leg-odometry tests.
//
// The base translates and rotates smoothly; the feet stay where they were at t = 0. Joint angles
// come from inverse kinematics of the foot positions in B, joint velocities from q̇ = J⁺ ṙ with
// ṙ the numerical time derivative of the IK target (the geometric foot trajectory in B), so the
// ground truth does not use the velocity equation under test.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <Eigen/SVD>
#include <vector>

#include "vikd/core/so3.h"
#include "vikd/robot/robot_model.h"

namespace vikd::testing {

struct BaseMotion {
  Eigen::Vector3d lin_velocity = Eigen::Vector3d(0.3, 0.05, 0.0);  // constant part [m/s]
  Eigen::Vector3d lin_amplitude = Eigen::Vector3d(0.05, 0.04, 0.03);
  Eigen::Vector3d lin_frequency = Eigen::Vector3d(2.0, 1.5, 3.0);  // rad/s
  double yaw_rate = 0.4;                                           // rad/s
  Eigen::Vector3d rpy_amplitude = Eigen::Vector3d(0.06, 0.08, 0.0);
  Eigen::Vector3d rpy_frequency = Eigen::Vector3d(3.1, 2.5, 0.0);
  Eigen::Vector3d p0 = Eigen::Vector3d(0.2, -0.1, 0.55);
  double yaw0 = 0.3;

  Eigen::Vector3d p_W_B(double t) const {
    Eigen::Vector3d p = p0 + lin_velocity * t;
    for (int a = 0; a < 3; ++a) p[a] += lin_amplitude[a] * std::sin(lin_frequency[a] * t);
    return p;
  }
  Eigen::Vector3d v_W_B(double t) const {
    Eigen::Vector3d v = lin_velocity;
    for (int a = 0; a < 3; ++a) {
      v[a] += lin_amplitude[a] * lin_frequency[a] * std::cos(lin_frequency[a] * t);
    }
    return v;
  }
  Eigen::Matrix3d R_W_B(double t) const {
    const double roll = rpy_amplitude[0] * std::sin(rpy_frequency[0] * t);
    const double pitch = rpy_amplitude[1] * std::sin(rpy_frequency[1] * t);
    const double yaw = yaw0 + yaw_rate * t + rpy_amplitude[2] * std::sin(rpy_frequency[2] * t);
    return (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
            Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()) *
            Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()))
        .toRotationMatrix();
  }
  /// Angular velocity of B in B, by a central difference on SO(3) (error ~1e-10 rad/s).
  Eigen::Vector3d omega_B(double t) const {
    const double h = 1e-5;
    return so3::Log(Eigen::Matrix3d(R_W_B(t - h).transpose() * R_W_B(t + h))) / (2.0 * h);
  }
  static BaseMotion PureRotation() {
    BaseMotion m;
    m.lin_velocity.setZero();
    m.lin_amplitude.setZero();
    m.yaw_rate = 0.8;
    m.rpy_amplitude = Eigen::Vector3d(0.15, 0.12, 0.0);
    return m;
  }
};

/// Velocity of I in I for base motion m and extrinsics T_B_I.
inline Eigen::Vector3d TrueImuVelocityInImu(const BaseMotion& m, const Eigen::Isometry3d& T_B_I,
                                            double t) {
  const Eigen::Matrix3d R_W_B = m.R_W_B(t);
  const Eigen::Vector3d v_W_I =
      m.v_W_B(t) + R_W_B * m.omega_B(t).cross(Eigen::Vector3d(T_B_I.translation()));
  return (R_W_B * T_B_I.linear()).transpose() * v_W_I;
}

inline Eigen::Vector3d TrueImuPosition(const BaseMotion& m, const Eigen::Isometry3d& T_B_I,
                                       double t) {
  return m.p_W_B(t) + m.R_W_B(t) * T_B_I.translation();
}

inline Eigen::Matrix3d TrueImuRotation(const BaseMotion& m, const Eigen::Isometry3d& T_B_I,
                                       double t) {
  return m.R_W_B(t) * T_B_I.linear();
}

/// Feet fixed in W at their positions for configuration `q_nominal` (per leg) at t = 0.
class StanceScenario {
 public:
  StanceScenario(const RobotModel& robot, const BaseMotion& motion,
                 const std::vector<Eigen::VectorXd>& q_nominal)
      : robot_(robot), motion_(motion), q_nominal_(q_nominal) {
    for (int leg = 0; leg < robot.NumLegs(); ++leg) {
      p_W_feet_.push_back(motion.p_W_B(0.0) +
                          motion.R_W_B(0.0) * robot.FootPosition(leg, q_nominal[leg]));
    }
  }

  Eigen::Vector3d FootInBase(int leg, double t) const {
    return motion_.R_W_B(t).transpose() * (p_W_feet_[leg] - motion_.p_W_B(t));
  }

  /// Joint positions at t (IK seeded at the nominal configuration). Returns false if IK fails.
  bool JointPositions(int leg, double t, Eigen::VectorXd* q) const {
    return robot_.InverseKinematics(leg, FootInBase(leg, t), q_nominal_[leg], q, 1e-13, 200);
  }

  /// Joint velocities at t: q̇ = J⁺ ṙ, ṙ from a central difference of the IK target.
  Eigen::VectorXd JointVelocities(int leg, double t, const Eigen::VectorXd& q) const {
    const double h = 1e-5;
    const Eigen::Vector3d r_dot = (FootInBase(leg, t + h) - FootInBase(leg, t - h)) / (2 * h);
    Eigen::Matrix<double, 3, Eigen::Dynamic> J;
    robot_.FootPosition(leg, q, &J);
    return J.completeOrthogonalDecomposition().solve(r_dot);
  }

  const Eigen::Vector3d& FootInWorld(int leg) const { return p_W_feet_[leg]; }
  const BaseMotion& motion() const { return motion_; }

 private:
  const RobotModel& robot_;
  BaseMotion motion_;
  std::vector<Eigen::VectorXd> q_nominal_;
  std::vector<Eigen::Vector3d> p_W_feet_;
};

/// Project robot nominal "X" stance.
inline std::vector<Eigen::VectorXd> AnymalNominalStance() {
  return {Eigen::Vector3d(0.0, 0.6, -1.2), Eigen::Vector3d(0.0, 0.6, -1.2),
          Eigen::Vector3d(0.0, -0.6, 1.2), Eigen::Vector3d(0.0, -0.6, 1.2)};
}

}  // namespace vikd::testing
