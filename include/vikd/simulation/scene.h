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

/// A round pillar of the lab room, from the floor to the ceiling. Only the camera sees it: the
/// walked path keeps clear of it, so the legs and the IMU are those of a room without pillars.
struct Pillar {
  Eigen::Vector2d center = Eigen::Vector2d::Zero();
  double radius = 0.2;  // [m]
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
  double room_height_m = 3.0;   // walls (their landmarks) and, for rendering, the ceiling
  std::vector<Pillar> pillars;  // lab room only
  /// Mine: landmark indices per route segment (camera visibility culling).
  std::vector<std::vector<int>> landmarks_by_region;
};

/// Lays out terrain patches/obstacles along the planned path (lab) or route (mine), landmarks
/// on the room's walls and floor or the tunnels' walls, floor and ceiling, and blackouts (mine).
Scene BuildScene(const ScenarioOptions& options, const CameraSimOptions& camera,
                 const MotionPlan& plan, MineRoute route, Random* rng);

/// Places `camera.room_pillars` pillars in the lab room (none in the mine), each at least
/// `camera.pillar_clearance_m` from every point of `walked_xy` (the true base positions) and
/// clear of the walls and the other pillars; removes the landmarks they enclose and adds
/// landmarks on their surfaces. Draws only from `rng` (its own stream), so a sequence with
/// pillars has the motion, terrain and sensors of the same seed without them. Returns how many
/// were placed: fewer when the room has no space left for them.
int AddPillars(const CameraSimOptions& camera, const std::vector<Eigen::Vector2d>& walked_xy,
               Random* rng, Scene* scene);

/// The range t along the ray o + t·d (d unit, 2D part used) where it enters `pillar`'s
/// cylinder, or ∞ when it misses it or starts inside it.
double RayPillarEntry(const Pillar& pillar, const Eigen::Vector3d& o, const Eigen::Vector3d& d);

/// Whether a pillar blocks the straight line from a to b (a point on a pillar's own surface is
/// not blocked by that pillar).
bool PillarOccludes(const std::vector<Pillar>& pillars, const Eigen::Vector3d& a,
                    const Eigen::Vector3d& b);

/// Fraction of the camera's usual feature count near the visual blackouts: 0.25 at their edges,
/// rising linearly to 1 over `fade_s` away from them; sets *blackout when t lies inside one.
double BlackoutFade(const std::vector<Blackout>& blackouts, double t, double fade_s,
                    bool* blackout);

}  // namespace sim
}  // namespace vikd
