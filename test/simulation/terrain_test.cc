#include "vikd/simulation/terrain.h"

#include <gtest/gtest.h>

#include <cmath>

namespace vikd::sim {
namespace {

TEST(TerrainTest, PlatformRampsUpHoldsAndRampsDownWithSideRamps) {
  ElevationFeature f;
  f.kind = ElevationFeature::Kind::kPlatform;
  f.origin = Eigen::Vector2d(1.0, 2.0);
  f.yaw = M_PI / 2;  // along +y
  f.height = 0.3;
  f.run = 1.5;
  f.plateau_length = 2.0;
  f.half_width = 1.0;
  f.side_run = 0.5;
  EXPECT_DOUBLE_EQ(f.Length(), 5.0);
  EXPECT_NEAR(f.Height({1.0, 2.0 + 0.75}), 0.15, 1e-12);  // half way up
  EXPECT_NEAR(f.Height({1.0, 2.0 + 2.5}), 0.3, 1e-12);    // plateau
  EXPECT_NEAR(f.Height({1.0, 2.0 + 4.5}), 0.1, 1e-12);    // two thirds down
  EXPECT_EQ(f.Height({1.0, 1.9}), 0.0);
  EXPECT_EQ(f.Height({1.0, 7.1}), 0.0);
  // Across: local w = −x (left of +y is −x); full height within 1 m, half at 1.25 m.
  EXPECT_NEAR(f.Height({1.0 - 0.9, 4.5}), 0.3, 1e-12);
  EXPECT_NEAR(f.Height({1.0 + 1.25, 4.5}), 0.15, 1e-12);
  EXPECT_EQ(f.Height({1.0 + 1.6, 4.5}), 0.0);
  EXPECT_EQ(f.TypeAt({1.0, 3.0}), TerrainType::kRamp);
  EXPECT_EQ(f.TypeAt({1.0, 8.0}), TerrainType::kRigid);
}

TEST(TerrainTest, StairsHaveDiscreteRises) {
  ElevationFeature f;
  f.kind = ElevationFeature::Kind::kStairs;
  f.height = 0.3;
  f.steps = 3;
  f.run = 0.5;
  f.plateau_length = 1.0;
  f.half_width = 2.0;
  EXPECT_DOUBLE_EQ(f.Length(), 4.0);
  EXPECT_NEAR(f.Height({0.2, 0.0}), 0.1, 1e-12);
  EXPECT_NEAR(f.Height({0.7, 0.0}), 0.2, 1e-12);
  EXPECT_NEAR(f.Height({1.2, 0.0}), 0.3, 1e-12);
  EXPECT_NEAR(f.Height({2.2, 0.0}), 0.3, 1e-12);
  EXPECT_NEAR(f.Height({2.7, 0.0}), 0.2, 1e-12);
  EXPECT_NEAR(f.Height({3.7, 0.0}), 0.0, 1e-12);
  EXPECT_EQ(f.TypeAt({1.0, 0.5}), TerrainType::kStep);
}

TEST(TerrainTest, SlopeIsAHalfPlane) {
  ElevationFeature f;
  f.kind = ElevationFeature::Kind::kSlope;
  f.height = -1.0;
  f.run = 10.0;
  EXPECT_EQ(f.Height({-5.0, 100.0}), 0.0);
  EXPECT_NEAR(f.Height({2.5, -40.0}), -0.25, 1e-12);
  EXPECT_NEAR(f.Height({50.0, 3.0}), -1.0, 1e-12);
  EXPECT_EQ(f.TypeAt({5.0, 0.0}), TerrainType::kSlope);
  EXPECT_EQ(f.TypeAt({15.0, 0.0}), TerrainType::kRigid);
}

TEST(TerrainTest, MapSumsFeaturesAndPatchesWin) {
  TerrainMap map;
  ElevationFeature a;
  a.kind = ElevationFeature::Kind::kSlope;
  a.height = 1.0;
  a.run = 10.0;
  map.AddFeature(a);
  ElevationFeature b = a;
  b.yaw = M_PI / 2;
  map.AddFeature(b);
  EXPECT_NEAR(map.Height({5.0, 2.0}), 0.7, 1e-12);
  SurfacePatch p;
  p.type = TerrainType::kSoft;
  p.center = Eigen::Vector2d(5.0, 2.0);
  p.yaw = M_PI / 4;
  p.half_length = 1.0;
  p.half_width = 0.2;
  map.AddPatch(p);
  EXPECT_EQ(map.TypeAt({5.5, 2.5}), TerrainType::kSoft);   // along the diagonal
  EXPECT_EQ(map.TypeAt({5.5, 1.5}), TerrainType::kSlope);  // across: outside the patch
  EXPECT_TRUE(p.Contains({5.5, 1.5}, 0.6));
  EXPECT_EQ(map.PatchAt({5.5, 1.5}), nullptr);
  EXPECT_STREQ(TerrainName(TerrainType::kSlippery), "slippery");
}

}  // namespace
}  // namespace vikd::sim

namespace vikd::sim {
namespace {

TEST(TerrainTest, RouteFloorFollowsTheArcLengthOfTheClosestRoutePoint) {
  RouteFloor floor;
  floor.vertices = {{0, 0}, {10, 0}, {10, 10}};
  floor.s = {0.0, 3.0, 7.0};
  floor.h = {0.0, 0.0, 0.4};
  TerrainMap map;
  map.SetRouteFloor(floor);
  EXPECT_NEAR(floor.ArcLength({5.0, 1.5}), 5.0, 1e-12);
  EXPECT_NEAR(floor.ArcLength({11.0, 4.0}), 14.0, 1e-12);
  EXPECT_NEAR(map.Height({5.0, -1.0}), 0.2, 1e-12);  // half way up the ramp
  EXPECT_NEAR(map.Height({2.0, 1.0}), 0.0, 1e-12);
  EXPECT_NEAR(map.Height({9.0, 8.0}), 0.4, 1e-12);  // beyond the last knot: constant
  EXPECT_EQ(map.TypeAt({5.0, 0.5}), TerrainType::kSlope);
  EXPECT_EQ(map.TypeAt({9.5, 5.0}), TerrainType::kRigid);
  bool sloped = true;
  EXPECT_NEAR(floor.Height({1.0, 0.0}, &sloped), 0.0, 1e-12);
  EXPECT_FALSE(sloped);
}

}  // namespace
}  // namespace vikd::sim
