#include "vikd/simulation/scene.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

namespace vikd {
namespace sim {
namespace {

struct PathPoint {
  Eigen::Vector2d p;
  double heading;  // direction of travel (yaw when still)
  double distance;
};

std::vector<PathPoint> PathOf(const MotionPlan& plan) {
  std::vector<PathPoint> path(plan.size());
  double d = 0.0;
  for (int k = 0; k < plan.size(); ++k) {
    const Eigen::Vector2d p = plan.pose[k].head<2>();
    if (k > 0) d += (p - plan.pose[k - 1].head<2>()).norm();
    const int a = std::max(0, k - 2), b = std::min(plan.size() - 1, k + 2);
    const Eigen::Vector2d delta = plan.pose[b].head<2>() - plan.pose[a].head<2>();
    const double heading =
        delta.norm() > 1e-3 ? std::atan2(delta.y(), delta.x()) : plan.pose[k].z();
    path[k] = {p, heading, d};
  }
  return path;
}

// Places things of mean length `mean_length` along the walked path so that about `fraction` of
// the walked distance lies on them: N = round(fraction·L/mean_length) target distances, one per
// stratum of the path, each moved forward along the path (up to 8 m) until `place` accepts it.
template <typename PlaceFn>
void PlaceAlongPath(const std::vector<PathPoint>& path, double mean_length, double fraction,
                    Random* rng, PlaceFn place) {
  if (fraction <= 0.0 || path.empty()) return;
  const double length = path.back().distance;
  if (length < 1.0) return;
  const int n = std::max(1, static_cast<int>(std::round(fraction * length / mean_length)));
  size_t k = 0;
  for (int i = 0; i < n; ++i) {
    const double target = (i + rng->Uniform(0.2, 0.8)) * length / n;
    while (k < path.size() && path[k].distance < target) ++k;
    for (size_t j = k; j < path.size() && path[j].distance < target + 8.0; j += 2) {
      if (place(path[j])) {
        k = j;
        break;
      }
    }
  }
}

void AddWall(const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& inward,
             double height, double density, int region, const TerrainMap& terrain, Random* rng,
             std::vector<Landmark>* out) {
  const double length = (b - a).norm();
  const int n = static_cast<int>(std::round(density * length * height));
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector2d xy = a + rng->Uniform() * (b - a);
    Landmark l;
    l.p_W = Eigen::Vector3d(xy.x(), xy.y(), terrain.Height(xy) + rng->Uniform(0.0, height));
    l.n_W = Eigen::Vector3d(inward.x(), inward.y(), 0.0).normalized();
    l.region = region;
    out->push_back(l);
  }
}

// Free floor of the lab room while terrain is placed on it.
struct RoomLayout {
  double hx = 0.0, hy = 0.0;                               // half extents available to terrain
  std::vector<std::pair<Eigen::Vector2d, double>> placed;  // centre, radius

