#include "travexplorer/core/voxel_grid.hpp"

#include <gtest/gtest.h>

#include <random>
#include <unordered_map>

#include "travexplorer/core/camera.hpp"
#include "travexplorer/sim/box_world.hpp"

namespace travexplorer {
namespace {

TEST(GridGeometry, IndexAndCentreRoundTrip) {
  GridGeometry g(0.05);
  EXPECT_EQ(g.index_of(Vec3(0.0, 0.0, 0.0)), VoxelIndex(0, 0, 0));
  EXPECT_EQ(g.index_of(Vec3(-0.001, 0.049, 0.05)), VoxelIndex(-1, 0, 1));
  const VoxelIndex v{-7, 3, 12};
  EXPECT_EQ(g.index_of(g.center_of(v)), v);
  EXPECT_EQ(g.voxels_for(0.18), 4);
  EXPECT_EQ(g.voxels_for(0.20), 4);
}

TEST(BlockGrid, MatchesAHashMapOnRandomAccess) {
  BlockGrid<int> grid(-1);
  std::unordered_map<VoxelIndex, int> reference;
  std::mt19937 rng(3);
  std::uniform_int_distribution<int> coord(-200, 200);
  for (int i = 0; i < 20000; ++i) {
    const VoxelIndex v{coord(rng), coord(rng), coord(rng) / 10};
    grid.at(v) = i;
    reference[v] = i;
  }
  for (const auto& [v, value] : reference) ASSERT_EQ(grid.get(v), value);
  EXPECT_EQ(grid.get({100000, 0, 0}), -1);
  EXPECT_EQ(grid.find({100000, 0, 0}), nullptr);
  size_t set = 0;
  grid.for_each([&](const VoxelIndex& v, int value) {
    if (value >= 0) {
      ++set;
      EXPECT_EQ(reference.at(v), value);
    }
  });
  EXPECT_EQ(set, reference.size());
  BlockGrid<int> copy = grid.clone();
  EXPECT_EQ(copy.num_blocks(), grid.num_blocks());
  for (const auto& [v, value] : reference) ASSERT_EQ(copy.get(v), value);
}

TEST(BlockGrid, OffsetsRoundTripForNegativeIndices) {
  using G = BlockGrid<uint8_t>;
  for (const VoxelIndex v : {VoxelIndex{-1, -1, -1}, VoxelIndex{-8, 7, -9}, VoxelIndex{15, -16, 0}}) {
    EXPECT_EQ(G::voxel_of(G::block_of(v), G::offset_of(v)), v);
  }
}

TEST(IndexBox, ExtendIntersectExpand) {
  IndexBox a;
  EXPECT_TRUE(a.empty());
  a.extend(VoxelIndex{0, 0, 0});
  a.extend(VoxelIndex{2, 3, 1});
  EXPECT_EQ(a.volume(), 3 * 4 * 2);
  IndexBox b;
  b.extend(VoxelIndex{3, 3, 1});
  EXPECT_FALSE(a.intersects(b));
  EXPECT_TRUE(a.expanded(1, 0, 0).intersects(b));
}

TEST(Camera, PoseLooksAlongHeadingAndPitchesDown) {
  const Pose T = camera_pose(Vec3(1, 2, 0.88), M_PI / 2, 0.0);
  const Vec3 forward = T.linear() * Vec3::UnitZ();
  EXPECT_NEAR(forward.y(), 1.0, 1e-12);
  const Pose Td = camera_pose(Vec3(0, 0, 0.88), 0.0, M_PI / 6);
  EXPECT_LT((Td.linear() * Vec3::UnitZ()).z(), -0.49);
  EXPECT_TRUE(is_valid_pose(T));
  Pose bad = T;
  bad.translation().x() = std::nan("");
  EXPECT_FALSE(is_valid_pose(bad));
}

TEST(BoxWorld, RenderedDepthOfAFloorMatchesAnalyticDistance) {
  sim::BoxWorld w;
  w.add({-20, -20, -0.2}, {20, 20, 0}, "floor");
  const CameraIntrinsics K = CameraIntrinsics::from_hfov(64, 48, 79.0);
  const Pose T = camera_pose(Vec3(0, 0, 1.0), 0.0, M_PI / 4);  // 45 deg down
  const auto depth = w.render_depth(K, T, 5.0);
  // Centre pixel ray hits the floor at range sqrt(2) * 1.0 m, z-depth the same.
  const float d = depth[size_t(24) * 64 + 32];
  const Vec3 ray = K.ray(32, 24);
  const Vec3 dir = T.linear() * ray.normalized();
  EXPECT_NEAR(d * ray.norm(), 1.0 / -dir.z(), 1e-6);
}

TEST(BoxWorld, StairWorldsHaveTheirTreads) {
  EXPECT_EQ(sim::straight_stair(10).tread_tops.size(), 10u);
  EXPECT_EQ(sim::l_stair(5).tread_tops.size(), 10u);
  EXPECT_EQ(sim::u_stair(9).tread_tops.size(), 18u);
  const auto w = sim::two_floor_balcony();
  EXPECT_TRUE(w.inside(w.tread_tops.front().point - Vec3(0, 0, 0.01)));
  EXPECT_FALSE(w.inside(w.start + Vec3(0, 0, 0.5)));
}

}  // namespace
}  // namespace travexplorer
