// Base motion of the simulated robot: the operator's command plan (segments of walking,
// turning, side-stepping, backing up and standing) and the C4-smooth base trajectory built from
// it, whose exact derivatives drive the simulated IMU.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <vector>

#include "vikd/simulation/bspline.h"
#include "vikd/simulation/random.h"
#include "vikd/simulation/scenario.h"

namespace vikd {
namespace sim {

/// The mine's tunnel network as the polyline the robot follows (passages and rooms).
struct MineRoute {
  struct Segment {
    Eigen::Vector2d a = Eigen::Vector2d::Zero(), b = Eigen::Vector2d::Zero();
    double width = 4.0;   // wall-to-wall [m]
    double height = 3.5;  // floor-to-ceiling [m]
    bool room = false;
  };
  std::vector<Segment> segments;
  std::vector<double> start_s;  // arc length at each segment start

  double Length() const;
  /// Point at arc length s (clamped), and the index of its segment.
  Eigen::Vector2d PointAt(double s, int* segment = nullptr) const;
  /// Arc length of the closest route point to p; searches segments [hint−2, hint+3] when hint ≥ 0.
  double Project(const Eigen::Vector2d& p, int* segment, int hint = -1) const;
};

/// Builds a route of at least `length_m` starting at (−3, 0) heading +x: passages and rooms
/// joined at turns of 20–90°, overall heading kept within ±100° of +x so it does not loop.
MineRoute GenerateMineRoute(const TerrainOptions& options, double length_m, Random* rng);

enum class SegmentType { kForward, kTurn, kSideways, kBackward, kDiagonal, kStop, kReturn };
const char* SegmentName(SegmentType type);

struct CommandSegment {
  double t_start = 0.0, t_end = 0.0;
  SegmentType type = SegmentType::kStop;
  Eigen::Vector3d command = Eigen::Vector3d::Zero();  // (vx, vy, ωz) in the heading frame
  bool stand = false;                                 // stop segments: stand still
};

struct StandWindow {
  double t_start = 0.0, t_end = 0.0;  // base and feet exactly still inside
};

/// The planned planar motion sampled at the B-spline knots t0 + k·dt.
struct MotionPlan {
  double t0 = 0.0;
  double dt = 0.05;
  std::vector<Eigen::Vector3d> pose;   // (x, y, yaw) with yaw unwrapped
  std::vector<Eigen::Vector3d> twist;  // rate-limited (vx, vy, ωz), heading frame
  std::vector<StandWindow> stands;     // candidate standstills (the gait may drop some)
  std::vector<CommandSegment> segments;
  int size() const { return static_cast<int>(pose.size()); }
  double KnotTime(int k) const { return t0 + k * dt; }
};

/// Generates the command sequence for the scenario and integrates it with acceleration limits.
/// Lab scenarios stay in the room (turning back at the margin); the mine follows `route`.
/// The plan covers [−1 s, duration + 1 s].
MotionPlan PlanMotion(const ScenarioOptions& options, const MineRoute* route, Random* rng);

/// Full kinematic state of the base frame B at one instant.
struct BaseState {
  double t = 0.0;
  Eigen::Vector3d p_W_B = Eigen::Vector3d::Zero();
  Eigen::Vector3d v_W_B = Eigen::Vector3d::Zero();
  Eigen::Vector3d a_W_B = Eigen::Vector3d::Zero();
  Eigen::Matrix3d R_W_B = Eigen::Matrix3d::Identity();
  Eigen::Vector3d omega_B = Eigen::Vector3d::Zero();  // body rate in B
  Eigen::Vector3d alpha_B = Eigen::Vector3d::Zero();  // d omega_B / dt
  double yaw = 0.0, pitch = 0.0, roll = 0.0;          // R = Rz(yaw) Ry(pitch) Rx(roll)
  double phase = 0.0;                                 // gait phase [cycles]
  double phase_rate = 0.0;                            // [cycles/s]
};

/// Base trajectory: quintic B-splines of x, y, z, yaw, pitch, roll and the gait phase, plus
/// oscillations A(t)·cos(2π n φ(t) + φ0) at harmonics n of the gait phase φ. Every quantity is
/// evaluated with exact first and second derivatives.
class BaseTrajectory {
 public:
  enum Channel { kSurge = 0, kLateral, kZ, kYaw, kRoll, kPitch, kNumChannels };
  struct Oscillation {
    Channel channel = kZ;
    double harmonic = 2.0;  // cycles per gait cycle
    double phase0 = 0.0;    // [rad]
    QuinticBSpline amplitude;
  };

  BaseTrajectory() = default;
  BaseTrajectory(QuinticBSpline x, QuinticBSpline y, QuinticBSpline z, QuinticBSpline yaw,
                 QuinticBSpline roll, QuinticBSpline pitch, QuinticBSpline phase,
                 std::vector<Oscillation> oscillations);

  BaseState Evaluate(double t) const;
  /// Gait phase alone (cheaper), with derivatives.
  Jet2 Phase(double t) const { return phase_.Evaluate(t); }
  /// Earliest t in [t_begin, t_end] with Phase(t) ≥ phase (the phase is non-decreasing);
  /// t_begin / t_end when the phase lies outside.
  double TimeOfPhase(double phase) const;
  double t_begin() const { return x_.t_begin(); }
  double t_end() const { return x_.t_end(); }

 private:
  QuinticBSpline x_, y_, z_, yaw_, roll_, pitch_, phase_;
  std::vector<Oscillation> oscillations_;
};

/// R = Rz(yaw) Ry(pitch) Rx(roll) with its body rate ω_B and ω̇_B from the angle jets.
void EulerZyxKinematics(const Jet2& yaw, const Jet2& pitch, const Jet2& roll, Eigen::Matrix3d* R,
                        Eigen::Vector3d* omega_B, Eigen::Vector3d* alpha_B);

}  // namespace sim
}  // namespace vikd
