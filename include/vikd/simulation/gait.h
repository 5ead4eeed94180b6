// Gait of the simulated robot: the phase schedule of every leg (touchdown and liftoff as gait
// phases with jitter), the base trajectory that carries the gait oscillations, footholds,
// swing trajectories, and the terrain perturbations of stance feet (slip, sink).
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "vikd/simulation/motion.h"
#include "vikd/simulation/random.h"
#include "vikd/simulation/scenario.h"
#include "vikd/simulation/scene.h"

namespace vikd {
namespace sim {

/// What the gait needs to know about one leg.
struct LegInfo {
  std::string foot;
  Eigen::Vector3d nominal_B = Eigen::Vector3d::Zero();  // standing foot position in B
  double phase_offset = 0.0;                            // [cycles]
};

/// Phase offsets for the legs from their nominal positions: trot pairs the diagonals (LF+RH,
/// RF+LH), walk is the lateral sequence LF, RH, RF, LH. Robots other than quadrupeds get
/// evenly spread offsets (left/right alternating for bipeds).
std::vector<double> GaitPhaseOffsets(GaitType gait, const std::vector<Eigen::Vector3d>& nominal_B);

struct SlipEvent {
  double t_start = 0.0, duration = 0.0;
  double peak_speed = 0.0;                               // [m/s]
  Eigen::Vector2d direction = Eigen::Vector2d::UnitX();  // horizontal unit vector
};

struct SinkEvent {
  double t_start = 0.0, duration = 0.0;
  double depth = 0.0;                               // [m]
  Eigen::Vector2d shear = Eigen::Vector2d::Zero();  // horizontal soil shear at liftoff [m]
};

/// One stance of one leg and the swing that follows it.
struct Stance {
  double phase_td = 0.0, phase_lo = 0.0;  // gait phase of touchdown and liftoff
  double t_td = 0.0, t_lo = 0.0;          // their times
  Eigen::Vector3d foothold_W = Eigen::Vector3d::Zero();
  bool has_slip = false;
  SlipEvent slip;
  bool has_sink = false;
  SinkEvent sink;
  double swing_apex = 0.1;  // bump height of the following swing [m]

  /// Foot displacement from the foothold at t (zero without slip/sink) and its velocity.
  Eigen::Vector3d Displacement(double t, Eigen::Vector3d* velocity) const;
};

struct LegSchedule {
  std::vector<Stance> stances;  // in time order; swing k lies between stances k and k+1
};

struct GaitPlan {
  std::vector<LegInfo> legs;
  std::vector<LegSchedule> schedules;
  std::vector<StandWindow> stands;  // standstills that were executed (all feet down)
  BaseTrajectory base;
  double base_height_m = 0.0;
  // Sampled per sequence (for the description and docs).
  double mean_duty = 0.0;
  double mean_step_height_m = 0.0;
};

/// Builds the base trajectory and the gait from the motion plan and the terrain.
GaitPlan BuildGait(const ScenarioOptions& options, const MotionPlan& plan, const Scene& scene,
                   const std::vector<LegInfo>& legs, double base_height_m, Random* rng);

/// Minimum-jerk blend 0 → 1 on [0, 1] (zero velocity and acceleration at both ends; clamped
/// outside) and its derivative.
double MinJerk(double x);
double MinJerkDerivative(double x);

/// Foot position and velocity in W of one leg at t. `cursor` (start at 0) makes increasing-time
/// queries O(1); `in_stance` tells whether the foot is on the ground.
Eigen::Vector3d FootState(const LegSchedule& schedule, const BaseTrajectory& base, double t,
                          Eigen::Vector3d* v_W, int* cursor, bool* in_stance);

}  // namespace sim
}  // namespace vikd
