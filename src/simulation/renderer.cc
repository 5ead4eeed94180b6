#include "vikd/simulation/renderer.h"

#include <glog/logging.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <memory>
#include <opencv2/imgcodecs.hpp>
#include <thread>

#include "vikd/core/error.h"
#include "vikd/simulation/simulator.h"

namespace vikd {
namespace sim {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

double Clamp01(double x) { return std::min(1.0, std::max(0.0, x)); }

// Integer hash (avalanche of each input in turn): the texture's random values.
uint32_t Mix(uint32_t h) {
  h ^= h >> 16;
  h *= 0x7FEB352Du;
  h ^= h >> 15;
  h *= 0x846CA68Bu;
  h ^= h >> 16;
  return h;
}
uint32_t Hash(int64_t x, int64_t y, uint32_t seed) {
  return Mix(Mix(Mix(seed) ^ static_cast<uint32_t>(x)) ^ static_cast<uint32_t>(y));
}
double Unit(uint32_t h) { return static_cast<double>(h) * (1.0 / 4294967296.0); }

// Smooth value noise in [-1, 1] on the unit lattice.
double ValueNoise(double x, double y, uint32_t seed) {
  const double fx = std::floor(x), fy = std::floor(y);
  const int64_t ix = static_cast<int64_t>(fx), iy = static_cast<int64_t>(fy);
  double ax = x - fx, ay = y - fy;
  ax = ax * ax * (3.0 - 2.0 * ax);
  ay = ay * ay * (3.0 - 2.0 * ay);
  const double v00 = Unit(Hash(ix, iy, seed)), v10 = Unit(Hash(ix + 1, iy, seed));
  const double v01 = Unit(Hash(ix, iy + 1, seed)), v11 = Unit(Hash(ix + 1, iy + 1, seed));
  const double v = (v00 * (1 - ax) + v10 * ax) * (1 - ay) + (v01 * (1 - ax) + v11 * ax) * ay;
  return 2.0 * v - 1.0;
}

// Visits the cells of a uniform grid (min corner `origin`, square cells, nx × ny) that the ray
// p(t) = o + t d crosses for t in [t0, t1], in order, calling visit(ix, iy, t_in, t_out) until it
// returns true; returns whether it did.
template <typename Visit>
bool Traverse(const Eigen::Vector2d& o, const Eigen::Vector2d& d, double t0, double t1,
              const Eigen::Vector2d& origin, double cell, int nx, int ny, Visit&& visit) {
  const int n[2] = {nx, ny};
  for (int k = 0; k < 2; ++k) {  // clip to the grid
    const double lo = origin[k], hi = origin[k] + n[k] * cell;
    if (std::abs(d[k]) < 1e-12) {
      if (o[k] < lo || o[k] >= hi) return false;
      continue;
    }
    double ta = (lo - o[k]) / d[k], tb = (hi - o[k]) / d[k];
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
  }
  if (t0 >= t1) return false;
  int idx[2], step[2];
  double t_next[2], dt[2];
  const Eigen::Vector2d p = o + t0 * d;
  for (int k = 0; k < 2; ++k) {
    idx[k] = std::clamp(static_cast<int>(std::floor((p[k] - origin[k]) / cell)), 0, n[k] - 1);
    step[k] = d[k] > 0 ? 1 : -1;
    if (std::abs(d[k]) < 1e-12) {
      t_next[k] = dt[k] = kInf;
    } else {
      const double edge = origin[k] + (idx[k] + (d[k] > 0 ? 1 : 0)) * cell;
      t_next[k] = (edge - o[k]) / d[k];
      dt[k] = cell / std::abs(d[k]);
    }
  }
  double t = t0;
  while (true) {
    const int k = t_next[0] < t_next[1] ? 0 : 1;
    const double t_out = std::min(t_next[k], t1);
    if (visit(idx[0], idx[1], t, t_out)) return true;
    if (t_out >= t1) return false;
    idx[k] += step[k];
    if (idx[k] < 0 || idx[k] >= n[k]) return false;
    t = t_next[k];
    t_next[k] += dt[k];
  }
}

}  // namespace

bool RenderOptions::IsValid(std::string* why) const {
  auto fail = [why](const std::string& m) {
    if (why) *why = m;
    return false;
  };
  if (!(texture_scale > 0.0)) return fail("texture_scale must be > 0");
  if (!(exposure_variation >= 0.0 && exposure_variation < 0.5)) {
    return fail("exposure_variation must be in [0, 0.5)");
  }
  if (!(exposure_period_s > 0.0)) return fail("exposure_period_s must be > 0");
  if (!(blackout_brightness >= 0.0 && blackout_brightness <= 1.0)) {
    return fail("blackout_brightness must be in [0, 1]");
  }
  if (!(image_noise >= 0.0 && image_noise < 64.0)) return fail("image_noise must be in [0, 64)");
  if (!(headlamp_range_m >= 0.0)) return fail("headlamp_range_m must be >= 0");
  if (!(max_range_m > 0.0)) return fail("max_range_m must be > 0");
  if (threads < 0) return fail("threads must be >= 0");
  return true;
}

// The scene as the renderer intersects it: the floor as a bilinear height grid (exact at its
// nodes) with coarse tiles of min/max height to skip, the room's box or the mine's tunnels as a
// union of rectangles (each segment extended by half its width at both ends, as its walls are),
// and ceilings (room: flat; mine: the floor plus the highest segment containing the point).
struct SceneRenderer::Geometry {
  struct Rect {
    Eigen::Vector2d a, u, n;  // start corner line point (on the centre line), along, left
    double length = 0.0, half_width = 0.0, height = 0.0;
  };
  // Floor grid.
  Eigen::Vector2d origin = Eigen::Vector2d::Zero();
  double cell = 0.05;
  int nx = 0, ny = 0;
  std::vector<float> h;  // (nx + 1) × (ny + 1) nodes, row-major in y
  int tile_cells = 1;
  int tx = 0, ty = 0;
  std::vector<float> tile_min, tile_max;
  // Room or mine.
  bool room = false;
  double X = 0.0, Y = 0.0, H = 0.0;
  std::vector<Rect> rects;
  const MineRoute* route = nullptr;

