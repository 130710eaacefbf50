// ValueMap (Sec. IV-B): Eq. 7 closed form, omega = cos^2(pi theta / FOV), and
// only visible traversable voxels are updated (a wall hides the floor behind it).
#include "travexplorer/semantics/value_map.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstdlib>
#include <new>
#include <numbers>

#include "travexplorer/map/incremental_inflator.hpp"
#include "travexplorer/map/traversability_layer.hpp"
#include "travexplorer/map/voxel_map.hpp"
#include "travexplorer/sim/box_world.hpp"

// Counts heap allocations so the steady-state test can assert none happen.
// (GCC 12 falsely flags malloc/free inside replaced operators.)
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
static std::atomic<size_t> g_allocations{0};
void* operator new(size_t n) {
  ++g_allocations;
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void* operator new[](size_t n) { return operator new(n); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, size_t) noexcept { std::free(p); }
void operator delete[](void* p, size_t) noexcept { std::free(p); }

namespace travexplorer {
namespace {

TEST(ValueMapConfig, DefaultsValidAndBadFieldNamed) {
  EXPECT_FALSE(ValueMapConfig{}.validate().has_value());
  ValueMapConfig c;
  c.max_range_m = -1;
  ASSERT_TRUE(c.validate().has_value());
  EXPECT_EQ(c.validate()->field, "ValueMap.max_range_m");
  EXPECT_THROW(ValueMap(c, GridGeometry(0.05)), ConfigError);
}

TEST(ValueMap, Eq7ClosedForm) {
  ValueCell c = ValueMap::fuse({}, 0.6, 0.3);
  EXPECT_FLOAT_EQ(c.s, 0.3f);
  EXPECT_FLOAT_EQ(c.r, 0.6f);
  c = ValueMap::fuse(c, 0.9, 0.8);
  EXPECT_FLOAT_EQ(c.s, float((0.6 * 0.3 + 0.9 * 0.8) / 1.5));
  EXPECT_FLOAT_EQ(c.r, float((0.36 + 0.81) / 1.5));
}

struct WalledFloor {
  sim::BoxWorld world;
  VoxelMap gt;
  TraversabilityLayer layer{TraversabilityConfig{}, GridGeometry(0.05)};
  WalledFloor() {
    world.add({-1, -3, -0.1}, {6, 3, 0}, "floor");
    world.add({2.0, -3, 0}, {2.1, 3, 2.0}, "wall");  // floor beyond x = 2.1 is hidden from x = 0
    const OccupancyUpdate& occ = gt.mark_occupied(world.rasterize(gt.geometry()));
    OccupancyUpdate all;
    all.became_occupied.assign(occ.became_occupied.begin(), occ.became_occupied.end());
    IncrementalInflator inflator(InflatorConfig{}, gt.geometry());
    // Seeds on both sides of the wall so the hidden floor is traversable too.
    const std::vector<Vec3> seeds{Vec3(0, 0, 0), Vec3(4, 0, 0)};
    const TraversabilityUpdate& cand = layer.label_static(gt, seeds);
    layer.apply_inflation(inflator, cand, inflator.update(gt, layer, all, cand));
  }
};

TEST(ValueMap, OnlyVisibleTraversableVoxelsUpdated) {
  WalledFloor f;
  const CameraIntrinsics K = CameraIntrinsics::from_hfov(160, 120, 79.0);
  const Vec3 cam(0, 0, 1.0);
  const Pose T = camera_pose(cam, 0.0, 0.5);
  const auto depth = f.world.render_depth(K, T, 10.0);
  const DepthImageView dv{depth.data(), K.width, K.height};
  ValueMap vm(ValueMapConfig{}, f.gt.geometry());
  const auto& st = vm.update(0.4, dv, K, T, f.layer);
  EXPECT_GT(st.voxels_updated, 100u);
  const VoxelIndex front = f.gt.geometry().index_of(Vec3(1.5, 0.3, -0.01));
  const VoxelIndex behind = f.gt.geometry().index_of(Vec3(3.5, 0.0, -0.01));
  ASSERT_TRUE(f.layer.is_traversable(front));
  ASSERT_TRUE(f.layer.is_traversable(behind));
  EXPECT_EQ(vm.value(behind).r, 0.0f) << "floor behind the wall is not visible";
  EXPECT_FLOAT_EQ(vm.value(front).s, 0.4f);
  const Vec3 c = f.gt.geometry().center_of(front);
  const double theta = std::atan2(c.y() - cam.y(), c.x() - cam.x());
  const double w = std::pow(std::cos(std::numbers::pi * theta / K.hfov_rad()), 2);
  EXPECT_NEAR(vm.value(front).r, w, 1e-6);
  // A second frame with another score: Eq. 7 on the same voxel.
  vm.update(0.9, dv, K, T, f.layer);
  EXPECT_NEAR(vm.value(front).s, (w * 0.4 + w * 0.9) / (2 * w), 1e-6);
  EXPECT_NEAR(vm.value(front).r, (w * w + w * w) / (2 * w), 1e-6);
  EXPECT_EQ(vm.value(behind).r, 0.0f);
  // Every updated voxel is traversable and in front of the wall.
  size_t n = 0;
  vm.cells().for_each([&](const VoxelIndex& v, const ValueCell& cell) {
    if (cell.r <= 0) return;
    ++n;
    EXPECT_TRUE(f.layer.is_traversable(v));
    EXPECT_LT(f.gt.geometry().center_of(v).x(), 2.0);
  });
  EXPECT_EQ(n, st.voxels_updated);
  // Looking the other way changes nothing here.
  const auto back = f.world.render_depth(K, camera_pose(cam, std::numbers::pi, 0.5), 10.0);
  vm.update(0.0, {back.data(), K.width, K.height}, K, camera_pose(cam, std::numbers::pi, 0.5), f.layer);
  EXPECT_NEAR(vm.value(front).s, 0.65, 1e-6);
  EXPECT_THROW(vm.update(1.5, dv, K, T, f.layer), InputError);
}

TEST(ValueMap, SteadyStateAllocatesNothing) {
  WalledFloor f;
  const CameraIntrinsics K = CameraIntrinsics::from_hfov(160, 120, 79.0);
  const Pose T = camera_pose({0, 0, 1.0}, 0.0, 0.5);
  const auto depth = f.world.render_depth(K, T, 10.0);
  const DepthImageView dv{depth.data(), K.width, K.height};
  ValueMap vm(ValueMapConfig{}, f.gt.geometry());
  vm.update(0.3, dv, K, T, f.layer);  // first view allocates the value blocks
  const size_t before = g_allocations.load();
  for (int i = 0; i < 5; ++i) vm.update(0.1 * i, dv, K, T, f.layer);
  EXPECT_EQ(g_allocations.load(), before);
  EXPECT_GT(vm.last_stats().voxels_updated, 100u);
}

TEST(ValueMap, UtilityIsNeighbourhoodMax) {
  WalledFloor f;
  const CameraIntrinsics K = CameraIntrinsics::from_hfov(160, 120, 79.0);
  ValueMapConfig cfg;
  cfg.neighbourhood_radius_m = 1.0;
  ValueMap vm(cfg, f.gt.geometry());
  const Pose T = camera_pose({0, 0, 1.0}, 0.0, 0.5);
  const auto depth = f.world.render_depth(K, T, 10.0);
  vm.update(0.2, {depth.data(), K.width, K.height}, K, T, f.layer);
  const VoxelIndex probe = f.gt.geometry().index_of(Vec3(1.2, 0.0, -0.01));
  EXPECT_NEAR(vm.utility(probe, f.layer), 0.2, 1e-6);
  const VoxelIndex hidden = f.gt.geometry().index_of(Vec3(4.0, 0.0, -0.01));
  EXPECT_EQ(vm.utility(hidden, f.layer), 0.0) << "nothing observed near the hidden floor";
  const VoxelIndex near_wall = f.gt.geometry().index_of(Vec3(2.4, 0.0, -0.01));
  // The floor within the wall's inflation is not traversable; observed floor
  // starts about 0.3 m before the wall, within 1 m of this hidden voxel.
  EXPECT_FALSE(vm.value(near_wall).r > 0);
  EXPECT_NEAR(vm.utility(near_wall, f.layer), 0.2, 1e-6) << "observed floor within 1 m across the wall";
}

}  // namespace
}  // namespace travexplorer
