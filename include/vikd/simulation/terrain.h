// The simulated ground: a height field made of elevation features (ramps, stairs, slopes) and
// surface patches that change how stance feet behave (slippery: feet slide; soft: feet sink).
// Everything is a function of the world position (x, y), so a place looks the same every time
// the robot comes back to it. See docs/simulator.md ("Terrain").
#pragma once

#include <Eigen/Core>
#include <string>
#include <utility>
#include <vector>

namespace vikd {
namespace sim {

enum class TerrainType { kRigid, kSlippery, kSoft, kRamp, kStep, kSlope };
/// "rigid", "slippery", "soft", "ramp", "step", "slope" (the names of terrain.csv).
const char* TerrainName(TerrainType type);

/// A flat rectangle (centre, heading yaw, half sizes along/across) with a surface property.
struct SurfacePatch {
  TerrainType type = TerrainType::kSlippery;  // kSlippery or kSoft
  Eigen::Vector2d center = Eigen::Vector2d::Zero();
  double yaw = 0.0;
  double half_length = 1.0;  // along the local x axis [m]
  double half_width = 1.0;   // along the local y axis [m]
  bool Contains(const Eigen::Vector2d& xy, double margin = 0.0) const;
};

/// A height feature along a local axis u (from `origin` in direction `yaw`), w across it.
struct ElevationFeature {
  enum class Kind {
    kPlatform,  // ramp up over `run`, plateau, ramp down over `run`
    kStairs,    // `steps` steps of depth `run` up, plateau, the same down
    kSlope,     // half-plane: rises linearly by `height` over `run`, stays there for u > run
  };
  Kind kind = Kind::kPlatform;
  Eigen::Vector2d origin = Eigen::Vector2d::Zero();
  double yaw = 0.0;
  double height = 0.2;          // [m], negative for a dip
  double run = 1.0;             // ramp length or step depth [m]
  int steps = 1;                // stairs only
  double plateau_length = 1.0;  // platform/stairs [m]
  double half_width = 1.0;      // platform/stairs: full height for |w| <= half_width [m]
  double side_run = 1.0;        // platform/stairs: lateral ramp to zero beyond half_width [m]

  /// Length along u of the whole feature (slope: `run`).
  double Length() const;
  double Height(const Eigen::Vector2d& xy) const;
  /// kRamp/kStep/kSlope where the feature changes the ground (not on its flat plateau for
  /// slopes beyond `run`), kRigid elsewhere.
  TerrainType TypeAt(const Eigen::Vector2d& xy) const;
  /// Local coordinates (u along, w across).
  Eigen::Vector2d Local(const Eigen::Vector2d& xy) const;
};

/// Floor height along a route polyline (the mine's tunnels): h = H(s), s the arc length of the
/// closest route point, H piecewise linear through knots (s_k, h_k) and constant beyond them.
/// Slopes sit in the middle of segments, away from the turns, so the closest-segment switch at
/// a turn never changes the height.
struct RouteFloor {
  std::vector<Eigen::Vector2d> vertices;  // polyline
  std::vector<double> s, h;               // knots of H, s increasing
  bool empty() const { return vertices.size() < 2 || s.empty(); }
  double ArcLength(const Eigen::Vector2d& xy) const;
  /// Height at xy; `sloped` (optional) tells whether H changes there.
  double Height(const Eigen::Vector2d& xy, bool* sloped = nullptr) const;
};

class TerrainMap {
 public:
  void SetRouteFloor(RouteFloor floor) { floor_ = std::move(floor); }
  const RouteFloor& route_floor() const { return floor_; }
  void AddPatch(const SurfacePatch& patch) { patches_.push_back(patch); }
  void AddFeature(const ElevationFeature& feature) { features_.push_back(feature); }
  const std::vector<SurfacePatch>& patches() const { return patches_; }
  const std::vector<ElevationFeature>& features() const { return features_; }

  /// Ground height [m] at (x, y): the sum of all elevation features and the route floor.
  double Height(const Eigen::Vector2d& xy) const;
  /// Surface type: a patch wins over an elevation feature; stairs over ramps over slopes
  /// (route floor slopes included).
  TerrainType TypeAt(const Eigen::Vector2d& xy) const;
  /// The patch containing xy, or nullptr (the first one when patches overlap).
  const SurfacePatch* PatchAt(const Eigen::Vector2d& xy) const;

 private:
  std::vector<SurfacePatch> patches_;
  std::vector<ElevationFeature> features_;
  RouteFloor floor_;
};

}  // namespace sim
}  // namespace vikd