  float Node(int ix, int iy) const { return h[static_cast<size_t>(iy) * (nx + 1) + ix]; }
  double Height(const Eigen::Vector2d& xy) const;
  void BuildGrid(const TerrainMap& terrain, const Eigen::Vector2d& lo, const Eigen::Vector2d& hi,
                 double cell_size, int cells_per_tile);
  bool FloorHit(const Eigen::Vector3d& o, const Eigen::Vector3d& d, double t_max,
                RayHit* hit) const;
  bool CellHit(int ix, int iy, const Eigen::Vector3d& o, const Eigen::Vector3d& d, double t0,
               double t1, RayHit* hit) const;
  double RoomWall(const Eigen::Vector3d& o, const Eigen::Vector3d& d, RayHit* hit) const;
  double TunnelWall(const Eigen::Vector3d& o, const Eigen::Vector3d& d,
                    const std::vector<int>& candidates, RayHit* hit) const;
  double TunnelCeiling(const Eigen::Vector3d& o, const Eigen::Vector3d& d,
                       const std::vector<int>& candidates, double camera_ceiling) const;
  double CeilingAt(const Eigen::Vector2d& xy, const std::vector<int>& candidates,
                   double fallback) const;
  std::vector<int> Candidates(const Eigen::Vector2d& xy) const;
};

double SceneRenderer::Geometry::Height(const Eigen::Vector2d& xy) const {
  const double fx = std::clamp((xy.x() - origin.x()) / cell, 0.0, nx - 1e-9);
  const double fy = std::clamp((xy.y() - origin.y()) / cell, 0.0, ny - 1e-9);
  const int ix = static_cast<int>(fx), iy = static_cast<int>(fy);
  const double a = fx - ix, b = fy - iy;
  return (Node(ix, iy) * (1 - a) + Node(ix + 1, iy) * a) * (1 - b) +
         (Node(ix, iy + 1) * (1 - a) + Node(ix + 1, iy + 1) * a) * b;
}

void SceneRenderer::Geometry::BuildGrid(const TerrainMap& terrain, const Eigen::Vector2d& lo,
                                        const Eigen::Vector2d& hi, double cell_size,
                                        int cells_per_tile) {
  cell = cell_size;
  tile_cells = cells_per_tile;
  tx = static_cast<int>(std::ceil((hi.x() - lo.x()) / (cell * tile_cells)));
  ty = static_cast<int>(std::ceil((hi.y() - lo.y()) / (cell * tile_cells)));
  nx = tx * tile_cells;
  ny = ty * tile_cells;
  origin = lo;
  h.resize(static_cast<size_t>(nx + 1) * (ny + 1));
  for (int iy = 0; iy <= ny; ++iy) {
    for (int ix = 0; ix <= nx; ++ix) {
      h[static_cast<size_t>(iy) * (nx + 1) + ix] =
          static_cast<float>(terrain.Height(origin + Eigen::Vector2d(ix * cell, iy * cell)));
    }
  }
  tile_min.assign(static_cast<size_t>(tx) * ty, std::numeric_limits<float>::max());
  tile_max.assign(static_cast<size_t>(tx) * ty, std::numeric_limits<float>::lowest());
  for (int iy = 0; iy <= ny; ++iy) {
    for (int ix = 0; ix <= nx; ++ix) {
      // A node belongs to every tile it bounds.
      for (int jy = std::max(0, (iy - 1) / tile_cells); jy <= std::min(ty - 1, iy / tile_cells);
           ++jy) {
        for (int jx = std::max(0, (ix - 1) / tile_cells); jx <= std::min(tx - 1, ix / tile_cells);
             ++jx) {
          const size_t t = static_cast<size_t>(jy) * tx + jx;
          tile_min[t] = std::min(tile_min[t], Node(ix, iy));
          tile_max[t] = std::max(tile_max[t], Node(ix, iy));
        }
      }
    }
  }
}

// The ray against one bilinear cell: z(t) − h(t) is quadratic in t there; its first root in
// [t0, t1] where the ray goes from above to below.
bool SceneRenderer::Geometry::CellHit(int ix, int iy, const Eigen::Vector3d& o,
                                      const Eigen::Vector3d& d, double t0, double t1,
                                      RayHit* hit) const {
  const double h00 = Node(ix, iy), h10 = Node(ix + 1, iy);
  const double h01 = Node(ix, iy + 1), h11 = Node(ix + 1, iy + 1);
  const double a0 = (o.x() - origin.x()) / cell - ix, da = d.x() / cell;
  const double b0 = (o.y() - origin.y()) / cell - iy, db = d.y() / cell;
  const double k = h00 - h10 - h01 + h11;
  // h(t) = h00 + (h10 − h00) a + (h01 − h00) b + k a b, with a = a0 + t da, b = b0 + t db.
  const double qa = -k * da * db;
  const double qb = d.z() - (h10 - h00) * da - (h01 - h00) * db - k * (a0 * db + b0 * da);
  const double qc = o.z() - h00 - (h10 - h00) * a0 - (h01 - h00) * b0 - k * a0 * b0;
  auto f = [&](double t) { return qc + t * (qb + t * qa); };
  if (f(t0) <= 0.0) {
    if (t0 <= 1e-9) return false;  // the camera is below this cell's surface: not a surface hit
  } else if (f(t1) > 0.0 && std::abs(qa) < 1e-15) {
    return false;
  }
  double t = kInf;
  if (f(t0) <= 0.0) {
    t = t0;  // entering a vertical face of the grid
  } else if (std::abs(qa) < 1e-15) {
    t = -qc / qb;
  } else {
    const double disc = qb * qb - 4.0 * qa * qc;
    if (disc < 0.0) return false;
    const double s = std::sqrt(disc);
    const double r1 = (-qb - s) / (2.0 * qa), r2 = (-qb + s) / (2.0 * qa);
    for (double r : {std::min(r1, r2), std::max(r1, r2)}) {
      if (r >= t0 && r <= t1) {
        t = r;
        break;
      }
    }
  }
  if (!(t >= t0 && t <= t1)) return false;
  const double a = std::clamp(a0 + t * da, 0.0, 1.0), b = std::clamp(b0 + t * db, 0.0, 1.0);
  const Eigen::Vector3d n(-((h10 - h00) + k * b) / cell, -((h01 - h00) + k * a) / cell, 1.0);
  hit->range = t;
  hit->p_W = o + t * d;
  hit->n_W = n.normalized();
  hit->texture_uv = hit->p_W.head<2>();
  hit->surface = 0;
  return true;
}

bool SceneRenderer::Geometry::FloorHit(const Eigen::Vector3d& o, const Eigen::Vector3d& d,
                                       double t_max, RayHit* hit) const {
  const Eigen::Vector2d o2 = o.head<2>(), d2 = d.head<2>();
  const double tile = cell * tile_cells;
  return Traverse(
      o2, d2, 0.0, t_max, origin, tile, tx, ty, [&](int jx, int jy, double t_in, double t_out) {
        const size_t t = static_cast<size_t>(jy) * tx + jx;
        const double z_low = o.z() + std::min(t_in * d.z(), t_out * d.z());
        if (z_low > tile_max[t]) return false;  // the ray passes above the tile
        const Eigen::Vector2d tile_origin = origin + Eigen::Vector2d(jx * tile, jy * tile);
        return Traverse(o2, d2, t_in, t_out, tile_origin, cell, tile_cells, tile_cells,
                        [&](int cx, int cy, double c_in, double c_out) {
                          return CellHit(jx * tile_cells + cx, jy * tile_cells + cy, o, d, c_in,
                                         c_out, hit);
                        });
      });
}

// The room's walls: the box |x| <= X, |y| <= Y seen from inside. Returns the range (∞: none).
double SceneRenderer::Geometry::RoomWall(const Eigen::Vector3d& o, const Eigen::Vector3d& d,
                                         RayHit* hit) const {
  double best = kInf;
  for (int k = 0; k < 2; ++k) {
    if (std::abs(d[k]) < 1e-12) continue;
    const double wall = d[k] > 0 ? (k == 0 ? X : Y) : -(k == 0 ? X : Y);
    const double t = (wall - o[k]) / d[k];
    if (t <= 0.0 || t >= best) continue;
    best = t;
    hit->surface = 2 + 2 * k + (d[k] > 0 ? 1 : 0);
    hit->n_W = Eigen::Vector3d::Zero();
    hit->n_W[k] = d[k] > 0 ? -1.0 : 1.0;
    const Eigen::Vector3d p = o + t * d;
    hit->texture_uv = Eigen::Vector2d(p[1 - k], p.z());
  }
  return best;
}

// The mine's walls: where the ray leaves the union of the candidate segments' rectangles. From
// the current point, jump to the furthest exit of the rectangles containing it until no
// rectangle continues the free space.
double SceneRenderer::Geometry::TunnelWall(const Eigen::Vector3d& o, const Eigen::Vector3d& d,
                                           const std::vector<int>& candidates, RayHit* hit) const {
  double t_cur = 0.0;
  int wall_rect = -1, wall_side = 0;
  for (int iteration = 0; iteration < 32; ++iteration) {
    double best_exit = t_cur + 1e-7;
    int best_rect = -1, best_side = 0;
    for (int r : candidates) {
      const Rect& g = rects[r];
      const Eigen::Vector2d rel = o.head<2>() - g.a;
      const double s0 = rel.dot(g.u), ds = d.head<2>().dot(g.u);
      const double c0 = rel.dot(g.n), dc = d.head<2>().dot(g.n);
      double t_in = -kInf, t_out = kInf;
      int side = -1;
      auto slab = [&](double x0, double dx, double lo, double hi, int side_lo, int side_hi) {
        if (std::abs(dx) < 1e-12) {
          if (x0 < lo || x0 > hi) t_out = -kInf;
          return;
        }
        double ta = (lo - x0) / dx, tb = (hi - x0) / dx;
        int exit_side = dx > 0 ? side_hi : side_lo;
        if (ta > tb) std::swap(ta, tb);
        t_in = std::max(t_in, ta);
        if (tb < t_out) {
          t_out = tb;
          side = exit_side;
        }
      };
      slab(s0, ds, 0.0, g.length, 0, 1);
      slab(c0, dc, -g.half_width, g.half_width, 2, 3);
      if (t_in > t_cur + 1e-7 || t_out <= best_exit) continue;
      best_exit = t_out;
      best_rect = r;
      best_side = side;
    }
    if (best_rect < 0) break;
    t_cur = best_exit;
    wall_rect = best_rect;
    wall_side = best_side;
  }
  if (wall_rect < 0) return kInf;
  const Rect& g = rects[wall_rect];
  const Eigen::Vector3d p = o + t_cur * d;
  const Eigen::Vector2d rel = p.head<2>() - g.a;
  const Eigen::Vector2d normal2 = wall_side < 2 ? g.u : g.n;
  hit->surface = 2 + 4 * wall_rect + wall_side;
  hit->n_W = Eigen::Vector3d(normal2.x(), normal2.y(), 0.0);
  if (hit->n_W.dot(d) > 0) hit->n_W = -hit->n_W;
  hit->texture_uv = Eigen::Vector2d(wall_side < 2 ? rel.dot(g.n) : rel.dot(g.u), p.z());
  return t_cur;
}

double SceneRenderer::Geometry::CeilingAt(const Eigen::Vector2d& xy,
                                          const std::vector<int>& candidates,
                                          double fallback) const {
  double top = -kInf;
  for (int r : candidates) {
    const Rect& g = rects[r];
    const Eigen::Vector2d rel = xy - g.a;
    const double s = rel.dot(g.u), c = rel.dot(g.n);
    if (s >= 0.0 && s <= g.length && std::abs(c) <= g.half_width) top = std::max(top, g.height);
  }
  return Height(xy) + (std::isfinite(top) ? top : fallback);
}

// The tunnel ceiling: the floor raised by the highest segment containing the point; a few
// fixed-point steps from the camera's ceiling height (the floor's slopes are gentle).
double SceneRenderer::Geometry::TunnelCeiling(const Eigen::Vector3d& o, const Eigen::Vector3d& d,
                                              const std::vector<int>& candidates,
                                              double camera_ceiling) const {
  if (d.z() < 1e-6) return kInf;
  double z = camera_ceiling;
  double t = (z - o.z()) / d.z();
  for (int i = 0; i < 4 && t > 0.0; ++i) {
    z = CeilingAt((o + t * d).head<2>(), candidates, camera_ceiling - Height(o.head<2>()));
    t = (z - o.z()) / d.z();
  }
  return t > 0.0 ? t : kInf;
}

std::vector<int> SceneRenderer::Geometry::Candidates(const Eigen::Vector2d& xy) const {
  int seg = 0;
  route->Project(xy, &seg);
  std::vector<int> out;
  for (int r = std::max(0, seg - 3); r <= std::min<int>(rects.size() - 1, seg + 3); ++r) {
    out.push_back(r);
  }
  return out;
}

SceneRenderer::SceneRenderer(const Scene& scene, const PinholeRadtanCamera& camera, uint32_t seed,
                             const RenderOptions& options)
    : scene_(scene),
      camera_(camera),
      seed_(seed),
      options_(options),
      geometry_(std::make_unique<Geometry>()) {
  std::string why;
  CHECK(options.IsValid(&why)) << "RenderOptions: " << why;
  Geometry& g = *geometry_;
  if (scene.has_room) {
    // The room: a fine grid (obstacle edges stay sharp) in tiles of 0.48 m.
    g.room = true;
    g.X = 0.5 * scene.room_length_m;
    g.Y = 0.5 * scene.room_width_m;
    g.H = scene.room_height_m;
    g.BuildGrid(scene.terrain, Eigen::Vector2d(-g.X - 0.1, -g.Y - 0.1),
                Eigen::Vector2d(g.X + 0.1, g.Y + 0.1), 0.04, 12);
  } else {
    CHECK(!scene.route.segments.empty()) << "SceneRenderer: a scene without room or route";
    g.route = &scene.route;
    Eigen::Vector2d lo = Eigen::Vector2d::Constant(kInf), hi = -lo;
    for (const MineRoute::Segment& s : scene.route.segments) {
      const Eigen::Vector2d u = (s.b - s.a).normalized();
      Geometry::Rect r;
      r.half_width = 0.5 * s.width;
      r.a = s.a - r.half_width * u;
      r.u = u;
      r.n = Eigen::Vector2d(-u.y(), u.x());
      r.length = (s.b - s.a).norm() + s.width;
      r.height = s.height;
      g.rects.push_back(r);
      for (const Eigen::Vector2d& p : {s.a, s.b}) {
        lo = lo.cwiseMin(p - Eigen::Vector2d::Constant(s.width + 1.0));
        hi = hi.cwiseMax(p + Eigen::Vector2d::Constant(s.width + 1.0));
      }
    }
    // The tunnels' floor has no obstacles, only gentle slopes: a coarse grid is exact enough.
    g.BuildGrid(scene.terrain, lo, hi, 0.5, 4);
  }
  // Per-pixel rays at the pixel centres.
  rays_C_.assign(static_cast<size_t>(camera.width()) * camera.height(), Eigen::Vector3f::Zero());
  for (int v = 0; v < camera.height(); ++v) {
    for (int u = 0; u < camera.width(); ++u) {
      Eigen::Vector3d ray;
      if (camera.Unproject(Eigen::Vector2d(u, v), &ray) && ray.z() > 0.0) {
        rays_C_[static_cast<size_t>(v) * camera.width() + u] = ray.normalized().cast<float>();
      }
    }
  }
}

SceneRenderer::~SceneRenderer() = default;

SceneRenderer::RayOrigin SceneRenderer::Origin(const Eigen::Vector3d& o_W) const {
  const Geometry& g = *geometry_;
  RayOrigin origin;
  origin.o_W = o_W;
  origin.camera_ceiling = g.H;
  if (!g.room) {
    origin.candidates = g.Candidates(o_W.head<2>());
    origin.camera_ceiling = g.CeilingAt(o_W.head<2>(), origin.candidates, 3.5);
  }
  return origin;
}

bool SceneRenderer::CastRay(const Eigen::Vector3d& o_W, const Eigen::Vector3d& d_W,
                            RayHit* hit) const {
  return CastRayFrom(Origin(o_W), d_W, hit);
}

bool SceneRenderer::CastRayFrom(const RayOrigin& origin, const Eigen::Vector3d& d_W,
                                RayHit* hit) const {
  const Geometry& g = *geometry_;
  const Eigen::Vector3d& o_W = origin.o_W;
  const std::vector<int>& candidates = origin.candidates;
  const double camera_ceiling = origin.camera_ceiling;
  RayHit wall;
  const double t_wall =
      g.room ? g.RoomWall(o_W, d_W, &wall) : g.TunnelWall(o_W, d_W, candidates, &wall);
  double t_ceiling = kInf;
  if (g.room) {
    if (d_W.z() > 1e-9) t_ceiling = (g.H - o_W.z()) / d_W.z();
  } else {
    t_ceiling = g.TunnelCeiling(o_W, d_W, candidates, camera_ceiling);
  }
  double t_pillar = kInf;
  int pillar = -1;
  for (int i = 0; i < static_cast<int>(scene_.pillars.size()); ++i) {
    const double t = RayPillarEntry(scene_.pillars[i], o_W, d_W);
    if (t < t_pillar) {
      t_pillar = t;
      pillar = i;
    }
  }
  const double t_max = std::min({t_wall, t_ceiling, t_pillar, options_.max_range_m});
  if (g.FloorHit(o_W, d_W, t_max, hit)) return true;
  if (!(t_max < options_.max_range_m)) return false;
  if (t_pillar <= std::min(t_wall, t_ceiling)) {
    const Pillar& p = scene_.pillars[pillar];
    hit->range = t_pillar;
    hit->p_W = o_W + t_pillar * d_W;
    const Eigen::Vector2d radial = (hit->p_W.head<2>() - p.center) / p.radius;
    hit->n_W = Eigen::Vector3d(radial.x(), radial.y(), 0.0);
    // Unrolled: arc length around the pillar, height.
    hit->texture_uv = Eigen::Vector2d(p.radius * std::atan2(radial.y(), radial.x()), hit->p_W.z());
    hit->surface = kFirstPillarSurface + pillar;
  } else if (t_ceiling <= t_wall) {
    hit->range = t_ceiling;
    hit->p_W = o_W + t_ceiling * d_W;
    hit->n_W = -Eigen::Vector3d::UnitZ();
    hit->texture_uv = hit->p_W.head<2>();
    hit->surface = 1;
  } else {
    *hit = wall;
    hit->range = t_wall;
    hit->p_W = o_W + t_wall * d_W;
  }
  return true;
}

bool SceneRenderer::SurfacePoint(const Eigen::Isometry3d& T_W_C, const Eigen::Vector2d& uv,
                                 Eigen::Vector3d* p_W) const {
  Eigen::Vector3d ray;
  if (!camera_.Unproject(uv, &ray) || ray.z() <= 0.0) return false;
  RayHit hit;
  if (!CastRay(T_W_C.translation(), T_W_C.linear() * ray.normalized(), &hit)) return false;
  *p_W = hit.p_W;
  return true;
}

// Albedo of the surface (value-noise octaves and painted rectangles) faded by the footprint,
// times the lighting.
double SceneRenderer::Shade(const Eigen::Vector3d& d_W, const RayHit& hit) const {
  const double cos_incidence = std::max(0.0, -d_W.dot(hit.n_W));
  const double f = 0.5 * (camera_.fx() + camera_.fy());
  // The pixel's larger extent on the surface [m].
  const double footprint = hit.range / f / std::max(cos_incidence, 0.2);
  const uint32_t surface_seed = Hash(hit.surface, 0x5EED, seed_);
  const Eigen::Vector2d& uv = hit.texture_uv;
  static constexpr double kWavelength[] = {1.7, 0.6, 0.21, 0.075};
  static constexpr double kAmplitude[] = {1.0, 0.6, 0.45, 0.3};
  double noise = 0.0;
  for (int k = 0; k < 4; ++k) {
    const double lambda = kWavelength[k] * options_.texture_scale;
    // Full weight above 8 px per wavelength, none below 4 px.
    const double w = Clamp01(lambda / footprint / 4.0 - 1.0);
    if (w > 0.0) {
      noise += w * kAmplitude[k] * ValueNoise(uv.x() / lambda, uv.y() / lambda, surface_seed + k);
    }
  }
  double grey = 0.5 + 0.3 * std::tanh(1.2 * noise);
  // Painted rectangles, one in about a third of the cells, anti-aliased over the footprint.
  const double cell = 0.32 * options_.texture_scale;
  const double w_paint = Clamp01(cell / footprint / 3.0 - 1.0);
  if (w_paint > 0.0) {
    const int64_t ix = static_cast<int64_t>(std::floor(uv.x() / cell));
    const int64_t iy = static_cast<int64_t>(std::floor(uv.y() / cell));
    const uint32_t h = Hash(ix, iy, surface_seed ^ 0xA5A5A5A5u);
    if ((h & 0xFF) < 90) {
      const uint32_t h2 = Mix(h);
      const double cx = (0.3 + 0.4 * Unit(Mix(h2 + 1))) * cell;
      const double cy = (0.3 + 0.4 * Unit(Mix(h2 + 2))) * cell;
      const double hx = (0.12 + 0.16 * Unit(Mix(h2 + 3))) * cell;
      const double hy = (0.12 + 0.16 * Unit(Mix(h2 + 4))) * cell;
      const double lx = uv.x() - ix * cell, ly = uv.y() - iy * cell;
      const double dist = std::max(std::abs(lx - cx) - hx, std::abs(ly - cy) - hy);
      const double cover = Clamp01(0.5 - dist / footprint);
      const double paint = (h >> 8) & 1 ? 0.92 : 0.08;
      grey += (paint - grey) * cover * w_paint;
    }
  }
  double light = 0.55 + 0.45 * cos_incidence;
  if (!geometry_->room) {
    light = 0.3 + 0.7 * cos_incidence;
    if (options_.headlamp_range_m > 0.0) {
      const double r = hit.range / options_.headlamp_range_m;
      light /= 1.0 + r * r;
    }
  }
  return grey * light;
}

cv::Mat SceneRenderer::Render(const Eigen::Isometry3d& T_W_C, double brightness,
                              uint64_t frame_index) const {
  const int width = camera_.width(), height = camera_.height();
  cv::Mat image(height, width, CV_8UC1);
  const Eigen::Matrix3d R_W_C = T_W_C.linear();
  // The segment search and the camera's ceiling once per frame, not per pixel.
  const RayOrigin origin = Origin(T_W_C.translation());
  const uint32_t noise_seed = Hash(static_cast<int64_t>(frame_index), 0x0153, seed_);
  auto render_rows = [&](int v0, int v1) {
    for (int v = v0; v < v1; ++v) {
      uint8_t* row = image.ptr<uint8_t>(v);
      for (int u = 0; u < width; ++u) {
        const size_t i = static_cast<size_t>(v) * width + u;
        double value = 0.0;
        const Eigen::Vector3f& ray = rays_C_[i];
        RayHit hit;
        if (ray.z() > 0.0f) {
          const Eigen::Vector3d d_W = R_W_C * ray.cast<double>();
          if (CastRayFrom(origin, d_W, &hit)) value = 0.85 * 255.0 * brightness * Shade(d_W, hit);
        }
        if (options_.image_noise > 0.0) {
          // Approximately Gaussian: the sum of four uniform bytes of one hash, unit variance.
          const uint32_t h = Hash(static_cast<int64_t>(i), 0, noise_seed);
          const double s = (h & 0xFF) + ((h >> 8) & 0xFF) + ((h >> 16) & 0xFF) + (h >> 24);
          value += options_.image_noise * (s - 510.0) / 147.8;
        }
        row[u] = static_cast<uint8_t>(std::clamp(std::lround(value), 0L, 255L));
      }
    }
  };
  int threads = options_.threads > 0 ? options_.threads
                                     : static_cast<int>(std::thread::hardware_concurrency());
  threads = std::clamp(threads, 1, 16);
  if (threads == 1) {
    render_rows(0, height);
    return image;
  }
  std::vector<std::thread> workers;
  for (int k = 0; k < threads; ++k) {
    workers.emplace_back(render_rows, height * k / threads, height * (k + 1) / threads);
  }
  for (std::thread& w : workers) w.join();
  return image;
}

Eigen::Isometry3d TrueCameraPose(const SimulationResult& result, double t) {
  const BaseState base = result.truth.drift.Apply(result.truth.gait.base.Evaluate(t));
  Eigen::Isometry3d T_W_B = Eigen::Isometry3d::Identity();
  T_W_B.linear() = base.R_W_B;
  T_W_B.translation() = base.p_W_B;
  return T_W_B * result.truth.T_B_C;
}

std::vector<CameraFrame> RenderSequenceImages(const SimulationResult& result,
                                              const SimulatorOptions& options,
                                              const RenderOptions& render,
                                              const std::string& image_dir,
                                              const std::function<void(double)>& progress) {
  const CameraSimOptions& co = options.sensors.camera;
  const PinholeRadtanCamera camera(co.width, co.height, co.fx, co.fy, co.cx, co.cy, co.distortion);
  const SceneRenderer renderer(result.truth.scene, camera, options.scenario.seed, render);
  std::error_code ec;
  std::filesystem::create_directories(image_dir, ec);
  if (ec) throw InputError(image_dir, 0, "", "cannot create folder: " + ec.message());
  const int64_t n_frames =
      static_cast<int64_t>(std::floor(options.scenario.duration_s * co.rate_hz + 1e-9)) + 1;
  const double phase = 2.0 * M_PI * Unit(Hash(options.scenario.seed, 0xE0, 0x1234));
  std::vector<CameraFrame> frames;
  for (int64_t f = 0; f < n_frames; ++f) {
    if (progress && f % std::max<int64_t>(1, n_frames / 100) == 0) {
      progress(static_cast<double>(f) / n_frames);
    }
    const Timestamp t_ns =
        static_cast<Timestamp>(std::llround(static_cast<double>(f) * 1e9 / co.rate_hz));
    const double t = ToSeconds(t_ns);
    bool blackout = false;
    double brightness = BlackoutFade(result.truth.scene.blackouts, t, co.fade_s, &blackout);
    if (blackout) brightness = render.blackout_brightness;
    const double w = 2.0 * M_PI * t / render.exposure_period_s;
    brightness *= 1.0 + render.exposure_variation *
                            (0.7 * std::sin(w + phase) + 0.3 * std::sin(2.7 * w + 2.0 * phase));
    const cv::Mat image =
        renderer.Render(TrueCameraPose(result, t), brightness, static_cast<uint64_t>(f));
    CameraFrame frame;
    frame.t_ns = t_ns;
    frame.camera_id = 0;
    frame.image_path =
        (std::filesystem::path(image_dir) / (std::to_string(t_ns) + ".png")).string();
    if (!cv::imwrite(frame.image_path, image)) {
      throw InputError(frame.image_path, 0, "", "cannot write the rendered image");
    }
    frames.push_back(std::move(frame));
  }
  return frames;
}

}  // namespace sim
}  // namespace vikd
