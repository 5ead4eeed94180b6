// Board slips: the whole robot slides on slippery ground, all stance feet together, as on the
// paper's lubricated board. The legs keep their planned motion relative to the feet, so the leg
// kinematics cannot see the slide; the base (and with it the IMU, the camera and the ground
// truth) is carried by a horizontal offset s(t). This is the leg-odometry failure that per-foot
// slips (gait.h) cannot produce: those are one foot at a time, and the slip tests of the legs
// module reject them against the other feet.
//
// Each slide has the velocity profile ṡ(τ) = u · sin²(πτ/T) · d for τ in [0, T] (peak speed u,
// direction d), so s, ṡ and s̈ are continuous and the IMU sees a smooth deceleration and
// re-acceleration. Its displacement is u·T/2.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "vikd/simulation/motion.h"
#include "vikd/simulation/random.h"
#include "vikd/simulation/scenario.h"
#include "vikd/simulation/scene.h"

namespace vikd {
namespace sim {

struct BoardSlide {
  double t_start = 0.0, duration = 0.0;
  double peak_speed = 0.0;                               // u [m/s]
  Eigen::Vector2d direction = Eigen::Vector2d::UnitX();  // horizontal unit vector in W
};

/// The offset s(t) of the robot from its planned motion: the sum of the slides so far.
class BoardDrift {
 public:
  BoardDrift() = default;
  /// `slides` in time order, without overlap (CHECKed).
  explicit BoardDrift(std::vector<BoardSlide> slides);

  /// Offset, velocity and acceleration of the drift at t, in W (z = 0).
  void Evaluate(double t, Eigen::Vector3d* s, Eigen::Vector3d* v, Eigen::Vector3d* a) const;
  /// The planned base state carried by the drift (position, velocity, acceleration shifted).
  BaseState Apply(const BaseState& planned) const;

  const std::vector<BoardSlide>& slides() const { return slides_; }
  bool empty() const { return slides_.empty(); }

 private:
  std::vector<BoardSlide> slides_;
  std::vector<Eigen::Vector2d> offset_before_;  // s at each slide's start
};

/// Samples the slides of one run: while the planned base is on slippery ground and walking
/// faster than 0.1 m/s, slides start at `board_slip_rate_hz` (a Poisson process, at least 0.1 s
/// apart), with duration, peak speed and a direction against the planned velocity within
/// ±`board_slip_max_angle_rad` drawn uniformly (TerrainOptions). Empty when the rate is zero.
std::vector<BoardSlide> SampleBoardSlides(const TerrainOptions& options, const Scene& scene,
                                          const BaseTrajectory& base, double duration_s,
                                          Random* rng);

}  // namespace sim
}  // namespace vikd
