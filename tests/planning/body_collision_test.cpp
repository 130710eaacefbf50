// BodyCollisionChecker: the Go2 box against occupied voxels with FCL. A
// trajectory that clips a wall corner is rejected at the pose where the box
// first reaches the wall; one that clears it is accepted; climbing a stair
// with the box pitched along the slope is free; change sets update the octree.
#include "travexplorer/planning/body_collision.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "travexplorer/map/voxel_map.hpp"
#include "travexplorer/sim/box_world.hpp"

namespace travexplorer {
namespace {

constexpr double kRes = 0.05;

/// Voxels of the box [x0, x1) x [y0, y1) x [z0, z1) (metres, voxel-aligned).
std::vector<VoxelIndex> block(double x0, double x1, double y0, double y1, double z0, double z1) {
  std::vector<VoxelIndex> v;
  for (int i = int(std::lround(x0 / kRes)); i < int(std::lround(x1 / kRes)); ++i)
    for (int j = int(std::lround(y0 / kRes)); j < int(std::lround(y1 / kRes)); ++j)
      for (int k = int(std::lround(z0 / kRes)); k < int(std::lround(z1 / kRes)); ++k) v.push_back({i, j, k});
  return v;
}

/// A straight constant-speed B-spline from a to b (speed 0.5 m/s).
BSplineTrajectory line(const Vec3& a, const Vec3& b) {
  BSplineTrajectory t;
  const int n = 20;
  t.knot_span_s = (b - a).norm() / 0.5 / n;
  for (int i = -1; i <= n + 1; ++i) t.control_points.push_back(a + (b - a) * (double(i) / n));
  return t;
}

/// Floor slab (top at z = 0) plus a solid block x in [1, 3], y in [0, 2]: its corner at (1, 0).
VoxelMap corner_map() {
  VoxelMap map(VoxelMapConfig{});
  map.mark_occupied(block(-1, 4, -2, 3, -0.05, 0.0));
  map.mark_occupied(block(1, 3, 0, 2, 0, 1.0));
  return map;
}

TEST(BodyCollision, DefaultConfigIsValidAndBadFieldsAreNamed) {
  EXPECT_FALSE(BodyCollisionConfig{}.validate().has_value());
  BodyCollisionConfig c;
  c.width_m = 0;
  ASSERT_TRUE(c.validate().has_value());
  EXPECT_EQ(c.validate()->field, "BodyCollision.width_m");
  EXPECT_THROW(BodyCollisionChecker(c, kRes), ConfigError);
  c = {};
  c.bottom_clearance_m = 0.5;
  EXPECT_EQ(c.validate()->field, "BodyCollision.bottom_clearance_m");
  EXPECT_THROW(BodyCollisionChecker(BodyCollisionConfig{}, 0.0), ConfigError);
}

TEST(BodyCollision, RejectsATrajectoryClippingAWallCornerAndAcceptsOneClearingIt) {
  const VoxelMap map = corner_map();
  BodyCollisionChecker checker(BodyCollisionConfig{}, kRes);
  checker.rebuild(map);
  EXPECT_EQ(checker.num_occupied(), map.num_occupied());
  // Along y = -0.05: the body's left side (y up to +0.105) overlaps the block
  // from the moment its front (x + 0.35) passes x = 1: feet at x = 0.65.
  const BSplineTrajectory clip = line({0, -0.05, 0}, {3, -0.05, 0});
  const auto hit = checker.first_collision_s(clip, 0.0);
  ASSERT_TRUE(hit.has_value()) << "the corner is clipped";
  const double x_hit = clip.position(*hit).x();
  EXPECT_GE(x_hit, 0.65 - 1e-9);
  EXPECT_LE(x_hit, 0.65 + 0.05 + 1e-9) << "first sample past the corner (spacing 0.05 m)";
  // Along y = -0.2: the left side reaches y = -0.045, one voxel short of the block.
  EXPECT_FALSE(checker.first_collision_s(line({0, -0.2, 0}, {3, -0.2, 0}), 0.0).has_value());
  // The same poses one by one: in front of the corner free, beside it blocked.
  EXPECT_FALSE(checker.collides({0.6, -0.05, 0}, 0.0));
  EXPECT_TRUE(checker.collides({0.7, -0.05, 0}, 0.0));
  // Turned 90 degrees the body is narrow along x: (0.7, -0.2) free, facing +y its nose hits the block.
  EXPECT_FALSE(checker.collides({0.7, -0.4, 0}, M_PI / 2));
  EXPECT_TRUE(checker.collides({1.2, -0.3, 0}, M_PI / 2));
  // A polyline gives the index of the first colliding point.
  const std::vector<Vec3> path = {{0, -0.05, 0}, {0.3, -0.05, 0}, {0.6, -0.05, 0}, {0.9, -0.05, 0}};
  ASSERT_TRUE(checker.first_collision(path).has_value());
  EXPECT_EQ(*checker.first_collision(path), 3u);
}

TEST(BodyCollision, ChangeSetsUpdateTheObstacles) {
  VoxelMap map(VoxelMapConfig{});
  BodyCollisionChecker checker(BodyCollisionConfig{}, kRes);
  checker.rebuild(map);
  EXPECT_FALSE(checker.collides({0, 0, 0}, 0.0));
  checker.update(map.mark_occupied(block(0.2, 0.3, -0.5, 0.5, 0.0, 1.0)));  // a wall just ahead
  EXPECT_TRUE(checker.collides({0, 0, 0}, 0.0));
  EXPECT_FALSE(checker.collides({-0.2, 0, 0}, 0.0));
  checker.update(map.mark_free(block(0.2, 0.3, -0.5, 0.5, 0.0, 1.0)));
  EXPECT_EQ(checker.num_occupied(), 0u);
  EXPECT_FALSE(checker.collides({0, 0, 0}, 0.0));
  // Obstacles below the box (a 0.2 m step under the body) never collide.
  checker.update(map.mark_occupied(block(-0.5, 0.5, -0.5, 0.5, 0.0, 0.2)));
  EXPECT_FALSE(checker.collides({0, 0, 0}, 0.0));
}

TEST(BodyCollision, ClimbingAStairWithThePitchedBodyIsFree) {
  const sim::BoxWorld world = sim::straight_stair(10);
  const GridGeometry grid(kRes);
  BodyCollisionChecker checker(BodyCollisionConfig{}, kRes);
  checker.add_occupied(world.rasterize(grid));
  // Along the flight's centre line from the ground floor to the upper floor,
  // the feet on the nosing line of the treads.
  const Vec3 a(-0.6, 0, 0), b(world.upper.x() - 0.9, 0, world.upper.z());
  std::vector<Vec3> up;
  up.push_back(a);
  up.push_back({0.0, 0, 0.0});
  for (const auto& t : world.tread_tops) up.push_back(t.point);
  up.push_back(b);
  BSplineTrajectory climb;
  climb.knot_span_s = 0.5;
  climb.control_points.push_back(up.front());
  for (const Vec3& p : up) climb.control_points.push_back(p);
  climb.control_points.push_back(up.back());
  EXPECT_FALSE(checker.first_collision_s(climb, 0.0).has_value());
  // A body 0.4 m wider than the flight (between its walls at |y| = 0.5) scrapes them.
  BodyCollisionConfig wide;
  wide.width_m = 1.1;
  BodyCollisionChecker wide_checker(wide, kRes);
  wide_checker.add_occupied(world.rasterize(grid));
  EXPECT_TRUE(wide_checker.first_collision_s(climb, 0.0).has_value());
}

}  // namespace
}  // namespace travexplorer
