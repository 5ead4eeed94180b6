#include "vikd/simulation/terrain.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace vikd {
namespace sim {

const char* TerrainName(TerrainType type) {
  switch (type) {
    case TerrainType::kRigid:
      return "rigid";
    case TerrainType::kSlippery:
      return "slippery";
    case TerrainType::kSoft:
      return "soft";
    case TerrainType::kRamp:
      return "ramp";
    case TerrainType::kStep:
      return "step";
    case TerrainType::kSlope:
      return "slope";
  }
  return "rigid";
}

bool SurfacePatch::Contains(const Eigen::Vector2d& xy, double margin) const {
  const Eigen::Vector2d d = xy - center;
  const double c = std::cos(yaw), s = std::sin(yaw);
  const double u = c * d.x() + s * d.y();
  const double w = -s * d.x() + c * d.y();
  return std::abs(u) <= half_length + margin && std::abs(w) <= half_width + margin;
}

Eigen::Vector2d ElevationFeature::Local(const Eigen::Vector2d& xy) const {
  const Eigen::Vector2d d = xy - origin;
  const double c = std::cos(yaw), s = std::sin(yaw);
  return Eigen::Vector2d(c * d.x() + s * d.y(), -s * d.x() + c * d.y());
}

double ElevationFeature::Length() const {
  switch (kind) {
    case Kind::kPlatform:
      return 2.0 * run + plateau_length;
    case Kind::kStairs:
      return 2.0 * steps * run + plateau_length;
    case Kind::kSlope:
      return run;
  }
  return 0.0;
}

double ElevationFeature::Height(const Eigen::Vector2d& xy) const {
  const Eigen::Vector2d l = Local(xy);
  const double u = l.x(), w = std::abs(l.y());
  if (kind == Kind::kSlope) return height * std::clamp(u / run, 0.0, 1.0);
  if (u < 0.0 || u >= Length()) return 0.0;
  double lateral = 1.0;
  if (w > half_width) lateral = std::max(0.0, 1.0 - (w - half_width) / side_run);
  if (lateral == 0.0) return 0.0;
  double profile = 1.0;
  if (kind == Kind::kPlatform) {
    if (u < run) {
      profile = u / run;
    } else if (u > run + plateau_length) {
      profile = 1.0 - (u - run - plateau_length) / run;
    }
  } else {  // stairs: the k-th tread (k = 0..steps−1) is at (k + 1)/steps of the height
    const double up = steps * run;
    if (u < up) {
      profile = (std::floor(u / run) + 1.0) / steps;
    } else if (u >= up + plateau_length) {
      const double k = std::floor((u - up - plateau_length) / run);
      profile = (steps - 1.0 - k) / steps;
    }
  }
  return height * profile * lateral;
}

TerrainType ElevationFeature::TypeAt(const Eigen::Vector2d& xy) const {
  const Eigen::Vector2d l = Local(xy);
  if (kind == Kind::kSlope) {
    return (l.x() >= 0.0 && l.x() <= run) ? TerrainType::kSlope : TerrainType::kRigid;
  }
  if (l.x() < 0.0 || l.x() >= Length() || std::abs(l.y()) >= half_width + side_run) {
    return TerrainType::kRigid;
  }
  return kind == Kind::kStairs ? TerrainType::kStep : TerrainType::kRamp;
}

double RouteFloor::ArcLength(const Eigen::Vector2d& xy) const {
  double best = std::numeric_limits<double>::infinity(), best_s = 0.0, s0 = 0.0;
  for (size_t i = 0; i + 1 < vertices.size(); ++i) {
    const Eigen::Vector2d ab = vertices[i + 1] - vertices[i];
    const double len = ab.norm();
    const double f =
        len > 0.0 ? std::clamp((xy - vertices[i]).dot(ab) / (len * len), 0.0, 1.0) : 0.0;
    const double d = (vertices[i] + f * ab - xy).squaredNorm();
    if (d < best) {
      best = d;
      best_s = s0 + f * len;
    }
    s0 += len;
  }
  return best_s;
}

double RouteFloor::Height(const Eigen::Vector2d& xy, bool* sloped) const {
  if (sloped != nullptr) *sloped = false;
  if (empty()) return 0.0;
  const double a = ArcLength(xy);
  if (a <= s.front()) return h.front();
  if (a >= s.back()) return h.back();
  const size_t k = static_cast<size_t>(std::upper_bound(s.begin(), s.end(), a) - s.begin());
  const double f = (a - s[k - 1]) / (s[k] - s[k - 1]);
  if (sloped != nullptr) *sloped = h[k] != h[k - 1];
  return h[k - 1] + f * (h[k] - h[k - 1]);
}

double TerrainMap::Height(const Eigen::Vector2d& xy) const {
  double h = floor_.Height(xy);
  for (const ElevationFeature& f : features_) h += f.Height(xy);
  return h;
}

const SurfacePatch* TerrainMap::PatchAt(const Eigen::Vector2d& xy) const {
  for (const SurfacePatch& p : patches_) {
    if (p.Contains(xy)) return &p;
  }
  return nullptr;
}

TerrainType TerrainMap::TypeAt(const Eigen::Vector2d& xy) const {
  if (const SurfacePatch* p = PatchAt(xy)) return p->type;
  TerrainType best = TerrainType::kRigid;
  auto rank = [](TerrainType t) {
    return t == TerrainType::kStep    ? 3
           : t == TerrainType::kRamp  ? 2
           : t == TerrainType::kSlope ? 1
                                      : 0;
  };
  for (const ElevationFeature& f : features_) {
    const TerrainType t = f.TypeAt(xy);
    if (rank(t) > rank(best)) best = t;
  }
  bool sloped = false;
  floor_.Height(xy, &sloped);
  if (sloped && rank(TerrainType::kSlope) > rank(best)) best = TerrainType::kSlope;
  return best;
}

}  // namespace sim
}  // namespace vikd
