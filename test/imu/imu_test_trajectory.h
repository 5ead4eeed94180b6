// Test helpers for the imu module and the IMU factors: an analytic C∞ trajectory with exact
// IMU samples, and small sample builders. Header-only, test code only.
//
// Trajectory (t in seconds):
//   p_W_I(t) = (1.5 sin(0.8 t), 0.7 sin(1.3 t + 0.4), 0.2 cos(2.1 t) + 1)
//   R_W_I(t) = Rz(γ(t)) Ry(β(t)) Rx(α(t)),  α = 0.3 sin(1.7 t), β = 0.25 sin(1.1 t + 0.3),
//              γ = 0.6 t + 0.2 sin(0.9 t)
// Body rate (exact): ω = Rxᵀ Ryᵀ γ̇ e_z + Rxᵀ β̇ e_y + α̇ e_x.  Specific force: Rᵀ(p̈ − g_W).
// Peak |a_W| ≈ 1.3 m/s², peak |ω| ≈ 0.9 rad/s: a gentle legged-robot-like motion.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>
#include <vector>

#include "vikd/core/types.h"

namespace vikd::testing {

class AnalyticTrajectory {
 public:
  explicit AnalyticTrajectory(double gravity = 9.81) : g_W_(0, 0, -gravity) {}

  Eigen::Vector3d Position(double t) const {
    return {1.5 * std::sin(0.8 * t), 0.7 * std::sin(1.3 * t + 0.4), 0.2 * std::cos(2.1 * t) + 1.0};
  }
  Eigen::Vector3d Velocity(double t) const {
    return {1.5 * 0.8 * std::cos(0.8 * t), 0.7 * 1.3 * std::cos(1.3 * t + 0.4),
            -0.2 * 2.1 * std::sin(2.1 * t)};
  }
  Eigen::Vector3d Acceleration(double t) const {
    return {-1.5 * 0.64 * std::sin(0.8 * t), -0.7 * 1.69 * std::sin(1.3 * t + 0.4),
            -0.2 * 4.41 * std::cos(2.1 * t)};
  }
  Eigen::Matrix3d Rotation(double t) const {
    return (Eigen::AngleAxisd(Gamma(t), Eigen::Vector3d::UnitZ()) *
            Eigen::AngleAxisd(Beta(t), Eigen::Vector3d::UnitY()) *
            Eigen::AngleAxisd(Alpha(t), Eigen::Vector3d::UnitX()))
        .toRotationMatrix();
  }
  Eigen::Vector3d BodyRate(double t) const {
    const Eigen::Matrix3d Rx =
        Eigen::AngleAxisd(Alpha(t), Eigen::Vector3d::UnitX()).toRotationMatrix();
    const Eigen::Matrix3d Ry =
        Eigen::AngleAxisd(Beta(t), Eigen::Vector3d::UnitY()).toRotationMatrix();
    return Rx.transpose() * Ry.transpose() * Eigen::Vector3d(0, 0, GammaDot(t)) +
           Rx.transpose() * Eigen::Vector3d(0, BetaDot(t), 0) + Eigen::Vector3d(AlphaDot(t), 0, 0);
  }
  Eigen::Vector3d SpecificForce(double t) const {
    return Rotation(t).transpose() * (Acceleration(t) - g_W_);
  }

  /// Exact (noise-free) sample at t [ns], plus constant biases.
  ImuSample Sample(Timestamp t_ns, const Eigen::Vector3d& b_a = Eigen::Vector3d::Zero(),
                   const Eigen::Vector3d& b_g = Eigen::Vector3d::Zero()) const {
    const double t = ToSeconds(t_ns);
    ImuSample s;
    s.t_ns = t_ns;
    s.gyro = BodyRate(t) + b_g;
    s.accel = SpecificForce(t) + b_a;
    return s;
  }

  /// Samples every period_ns over [t0_ns, t1_ns] (both included when on the grid).
  std::vector<ImuSample> Samples(Timestamp t0_ns, Timestamp t1_ns, Timestamp period_ns,
                                 const Eigen::Vector3d& b_a = Eigen::Vector3d::Zero(),
                                 const Eigen::Vector3d& b_g = Eigen::Vector3d::Zero()) const {
    std::vector<ImuSample> out;
    for (Timestamp t = t0_ns; t <= t1_ns; t += period_ns) out.push_back(Sample(t, b_a, b_g));
    return out;
  }

  NavState State(Timestamp t_ns, const Eigen::Vector3d& b_a = Eigen::Vector3d::Zero(),
                 const Eigen::Vector3d& b_g = Eigen::Vector3d::Zero()) const {
    const double t = ToSeconds(t_ns);
    NavState s;
    s.t_ns = t_ns;
    s.p_W_I = Position(t);
    s.q_W_I = Eigen::Quaterniond(Rotation(t));
    s.v_W_I = Velocity(t);
    s.b_a = b_a;
    s.b_g = b_g;
    return s;
  }

 private:
  static double Alpha(double t) { return 0.3 * std::sin(1.7 * t); }
  static double AlphaDot(double t) { return 0.3 * 1.7 * std::cos(1.7 * t); }
  static double Beta(double t) { return 0.25 * std::sin(1.1 * t + 0.3); }
  static double BetaDot(double t) { return 0.25 * 1.1 * std::cos(1.1 * t + 0.3); }
  static double Gamma(double t) { return 0.6 * t + 0.2 * std::sin(0.9 * t); }
  static double GammaDot(double t) { return 0.6 + 0.2 * 0.9 * std::cos(0.9 * t); }

  Eigen::Vector3d g_W_;
};

/// A sample with constant-in-time measurements.
inline ImuSample ConstantSample(Timestamp t_ns, const Eigen::Vector3d& gyro,
                                const Eigen::Vector3d& accel) {
  ImuSample s;
  s.t_ns = t_ns;
  s.gyro = gyro;
  s.accel = accel;
  return s;
}

/// Rotation error Log(R_aᵀ R_b) norm [rad].
inline double RotationErrorRad(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b) {
  return a.angularDistance(b);
}

}  // namespace vikd::testing