  // Whether a disc fits inside the room, 0.3 m clear of everything placed so far.
  bool FreeSpot(const Eigen::Vector2d& c, double radius) const {
    if (std::abs(c.x()) + radius > hx || std::abs(c.y()) + radius > hy) return false;
    for (const auto& [pc, pr] : placed) {
      if ((pc - c).norm() < pr + radius + 0.3) return false;
    }
    return true;
  }
};

// Whether `contains` holds anywhere in the start area (the standing robot plus 0.7 m), which
// stays rigid and flat.
template <typename ContainsFn>
bool CoversStart(ContainsFn contains) {
  for (double x = -1.1; x <= 1.1; x += 0.55) {
    for (double y = -1.0; y <= 1.0; y += 0.5) {
      if (contains(Eigen::Vector2d(x, y))) return true;
    }
  }
  return false;
}

// Slippery or soft patches (by scenario) along the walked path.
void PlacePatches(const ScenarioOptions& o, const std::vector<PathPoint>& path, Random* rng,
                  RoomLayout* room, TerrainMap* terrain) {
  const TerrainOptions& to = o.terrain;
  const TerrainType type =
      o.scenario == Scenario::kSlippery ? TerrainType::kSlippery : TerrainType::kSoft;
  const double mean_len = 0.5 * (to.min_patch_length_m + to.max_patch_length_m);
  PlaceAlongPath(path, mean_len, to.perturbed_fraction, rng, [&](const PathPoint& pt) {
    SurfacePatch patch;
    patch.type = type;
    patch.yaw = pt.heading;
    patch.half_length = 0.5 * rng->Uniform(to.min_patch_length_m, to.max_patch_length_m);
    patch.half_width = 0.5 * rng->Uniform(to.min_patch_width_m, to.max_patch_width_m);
    const double radius = std::hypot(patch.half_length, patch.half_width);
    const Eigen::Vector2d dir(std::cos(pt.heading), std::sin(pt.heading));
    // Centred on the path point, or shifted along the path so it starts/ends there.
    for (double shift : {0.0, 0.7, -0.7}) {
      patch.center = pt.p + shift * patch.half_length * dir;
      if (!room->FreeSpot(patch.center, radius)) continue;
      if (CoversStart([&](const Eigen::Vector2d& p) { return patch.Contains(p); })) continue;
      room->placed.emplace_back(patch.center, radius);
      terrain->AddPatch(patch);
      return true;
    }
    return false;
  });
}

// Stairs and ramped platforms across the walked path, mostly climbs and some dips.
void PlaceObstacles(const ScenarioOptions& o, const std::vector<PathPoint>& path, Random* rng,
                    RoomLayout* room, TerrainMap* terrain) {
  const TerrainOptions& to = o.terrain;
  PlaceAlongPath(path, 4.0, to.perturbed_fraction, rng, [&](const PathPoint& pt) {
    ElevationFeature f;
    const bool stairs = rng->Bernoulli(0.4);
    const double sign = rng->Bernoulli(0.8) ? 1.0 : -1.0;  // mostly climbs, some dips
    const double h = rng->Uniform(std::min(0.1, to.max_elevation_m), to.max_elevation_m);
    f.height = sign * h;
    f.yaw = pt.heading;
    f.plateau_length = rng->Uniform(1.0, 2.5);
    f.half_width = rng->Uniform(0.8, 1.5);
    f.side_run = h / std::tan(to.max_ramp_slope_rad);
    if (stairs) {
      f.kind = ElevationFeature::Kind::kStairs;
      f.steps = std::max(1, static_cast<int>(std::ceil(h / to.max_step_rise_m)));
      f.run = rng->Uniform(0.35, 0.6);
    } else {
      f.kind = ElevationFeature::Kind::kPlatform;
      f.run = h / std::tan(rng->Uniform(0.5, 1.0) * to.max_ramp_slope_rad);
    }
    const double len = f.Length();
    const Eigen::Vector2d dir(std::cos(f.yaw), std::sin(f.yaw));
    // Elongated footprint: a disc of the larger half extent is a conservative bound.
    const double radius = std::max(0.5 * len, f.half_width + f.side_run);
    // Centred on the path point, or shifted along the path (the path still crosses it).
    for (double shift : {0.0, 0.3, -0.3}) {
      const Eigen::Vector2d centre = pt.p + shift * len * dir;
      f.origin = centre - 0.5 * len * dir;
      if (!room->FreeSpot(centre, radius)) continue;
      if (CoversStart([&](const Eigen::Vector2d& p) { return f.Height(p) != 0.0; })) continue;
      room->placed.emplace_back(centre, radius);
      terrain->AddFeature(f);
      return true;
    }
    return false;
  });
}

// Landmarks: four walls (3 m high) and the floor (on the obstacles too).
void AddRoomLandmarks(const CameraSimOptions& cam, Random* rng, Scene* scene) {
  const double X = 0.5 * scene->room_length_m, Y = 0.5 * scene->room_width_m;
  const double wall_h = scene->room_height_m;
  const TerrainMap& terrain = scene->terrain;
  std::vector<Landmark>* landmarks = &scene->landmarks;
  AddWall({-X, -Y}, {X, -Y}, {0, 1}, wall_h, cam.wall_landmark_density, -1, terrain, rng,
          landmarks);
  AddWall({X, -Y}, {X, Y}, {-1, 0}, wall_h, cam.wall_landmark_density, -1, terrain, rng, landmarks);
  AddWall({X, Y}, {-X, Y}, {0, -1}, wall_h, cam.wall_landmark_density, -1, terrain, rng, landmarks);
  AddWall({-X, Y}, {-X, -Y}, {1, 0}, wall_h, cam.wall_landmark_density, -1, terrain, rng,
          landmarks);
  const int n_floor = static_cast<int>(
      std::round(cam.floor_landmark_density * scene->room_length_m * scene->room_width_m));
  for (int i = 0; i < n_floor; ++i) {
    const Eigen::Vector2d xy(rng->Uniform(-X, X), rng->Uniform(-Y, Y));
    Landmark l;
    l.p_W = Eigen::Vector3d(xy.x(), xy.y(), terrain.Height(xy));
    landmarks->push_back(l);
  }
}

// The lab room: the scenario's patches or obstacles along the path, landmarks on its walls and
// floor.
void BuildRoom(const ScenarioOptions& o, const CameraSimOptions& cam,
               const std::vector<PathPoint>& path, Random* rng, Scene* scene) {
  const TerrainOptions& to = o.terrain;
  scene->has_room = true;
  scene->room_length_m = o.motion.room_length_m;
  scene->room_width_m = o.motion.room_width_m;
  RoomLayout room;
  room.hx = 0.5 * scene->room_length_m - 0.3;
  room.hy = 0.5 * scene->room_width_m - 0.3;
  if (o.scenario == Scenario::kSlippery || o.scenario == Scenario::kSoft) {
    PlacePatches(o, path, rng, &room, &scene->terrain);
  } else if (o.scenario == Scenario::kObstacle && to.max_elevation_m > 0.0) {
    PlaceObstacles(o, path, rng, &room, &scene->terrain);
  }
  AddRoomLandmarks(cam, rng, scene);
}

// Sloped floor: a ramp of 5–15 m in the middle of some segments (H piecewise linear in the
// route's arc length), flat near the turns.
RouteFloor SlopedFloor(const MineRoute& r, const TerrainOptions& to, Random* rng) {
  const int n_seg = static_cast<int>(r.segments.size());
  RouteFloor floor;
  for (int i = 0; i < n_seg; ++i) floor.vertices.push_back(r.segments[i].a);
  floor.vertices.push_back(r.segments.back().b);
  double level = 0.0;
  floor.s.push_back(0.0);
  floor.h.push_back(0.0);
  for (int i = 1; i < n_seg; ++i) {
    const MineRoute::Segment& g = r.segments[i];
    const double len = (g.b - g.a).norm();
    const double next_w = i + 1 < n_seg ? r.segments[i + 1].width : 0.0;
    const double margin =
        std::max(3.0, 0.5 * std::max({g.width, r.segments[i - 1].width, next_w}) + 1.0);
    if (!rng->Bernoulli(to.mine_slope_probability) || len - 2.0 * margin < 5.0) continue;
    const double run = rng->Uniform(5.0, std::min(15.0, len - 2.0 * margin));
    const double start = r.start_s[i] + rng->Uniform(margin, len - margin - run);
    const double rise =
        rng->Sign() * run * std::tan(rng->Uniform(0.3, 1.0) * to.mine_max_slope_rad);
    floor.s.push_back(start);
    floor.h.push_back(level);
    level += rise;
    floor.s.push_back(start + run);
    floor.h.push_back(level);
  }
  return floor;
}

// Dust patches across the passage (slippery), at least 8 m apart.
void AddDustPatches(const MineRoute& r, const TerrainOptions& to, Random* rng,
                    TerrainMap* terrain) {
  const double length = r.Length();
  const int n_dust = static_cast<int>(std::round(to.mine_dust_patches_per_100m * length / 100.0));
  std::vector<double> at;
  for (int i = 0; i < n_dust; ++i) at.push_back(rng->Uniform(8.0, std::max(8.0, length - 5.0)));
  std::sort(at.begin(), at.end());
  double last = -1e9;
  for (double s : at) {
    if (s - last < 8.0) continue;
    int si = 0;
    const Eigen::Vector2d c = r.PointAt(s, &si);
    const MineRoute::Segment& g = r.segments[si];
    SurfacePatch patch;
    patch.type = TerrainType::kSlippery;
    patch.center = c;
    patch.yaw = std::atan2((g.b - g.a).y(), (g.b - g.a).x());
    patch.half_length = rng->Uniform(1.0, 3.0);
    patch.half_width = 0.5 * g.width;
    terrain->AddPatch(patch);
    last = s;
  }
}

// Landmarks on walls, floor and ceiling of every route segment, indexed by segment.
void AddTunnelLandmarks(const CameraSimOptions& cam, Random* rng, Scene* scene) {
  const MineRoute& r = scene->route;
  const int n_seg = static_cast<int>(r.segments.size());
  scene->landmarks_by_region.assign(n_seg, {});
  for (int i = 0; i < n_seg; ++i) {
    const MineRoute::Segment& g = r.segments[i];
    const Eigen::Vector2d d = (g.b - g.a).normalized();
    const Eigen::Vector2d left(-d.y(), d.x());
    const double hw = 0.5 * g.width;
    const Eigen::Vector2d a = g.a - hw * d, b = g.b + hw * d;
    AddWall(a + hw * left, b + hw * left, -left, g.height, cam.wall_landmark_density, i,
            scene->terrain, rng, &scene->landmarks);
    AddWall(a - hw * left, b - hw * left, left, g.height, cam.wall_landmark_density, i,
            scene->terrain, rng, &scene->landmarks);
    const double len = (b - a).norm();
    const int n_floor = static_cast<int>(std::round(cam.floor_landmark_density * len * g.width));
    const int n_ceiling =
        static_cast<int>(std::round(cam.ceiling_landmark_density * len * g.width));
    for (int k = 0; k < n_floor + n_ceiling; ++k) {
      const Eigen::Vector2d xy = a + rng->Uniform(0.0, len) * d + rng->Uniform(-hw, hw) * left;
      Landmark l;
      l.region = i;
      const double floor_z = scene->terrain.Height(xy);
      if (k < n_floor) {
        l.p_W = Eigen::Vector3d(xy.x(), xy.y(), floor_z);
      } else {
        l.p_W = Eigen::Vector3d(xy.x(), xy.y(), floor_z + g.height);
        l.n_W = -Eigen::Vector3d::UnitZ();
      }
      scene->landmarks.push_back(l);
    }
  }
  for (int i = 0; i < static_cast<int>(scene->landmarks.size()); ++i) {
    scene->landmarks_by_region[scene->landmarks[i].region].push_back(i);
  }
}

// Visual blackouts at random gaps over the sequence (none in its last 5 s).
std::vector<Blackout> Blackouts(const ScenarioOptions& o, Random* rng) {
  const TerrainOptions& to = o.terrain;
  std::vector<Blackout> blackouts;
  double t = rng->Uniform(0.25, 0.5) * to.max_blackout_gap_s;
  while (true) {
    const double dur = rng->Uniform(to.min_blackout_s, to.max_blackout_s);
    if (t + dur > o.duration_s - 5.0) break;
    blackouts.push_back({t, t + dur});
    t += dur + rng->Uniform(to.min_blackout_gap_s, to.max_blackout_gap_s);
  }
  return blackouts;
}

// The mine: the route's sloped floor and dust patches, landmarks in the tunnels, blackouts.
void BuildMine(const ScenarioOptions& o, const CameraSimOptions& cam, MineRoute route, Random* rng,
               Scene* scene) {
  scene->route = std::move(route);
  scene->terrain.SetRouteFloor(SlopedFloor(scene->route, o.terrain, rng));
  AddDustPatches(scene->route, o.terrain, rng, &scene->terrain);
  AddTunnelLandmarks(cam, rng, scene);
  scene->blackouts = Blackouts(o, rng);
}

// Landmarks on a pillar's surface, up to the wall height, facing out.
void AddPillarLandmarks(const Pillar& pillar, double density, double height, Random* rng,
                        std::vector<Landmark>* out) {
  const int n = static_cast<int>(std::round(density * 2.0 * M_PI * pillar.radius * height));
  for (int i = 0; i < n; ++i) {
    const double a = rng->Uniform(0.0, 2.0 * M_PI);
    const Eigen::Vector2d dir(std::cos(a), std::sin(a));
    Landmark l;
    const Eigen::Vector2d xy = pillar.center + pillar.radius * dir;
    l.p_W = Eigen::Vector3d(xy.x(), xy.y(), rng->Uniform(0.0, height));
    l.n_W = Eigen::Vector3d(dir.x(), dir.y(), 0.0);
    out->push_back(l);
  }
}

}  // namespace

int AddPillars(const CameraSimOptions& camera, const std::vector<Eigen::Vector2d>& walked_xy,
               Random* rng, Scene* scene) {
  if (!scene->has_room || camera.room_pillars <= 0) return 0;
  const double X = 0.5 * scene->room_length_m, Y = 0.5 * scene->room_width_m;
  // Rejection sampling; a crowded room simply gets fewer pillars.
  for (int attempt = 0; attempt < 400 * camera.room_pillars &&
                        static_cast<int>(scene->pillars.size()) < camera.room_pillars;
       ++attempt) {
    Pillar p;
    p.radius = rng->Uniform(camera.min_pillar_radius_m, camera.max_pillar_radius_m);
    const double mx = X - p.radius - 0.3, my = Y - p.radius - 0.3;
    if (mx <= 0.0 || my <= 0.0) continue;
    p.center = Eigen::Vector2d(rng->Uniform(-mx, mx), rng->Uniform(-my, my));
    const double keep_out = p.radius + camera.pillar_clearance_m;
    bool free = true;
    for (const Eigen::Vector2d& q : walked_xy) {
      if ((q - p.center).squaredNorm() < keep_out * keep_out) {
        free = false;
        break;
      }
    }
    for (const Pillar& other : scene->pillars) {
      if ((other.center - p.center).norm() < other.radius + p.radius + 0.5) free = false;
    }
    if (free) scene->pillars.push_back(p);
  }
  // Landmarks inside a pillar (floor, obstacles) are hidden by it.
  std::vector<Landmark>& lms = scene->landmarks;
  lms.erase(std::remove_if(lms.begin(), lms.end(),
                           [&](const Landmark& l) {
                             for (const Pillar& p : scene->pillars) {
                               if ((l.p_W.head<2>() - p.center).norm() < p.radius) return true;
                             }
                             return false;
                           }),
            lms.end());
  for (const Pillar& p : scene->pillars) {
    AddPillarLandmarks(p, camera.wall_landmark_density, scene->room_height_m, rng, &lms);
  }
  return static_cast<int>(scene->pillars.size());
}

double RayPillarEntry(const Pillar& pillar, const Eigen::Vector3d& o, const Eigen::Vector3d& d) {
  // |o2 + t·d2 − c|² = r² in the plane: a t² + 2 b t + c0 = 0.
  const Eigen::Vector2d rel = o.head<2>() - pillar.center;
  const double a = d.head<2>().squaredNorm();
  if (a < 1e-18) return std::numeric_limits<double>::infinity();
  const double b = rel.dot(d.head<2>());
  const double c0 = rel.squaredNorm() - pillar.radius * pillar.radius;
  if (c0 < 0.0) return std::numeric_limits<double>::infinity();  // starts inside
  const double disc = b * b - a * c0;
  if (disc < 0.0 || b >= 0.0)
    return std::numeric_limits<double>::infinity();  // misses, or moves away
  return (-b - std::sqrt(disc)) / a;
}

bool PillarOccludes(const std::vector<Pillar>& pillars, const Eigen::Vector3d& a,
                    const Eigen::Vector3d& b) {
  const Eigen::Vector3d d = b - a;
  const double length = d.norm();
  if (length <= 0.0) return false;
  const Eigen::Vector3d u = d / length;
  for (const Pillar& p : pillars) {
    // Entering before b (minus a margin for points on this pillar's own surface).
    if (RayPillarEntry(p, a, u) < length - 1e-6 * (1.0 + length)) return true;
  }
  return false;
}

double BlackoutFade(const std::vector<Blackout>& blackouts, double t, double fade_s,
                    bool* blackout) {
  double fade = 1.0;
  *blackout = false;
  for (const Blackout& b : blackouts) {
    if (t >= b.t_start && t < b.t_end) *blackout = true;
    const double d = t < b.t_start ? b.t_start - t : t - b.t_end;
    if (fade_s > 0.0 && d >= 0.0) fade = std::min(fade, 0.25 + 0.75 * std::min(1.0, d / fade_s));
  }
  return fade;
}

Scene BuildScene(const ScenarioOptions& o, const CameraSimOptions& cam, const MotionPlan& plan,
                 MineRoute route, Random* rng) {
  Scene scene;
  const std::vector<PathPoint> path = PathOf(plan);
  if (o.scenario != Scenario::kMine) {
    BuildRoom(o, cam, path, rng, &scene);
  } else {
    BuildMine(o, cam, std::move(route), rng, &scene);
  }
  return scene;
}

}  // namespace sim
}  // namespace vikd
