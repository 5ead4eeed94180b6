// The world around the simulated walk: terrain (patches, obstacles, slopes), camera landmarks
// on walls, floor and ceiling, and the mine's visual blackouts.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "vikd/simulation/motion.h"
#include "vikd/simulation/random.h"
#include "vikd/simulation/scenario.h"
#include "vikd/simulation/sensors.h"
#include "vikd/simulation/terrain.h"

namespace vikd {
namespace sim {

struct Landmark {
  Eigen::Vector3d p_W = Eigen::Vector3d::Zero();
  Eigen::Vector3d n_W = Eigen::Vector3d::UnitZ();  // outward surface normal (visible side)
  int region = -1;  // mine: route segment of the wall it sits on; −1 in the lab room
};

struct Blackout {
  double t_start = 0.0, t_end = 0.0;  // [s]; no feature is tracked inside
};

struct Scene {
  TerrainMap terrain;
  std::vector<Landmark> landmarks;
  std::vector<Blackout> blackouts;
  MineRoute route;  // mine only
  bool has_room = false;
  double room_length_m = 0.0, room_width_m = 0.0;
  double room_height_m = 3.0;  // walls (their landmarks) and, for rendering, the ceiling
  /// Mine: landmark indices per route segment (camera visibility culling).
  std::vector<std::vector<int>> landmarks_by_region;
};

/// Lays out terrain patches/obstacles along the planned path (lab) or route (mine), landmarks
/// on the room's walls and floor or the tunnels' walls, floor and ceiling, and blackouts (mine).
Scene BuildScene(const ScenarioOptions& options, const CameraSimOptions& camera,
                 const MotionPlan& plan, MineRoute route, Random* rng);

/// Fraction of the camera's usual feature count near the visual blackouts: 0.25 at their edges,
/// rising linearly to 1 over `fade_s` away from them; sets *blackout when t lies inside one.
double BlackoutFade(const std::vector<Blackout>& blackouts, double t, double fade_s,
                    bool* blackout);

}  // namespace sim
}  // namespace vikd
