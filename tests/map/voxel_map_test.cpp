#include "travexplorer/map/voxel_map.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <new>
#include <random>
#include <set>
#include <string>
#include <unordered_map>
#include <vector>

#if defined(__GLIBC__)
#include <malloc.h>
#endif

#include "travexplorer/sim/box_world.hpp"
#include "support/reference_voxel_map.hpp"

#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"  // malloc-backed replacement new
#endif

// Counts heap allocations so a test can prove the per-frame path allocates
// nothing in steady state.
namespace {
std::atomic<long> g_allocations{0};
}  // namespace
void* operator new(std::size_t n) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n) { return operator new(n); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }

namespace travexplorer {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr float kInfF = std::numeric_limits<float>::infinity();
constexpr float kNaNF = std::numeric_limits<float>::quiet_NaN();

using Snapshot = std::unordered_map<VoxelIndex, VoxelMap::Cell>;

Snapshot snapshot(const VoxelMap& map) {
  Snapshot s;
  map.cells().for_each([&](const VoxelIndex& v, VoxelMap::Cell c) {
    if (c != VoxelMap::kUnknown) s.emplace(v, c);
  });
  return s;
}

std::vector<VoxelIndex> sorted(std::vector<VoxelIndex> v) {
  std::sort(v.begin(), v.end());
  return v;
}

struct Frame {
  CameraIntrinsics K;
  Pose T;
  std::vector<float> depth;
  DepthImageView view() const { return {depth.data(), K.width, K.height}; }
};

Frame render(const sim::BoxWorld& world, const Pose& T, int w = 160, int h = 120) {
  Frame f;
  f.K = CameraIntrinsics::from_hfov(w, h, 79.0);
  f.T = T;
  f.depth = world.render_depth(f.K, T, 1000.0);  // only the open sky stays NaN
  return f;
}

// The point cloud integrate_depth builds, in its order (row-major, valid pixels).
std::vector<Vec3f> back_project(const Frame& f, const std::vector<float>& depth) {
  std::vector<Vec3f> pts;
  for (int v = 0; v < f.K.height; ++v)
    for (int u = 0; u < f.K.width; ++u) {
      const float z = depth[size_t(v) * f.K.width + u];
      if (std::isfinite(z) && z > 0.0f) pts.push_back(depth_point_world(f.T, f.K.ray(u, v), z));
    }
  return pts;
}

// Ground truth: the voxel containing each analytic surface point within max
// range, pushed a hair into the solid along the pixel ray (integrate_depth:
// 1e-4 m of z-depth; integrate_points: 1e-4 m), from exact ray casts against
// the boxes.
enum class Push { DepthZ, Euclidean };
std::set<VoxelIndex> surface_voxels(const sim::BoxWorld& world, const Frame& f, const GridGeometry& grid,
                                    double max_range_m, Push push = Push::DepthZ) {
  std::set<VoxelIndex> out;
  const Vec3 o = f.T.translation();
  for (int v = 0; v < f.K.height; ++v)
    for (int u = 0; u < f.K.width; ++u) {
      const double norm = f.K.ray(u, v).norm();
      const Vec3 d = f.T.linear() * (f.K.ray(u, v) / norm);
      const double t = world.raycast(o, d, 1e9);
      const double pushed = t + (push == Push::DepthZ ? 1e-4 * norm : 1e-4);
      if (std::isfinite(t) && t <= max_range_m) out.insert(grid.index_of(Vec3(o + d * pushed)));
    }
  return out;
}

std::set<VoxelIndex> occupied_set(const VoxelMap& map) {
  std::set<VoxelIndex> out;
  map.for_each_occupied([&](const VoxelIndex& v) { out.insert(v); });
  return out;
}

// True when the voxel's centre and 8 corners are all seen by the camera (2 px
// inside the image), within max range, and at least `margin_m` in front of the
// first surface along their own rays: the voxel is certainly observed free.
bool surely_free(const sim::BoxWorld& world, const Frame& f, const GridGeometry& grid, const VoxelIndex& vox,
                 double max_range_m, double margin_m) {
  const Vec3 o = f.T.translation();
  const Pose T_cw = f.T.inverse();
  const double r = grid.resolution_m();
  const Vec3 c = grid.center_of(vox);
  for (int k = 0; k < 9; ++k) {
    const Vec3 q = k == 8 ? c
                          : Vec3(c.x() + ((k & 1) ? 0.5 : -0.5) * r, c.y() + ((k & 2) ? 0.5 : -0.5) * r,
                                 c.z() + ((k & 4) ? 0.5 : -0.5) * r);
    const Vec3 qc = T_cw * q;
    if (qc.z() < 0.05) return false;
    const double u = f.K.fx * qc.x() / qc.z() + f.K.cx, v = f.K.fy * qc.y() / qc.z() + f.K.cy;
    if (u < 2 || v < 2 || u > f.K.width - 2 || v > f.K.height - 2) return false;
    const double dist = (q - o).norm();
    if (dist > max_range_m - 2 * r) return false;
    const double t = world.raycast(o, (q - o) / dist, 1e9);
    if (!std::isfinite(t) || !(t > dist + margin_m)) return false;  // the sky carves nothing
  }
  return true;
}

// ---------------------------------------------------------------------------

TEST(VoxelMapConfig, DefaultsAreValidAndFromApexNav) {
  const VoxelMapConfig c;
  EXPECT_FALSE(c.validate().has_value());
  EXPECT_DOUBLE_EQ(c.resolution_m, 0.05);
  EXPECT_DOUBLE_EQ(c.p_hit, 0.90);
  EXPECT_DOUBLE_EQ(c.p_miss, 0.48);
  EXPECT_DOUBLE_EQ(c.p_min, 0.10);
  EXPECT_DOUBLE_EQ(c.p_max, 0.98);
  EXPECT_DOUBLE_EQ(c.p_occupied, 0.80);
  EXPECT_DOUBLE_EQ(c.max_range_m, 5.0);
  EXPECT_NO_THROW(VoxelMap{c});
}

TEST(VoxelMapConfig, ValidateNamesTheBadField) {
  struct Case {
    void (*set)(VoxelMapConfig&);
    const char* field;
  };
  const Case cases[] = {
      {[](VoxelMapConfig& c) { c.resolution_m = 0.0; }, "VoxelMap.resolution_m"},
      {[](VoxelMapConfig& c) { c.resolution_m = -0.05; }, "VoxelMap.resolution_m"},
      {[](VoxelMapConfig& c) { c.resolution_m = kNaN; }, "VoxelMap.resolution_m"},
      {[](VoxelMapConfig& c) { c.p_hit = 0.5; }, "VoxelMap.p_hit"},
      {[](VoxelMapConfig& c) { c.p_hit = 0.3; }, "VoxelMap.p_hit"},
      {[](VoxelMapConfig& c) { c.p_hit = 1.0; }, "VoxelMap.p_hit"},
      {[](VoxelMapConfig& c) { c.p_miss = 0.5; }, "VoxelMap.p_miss"},
      {[](VoxelMapConfig& c) { c.p_miss = 0.0; }, "VoxelMap.p_miss"},
      {[](VoxelMapConfig& c) { c.p_min = 0.0; }, "VoxelMap.p_min"},
      {[](VoxelMapConfig& c) { c.p_min = 0.6; }, "VoxelMap.p_min"},
      {[](VoxelMapConfig& c) { c.p_max = 0.5; }, "VoxelMap.p_max"},
      {[](VoxelMapConfig& c) { c.p_max = 1.0; }, "VoxelMap.p_max"},
      {[](VoxelMapConfig& c) { c.p_occupied = 0.5; }, "VoxelMap.p_occupied"},
      {[](VoxelMapConfig& c) { c.p_occupied = 0.99; }, "VoxelMap.p_occupied"},
      {[](VoxelMapConfig& c) { c.max_range_m = 0.0; }, "VoxelMap.max_range_m"},
      {[](VoxelMapConfig& c) { c.max_range_m = -1.0; }, "VoxelMap.max_range_m"},
      {[](VoxelMapConfig& c) { c.max_range_m = std::numeric_limits<double>::infinity(); }, "VoxelMap.max_range_m"},
      {[](VoxelMapConfig& c) { c.max_range_m = 60.0; }, "VoxelMap.max_range_m"},
      {[](VoxelMapConfig& c) { c.min_range_m = -0.1; }, "VoxelMap.min_range_m"},
      {[](VoxelMapConfig& c) { c.min_range_m = 5.0; }, "VoxelMap.min_range_m"},
  };
  for (const Case& k : cases) {
    VoxelMapConfig c;
    k.set(c);
    const Validation issue = c.validate();
    ASSERT_TRUE(issue.has_value()) << k.field;
    EXPECT_EQ(issue->field, k.field);
    EXPECT_NE(issue->what().find(k.field), std::string::npos);
    try {
      VoxelMap map(c);
      ADD_FAILURE() << "constructor accepted a bad " << k.field;
    } catch (const ConfigError& e) {
      EXPECT_EQ(e.field(), k.field);
    }
  }
}

TEST(VoxelMap, FloorTopAtZeroLandsInVoxelMinusOne) {
  sim::BoxWorld world;
  world.add({-10, -10, -0.2}, {10, 10, 0}, "floor");
  VoxelMap map;
  for (double pitch : {0.4, 0.9, 1.5707963267948966}) {
    const Frame f = render(world, camera_pose({0.3, -0.2, 0.88}, 0.7, pitch));
    map.integrate_depth(f.view(), f.K, f.T);
    const std::set<VoxelIndex> expected = surface_voxels(world, f, map.geometry(), 5.0);
    ASSERT_FALSE(expected.empty());
    for (const VoxelIndex& v : expected) {
      EXPECT_EQ(v.z, -1);
      EXPECT_TRUE(map.is_occupied(v)) << v.x << "," << v.y << "," << v.z;
    }
  }
  map.for_each_occupied([](const VoxelIndex& v) { EXPECT_EQ(v.z, -1); });
}

TEST(VoxelMap, DepthOfBoxWorldMarksExactlyTheSurfaceVoxelsAndFreeSpaceInFront) {
  const sim::BoxWorld world = sim::room_with_table();
  const GridGeometry grid(0.05);
  std::vector<VoxelIndex> solid = world.rasterize(grid);
  const std::set<VoxelIndex> solid_set(solid.begin(), solid.end());
  const Pose poses[] = {camera_pose({-1.5, -1.0, 0.88}, 0.3, 0.3), camera_pose({-2.0, 1.8, 0.88}, -0.6, 0.5),
                        camera_pose({2.2, -2.2, 0.60}, 2.3, 0.2)};
  std::mt19937 rng(11);
  for (const Pose& T : poses) {
    VoxelMap map;
    const Frame f = render(world, T);
    map.integrate_depth(f.view(), f.K, f.T);
    // Occupied: exactly the voxels holding an analytic surface point in range.
    const std::set<VoxelIndex> expected = surface_voxels(world, f, grid, 5.0);
    EXPECT_EQ(occupied_set(map), expected);
    // The push lands inside the solid (so the voxel is a solid voxel) except for
    // rays hitting within 1e-4 m of a box edge, where it leaves the box.
    std::set<VoxelIndex> pushed_inside;
    for (int v = 0; v < f.K.height; ++v)
      for (int u = 0; u < f.K.width; ++u) {
        const Vec3 d = f.T.linear() * f.K.ray(u, v).normalized();
        const double t = world.raycast(f.T.translation(), d, 1e9);
        const Vec3 p = f.T.translation() + d * (t + 1e-4);
        if (std::isfinite(t) && t <= 5.0 && world.inside(p)) pushed_inside.insert(grid.index_of(p));
      }
    for (const VoxelIndex& v : pushed_inside)
      EXPECT_TRUE(solid_set.count(v)) << "surface voxel not in a solid: " << v.x << "," << v.y << "," << v.z;
    EXPECT_GE(pushed_inside.size(), expected.size() * 99 / 100);
    // Free: never inside a solid...
    size_t free_count = 0;
    map.cells().for_each([&](const VoxelIndex& v, VoxelMap::Cell c) {
      if (c == VoxelMap::kUnknown || c >= map.cell_occupied()) return;
      ++free_count;
      EXPECT_FALSE(solid_set.count(v)) << "free voxel inside a solid at " << v.x << "," << v.y << "," << v.z;
    });
    EXPECT_GT(free_count, 10000u);
    // ... and every voxel certainly between the camera and the surface is free.
    const VoxelIndex o = grid.index_of(Vec3(f.T.translation()));
    std::uniform_int_distribution<int> d(-100, 100);
    size_t checked = 0;
    for (int i = 0; i < 60000; ++i) {
      const VoxelIndex v{o.x + d(rng), o.y + d(rng), o.z + d(rng) / 2};
      if (!surely_free(world, f, grid, v, 5.0, 0.1)) continue;
      ++checked;
      EXPECT_EQ(map.state(v), VoxelState::Free) << v.x << "," << v.y << "," << v.z;
    }
    EXPECT_GT(checked, 1000u);
    // Voxels seen through nothing (unknown) stay unknown: nothing behind walls.
    map.cells().for_each([&](const VoxelIndex& v, VoxelMap::Cell c) {
      if (c == VoxelMap::kUnknown) return;
      EXPECT_LE((grid.center_of(v) - f.T.translation()).norm(), 5.0 + 0.1);
    });
  }
}

TEST(VoxelMap, IntegratePointsMarksExactlyTheSurfaceVoxelsOfACloud) {
  const sim::BoxWorld world = sim::room_with_table();
  const GridGeometry grid(0.05);
  for (const Pose& T : {camera_pose({-1.5, -1.0, 0.88}, 0.3, 0.3), camera_pose({2.2, -2.2, 0.60}, 2.3, 0.2)}) {
    const Frame f = render(world, T);
    VoxelMap map;
    const std::vector<Vec3f> cloud = back_project(f, f.depth);
    map.integrate_points(cloud, f.T.translation());
    EXPECT_EQ(occupied_set(map), surface_voxels(world, f, grid, 5.0, Push::Euclidean));
    size_t in_range = 0;
    for (const Vec3f& p : cloud) in_range += (p.cast<double>() - f.T.translation()).norm() <= 5.0;
    EXPECT_EQ(map.last_points_world().size(), in_range);
    EXPECT_GE(map.last_stats().rays_cast, map.last_stats().unique_hit_voxels);  // + clipped ends
    // No voxel entirely inside a solid is free (rays may cross voxels that are
    // only partly solid, like the 0.70-0.75 m layer of the 0.71-0.75 m top).
    size_t fully_solid = 0;
    for (const VoxelIndex& v : world.rasterize(grid)) {
      const Vec3 lo = grid.center_of(v) - Vec3::Constant(0.025), hi = grid.center_of(v) + Vec3::Constant(0.025);
      bool inside = false;
      for (const sim::Box& b : world.boxes)
        inside |= (lo.array() >= b.min.array() - 1e-9).all() && (hi.array() <= b.max.array() + 1e-9).all();
      if (!inside) continue;
      ++fully_solid;
      EXPECT_NE(map.state(v), VoxelState::Free) << v.x << "," << v.y << "," << v.z;
    }
    EXPECT_GT(fully_solid, 10000u);
  }
}

// Slow, obviously-correct integrate_depth into an empty map, from the list of
// valid pixels only: hits at the voxel of each pushed point in range; misses
// at every voxel of the +-max-range cube (no culling) whose centre projects
// into a listed pixel, in front of its depth.
struct ValidPixel {
  int u, v;
  float depth_m;
};
Snapshot reference_integrate_depth(const std::vector<ValidPixel>& pixels, const CameraIntrinsics& K, const Pose& T,
                                   const VoxelMap& like) {
  const VoxelMapConfig& cfg = like.config();
  const GridGeometry& grid = like.geometry();
  const Vec3 o = T.translation();
  Snapshot out;
  std::unordered_map<int64_t, float> depth_of;
  for (const ValidPixel& p : pixels) {
    depth_of[int64_t(p.v) * K.width + p.u] = p.depth_m;
    const Vec3 ray = K.ray(p.u, p.v);
    const double z = p.depth_m;
    if (z * z * (ray.x() * ray.x() + (ray.y() * ray.y() + 1.0)) > cfg.max_range_m * cfg.max_range_m) continue;
    out[grid.index_of(depth_ray_point_world(T, ray, z + 1e-4))] = like.cell_hit();
  }
  const DepthFreeSpaceRule rule(K, T, cfg.min_range_m, cfg.max_range_m);
  const VoxelIndex c = grid.index_of(o);
  const int n = grid.voxels_for(cfg.max_range_m) + 1;
  for (int z = c.z - n; z <= c.z + n; ++z)
    for (int y = c.y - n; y <= c.y + n; ++y)
      for (int x = c.x - n; x <= c.x + n; ++x) {
        const VoxelIndex v{x, y, z};
        int pu = 0, pv = 0;
        double zc = 0.0;
        if (!rule.project(grid.center_of(v), pu, pv, zc)) continue;
        auto it = depth_of.find(int64_t(pv) * K.width + pu);
        if (it == depth_of.end() || !(zc < double(it->second))) continue;
        out.emplace(v, like.cell_miss());  // a hit stays a hit
      }
  return out;
}

std::vector<ValidPixel> valid_pixels(const Frame& f, const std::vector<float>& depth) {
  std::vector<ValidPixel> out;
  for (int v = 0; v < f.K.height; ++v)
    for (int u = 0; u < f.K.width; ++u) {
      const float d = depth[size_t(v) * f.K.width + u];
      if (std::isfinite(d) && d > 0.0f) out.push_back({u, v, d});
    }
  return out;
}

TEST(VoxelMap, IntegrateDepthMatchesABruteForceReference) {
  const sim::BoxWorld world = sim::multi_room();
  const Pose poses[] = {camera_pose({6.0, 2.0, 0.88}, 1.5707963, 0.0), camera_pose({2.0, 4.0, 0.88}, 0.3, 0.6),
                        camera_pose({10.0, 8.0, 1.5}, -2.4, -0.4), camera_pose({6.0, 5.0, 0.88}, 0.0, 1.5707963)};
  for (const Pose& T : poses) {
    const Frame f = render(world, T, 128, 96);
    VoxelMap map;
    map.integrate_depth(f.view(), f.K, f.T);
    const Snapshot expected = reference_integrate_depth(valid_pixels(f, f.depth), f.K, f.T, map);
    EXPECT_GT(expected.size(), 1000u);
    EXPECT_EQ(snapshot(map), expected);
  }
}

// The fast integrate_depth against testing::ReferenceDepthIntegrator (the
// previous implementation): after every frame of a sequence, the blocks in
// allocation order with their cells, the three change lists in order, the
// updated AABB, the point cloud (bitwise) and the hit counters are identical.
void expect_same_as_reference(const VoxelMap& map, const testing::ReferenceDepthIntegrator& ref,
                              const OccupancyUpdate& got, const OccupancyUpdate& want, const std::string& where) {
  ASSERT_EQ(got.became_occupied, want.became_occupied) << where;
  ASSERT_EQ(got.became_unoccupied, want.became_unoccupied) << where;
  ASSERT_EQ(got.became_free, want.became_free) << where;
  ASSERT_EQ(got.updated.min, want.updated.min) << where;
  ASSERT_EQ(got.updated.max, want.updated.max) << where;
  const auto& a = map.cells().blocks();
  const auto& b = ref.cells().blocks();
  ASSERT_EQ(a.size(), b.size()) << where;
  for (size_t i = 0; i < a.size(); ++i) {
    ASSERT_EQ(a[i]->index, b[i]->index) << where << ", block " << i;
    ASSERT_TRUE(a[i]->data == b[i]->data) << where << ", block " << i;
  }
  const std::span<const Vec3f> pa = map.last_points_world();
  const std::vector<Vec3f>& pb = ref.last_points_world();
  ASSERT_EQ(pa.size(), pb.size()) << where;
  ASSERT_EQ(std::memcmp(pa.data(), pb.data(), pa.size_bytes()), 0) << where;
  const IntegrationStats &sa = map.last_stats(), &sb = ref.last_stats();
  EXPECT_EQ(sa.valid_points, sb.valid_points) << where;
  EXPECT_EQ(sa.hit_points, sb.hit_points) << where;
  EXPECT_EQ(sa.clipped_points, sb.clipped_points) << where;
  EXPECT_EQ(sa.unique_hit_voxels, sb.unique_hit_voxels) << where;
}

TEST(VoxelMap, IntegrateDepthEqualsTheReferenceOnRealisticSequences) {
  // Camera walks and turns through each world, depth NaN beyond 5 m (as
  // RgbdCamera renders it) or up to 1000 m (clipped rays), frames revisit
  // voxels so that cells clamp and flip between states.
  struct Case {
    sim::BoxWorld world;
    Vec3 start, step;
    double max_render_m;
  };
  const Case cases[] = {{sim::multi_room(), {6.0, 1.5, 0.88}, {0.0, 0.3, 0.0}, 5.0},
                        {sim::multi_room(), {1.0, 1.0, 0.6}, {0.35, 0.3, 0.0}, 1000.0},
                        {sim::two_floor_balcony(), {0.5, 0.5, 0.88}, {0.1, 0.12, 0.05}, 5.0},
                        {sim::u_stair(10), {-1.0, -1.0, 1.2}, {0.15, 0.1, 0.02}, 1000.0}};
  int case_no = 0;
  size_t blocks_free = 0, blocks_split = 0;
  for (const Case& c : cases) {
    VoxelMap map;
    testing::ReferenceDepthIntegrator ref(map);
    const CameraIntrinsics K = CameraIntrinsics::from_hfov(320, 240, 79.0);
    for (int i = 0; i < 40; ++i) {
      const Pose T = camera_pose(c.start + c.step * double(i), 0.37 * i, (i % 3 == 0) ? 0.0 : 0.2 * (i % 3));
      const std::vector<float> depth = c.world.render_depth(K, T, c.max_render_m);
      const DepthImageView view{depth.data(), K.width, K.height};
      const OccupancyUpdate& got = map.integrate_depth(view, K, T);
      const OccupancyUpdate& want = ref.integrate_depth(view, K, T);
      expect_same_as_reference(map, ref, got, want, "case " + std::to_string(case_no) + ", frame " + std::to_string(i));
      if (::testing::Test::HasFatalFailure()) return;
      blocks_free += map.last_stats().blocks_free;
      blocks_split += map.last_stats().blocks_tested;
    }
    EXPECT_GT(map.num_known(), 20000u);
    ++case_no;
  }
  // Both block paths ran: whole blocks found free, and blocks split into octants.
  EXPECT_GT(blocks_free, 100u);
  EXPECT_GT(blocks_split, 1000u);
}

TEST(VoxelMap, IntegrateDepthEqualsTheReferenceOnRandomPosesAndImages) {
  // Arbitrary orientations (roll included), cameras of several sizes and
  // centres, maps of several resolutions and ranges, and images with NaN,
  // inf, zero and negative pixels sprinkled in or whole invalid patches.
  std::mt19937 rng(2212);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const sim::BoxWorld world = sim::multi_room();
  size_t known = 0;
  for (int trial = 0; trial < 60; ++trial) {
    VoxelMapConfig cfg;
    cfg.resolution_m = trial % 3 == 0 ? 0.1 : (trial % 3 == 1 ? 0.05 : 0.037);
    cfg.max_range_m = 2.0 + 4.0 * unit(rng);
    cfg.min_range_m = trial % 4 == 0 ? 0.4 * unit(rng) : 0.0;
    VoxelMap map(cfg);
    testing::ReferenceDepthIntegrator ref(map);
    const int w = 64 + int(unit(rng) * 200), h = 48 + int(unit(rng) * 150);
    CameraIntrinsics K = CameraIntrinsics::from_hfov(w, h, 50.0 + 60.0 * unit(rng));
    K.cx += (unit(rng) - 0.5) * 0.2 * w;
    K.cy += (unit(rng) - 0.5) * 0.2 * h;
    for (int frame = 0; frame < 4; ++frame) {
      Pose T = Pose::Identity();
      T.translation() = Vec3(0.5 + 11.0 * unit(rng), 0.5 + 9.0 * unit(rng), 0.1 + 2.0 * unit(rng));
      const Eigen::Quaterniond q(unit(rng) - 0.5, unit(rng) - 0.5, unit(rng) - 0.5, unit(rng) - 0.5);
      T.linear() = q.normalized().toRotationMatrix();
      std::vector<float> depth = world.render_depth(K, T, unit(rng) < 0.5 ? 1000.0 : 0.8 * cfg.max_range_m);
      const float specials[] = {kNaNF, kInfF, 0.0f, -1.0f};
      for (float& d : depth)
        if (unit(rng) < 0.03) d = specials[int(unit(rng) * 4) & 3];
      const int pu = int(unit(rng) * w), pv = int(unit(rng) * h);
      for (int v = pv; v < std::min(h, pv + h / 4); ++v)
        for (int u = pu; u < std::min(w, pu + w / 4); ++u) depth[size_t(v) * size_t(w) + size_t(u)] = kNaNF;
      const DepthImageView view{depth.data(), K.width, K.height};
      const OccupancyUpdate& got = map.integrate_depth(view, K, T);
      const OccupancyUpdate& want = ref.integrate_depth(view, K, T);
      expect_same_as_reference(map, ref, got, want,
                               "trial " + std::to_string(trial) + ", frame " + std::to_string(frame));
      if (::testing::Test::HasFatalFailure()) return;
    }
    known += map.num_known();
  }
  EXPECT_GT(known, 100000u);
}

TEST(VoxelMap, BadDepthPixelsChangeNothing) {
  const sim::BoxWorld world = sim::multi_room();
  const Frame f = render(world, camera_pose({6.0, 2.0, 0.88}, 1.5707963, 0.2), 128, 96);
  std::vector<float> bad = f.depth;
  std::vector<ValidPixel> kept;  // the image without the bad pixels
  const float bad_values[] = {kNaNF, kInfF, -kInfF, 0.0f, -0.0f, -1.5f, -1e-30f};
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> coin(0.0, 1.0);
  size_t n_bad = 0;
  for (int v = 0; v < f.K.height; ++v)
    for (int u = 0; u < f.K.width; ++u) {
      float& d = bad[size_t(v) * f.K.width + u];
      if (coin(rng) < 0.3) {
        d = bad_values[n_bad++ % std::size(bad_values)];
      } else if (std::isfinite(d)) {
        kept.push_back({u, v, d});
      }
    }
  ASSERT_GT(n_bad, 1000u);
  VoxelMap with_bad;
  with_bad.integrate_depth({bad.data(), f.K.width, f.K.height}, f.K, f.T);
  EXPECT_EQ(snapshot(with_bad), reference_integrate_depth(kept, f.K, f.T, with_bad));
  // The points of the last call are exactly the kept pixels' points within range.
  std::vector<Vec3f> in_range;
  for (const ValidPixel& p : kept) {
    const Vec3f q = depth_point_world(f.T, f.K.ray(p.u, p.v), p.depth_m);
    if ((q.cast<double>() - f.T.translation()).norm() <= 5.0) in_range.push_back(q);
  }
  ASSERT_EQ(with_bad.last_points_world().size(), in_range.size());
  for (size_t i = 0; i < in_range.size(); ++i) ASSERT_EQ(with_bad.last_points_world()[i], in_range[i]);
  // An image of nothing but bad pixels changes nothing at all.
  std::vector<float> all_bad(f.depth.size());
  for (size_t i = 0; i < all_bad.size(); ++i) all_bad[i] = bad_values[i % std::size(bad_values)];
  const Snapshot before = snapshot(with_bad);
  const OccupancyUpdate& up = with_bad.integrate_depth({all_bad.data(), f.K.width, f.K.height}, f.K, f.T);
  EXPECT_TRUE(up.empty());
  EXPECT_TRUE(up.updated.empty());
  EXPECT_EQ(snapshot(with_bad), before);
  EXPECT_TRUE(with_bad.last_points_world().empty());
}

TEST(VoxelMap, InvalidPoseOrImageIsRejectedAndTheMapUnchanged) {
  const sim::BoxWorld world = sim::room_with_table();
  const Frame f = render(world, camera_pose({-1.5, -1.0, 0.88}, 0.3, 0.3));
  VoxelMap map;
  map.integrate_depth(f.view(), f.K, f.T);
  const Snapshot before = snapshot(map);
  const size_t points_before = map.last_points_world().size();

  Pose nan_pose = f.T;
  nan_pose.translation().x() = kNaN;
  EXPECT_THROW(map.integrate_depth(f.view(), f.K, nan_pose), InputError);
  Pose nan_rot = f.T;
  nan_rot.linear()(1, 2) = kNaN;
  EXPECT_THROW(map.integrate_depth(f.view(), f.K, nan_rot), InputError);
  Pose scaled = f.T;
  scaled.linear() *= 1.5;  // not rigid
  EXPECT_THROW(map.integrate_depth(f.view(), f.K, scaled), InputError);
  EXPECT_THROW(map.integrate_depth({f.depth.data(), f.K.width - 1, f.K.height}, f.K, f.T), InputError);
  EXPECT_THROW(map.integrate_depth({nullptr, f.K.width, f.K.height}, f.K, f.T), InputError);
  CameraIntrinsics bad_k = f.K;
  bad_k.fx = kNaN;
  EXPECT_THROW(map.integrate_depth(f.view(), bad_k, f.T), InputError);
  const std::vector<Vec3f> pts = {Vec3f(1, 1, 1)};
  EXPECT_THROW(map.integrate_points(pts, Vec3(kNaN, 0, 0)), InputError);
  EXPECT_THROW(map.integrate_points(pts, Vec3(1e9, 0, 0)), InputError);

  EXPECT_EQ(snapshot(map), before);
  EXPECT_EQ(map.last_points_world().size(), points_before);
}

TEST(VoxelMap, ChangeSetsMatchAWholeMapDiffOnRandomIntegrations) {
  const sim::BoxWorld world = sim::room_with_table();
  VoxelMap map;
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> ux(-2.2, 2.2), uz(0.3, 1.5), yaw(-3.14, 3.14), pitch(-0.2, 0.9);
  std::uniform_real_distribution<float> local(-1.0f, 1.0f);
  std::uniform_int_distribution<int> kind(0, 5), idx(-30, 30);
  size_t seen_occ = 0, seen_unocc = 0, seen_free = 0;
  for (int iter = 0; iter < 60; ++iter) {
    const VoxelMap before = map.clone();
    const OccupancyUpdate* up = nullptr;
    const int k = kind(rng);
    if (k <= 1) {
      const Frame f = render(world, camera_pose({ux(rng), ux(rng), uz(rng)}, yaw(rng), pitch(rng)), 64, 48);
      up = &map.integrate_depth(f.view(), f.K, f.T);
    } else if (k == 2) {
      // A cloud around a random centre: voxels get hit, then later carved.
      const Vec3 origin(ux(rng) * 0.3, ux(rng) * 0.3, 0.5);
      const Vec3f centre(float(ux(rng)), float(ux(rng)), float(uz(rng)));
      std::vector<Vec3f> pts;
      for (int i = 0; i < 300; ++i) pts.push_back(centre + Vec3f(local(rng), local(rng), local(rng)));
      for (int i = 0; i < 20; ++i) pts.push_back(Vec3f(float(ux(rng) * 4), float(ux(rng) * 4), 0.5f));  // > 5 m
      up = &map.integrate_points(pts, origin);
    } else if (k == 3) {
      std::vector<VoxelIndex> vs;
      for (int i = 0; i < 200; ++i) vs.push_back({idx(rng), idx(rng), idx(rng) / 3});
      up = &map.mark_occupied(vs);
    } else if (k == 4) {
      std::vector<VoxelIndex> vs;
      for (int i = 0; i < 200; ++i) vs.push_back({idx(rng), idx(rng), idx(rng) / 3});
      map.for_each_occupied([&](const VoxelIndex& v) {
        if (vs.size() < 400) vs.push_back(v);
      });
      up = &map.mark_free(vs);
    } else {
      IndexBox box;
      box.extend(VoxelIndex{idx(rng), idx(rng), idx(rng) / 3});
      box.extend(VoxelIndex{idx(rng) / 3, idx(rng) / 3, idx(rng) / 6});
      up = &map.set_log_odds(box, float(local(rng) * 5.0f));
    }
    std::vector<VoxelIndex> occ, unocc, fr;
    IndexBox changed;
    size_t known_before = before.num_known();
    map.cells().for_each([&](const VoxelIndex& v, VoxelMap::Cell c) {
      if (c == VoxelMap::kUnknown) return;
      const VoxelMap::Cell c0 = before.cells().get(v);
      if (c0 != c) changed.extend(v);
      const VoxelState s0 = before.state(v), s1 = map.state(v);
      if (s1 == VoxelState::Occupied && s0 != VoxelState::Occupied) occ.push_back(v);
      if (s1 == VoxelState::Free && s0 == VoxelState::Occupied) unocc.push_back(v);
      if (s1 == VoxelState::Free && s0 == VoxelState::Unknown) fr.push_back(v);
      if (c0 != VoxelMap::kUnknown) --known_before;
    });
    ASSERT_EQ(known_before, 0u) << "a known voxel became unknown";
    ASSERT_EQ(sorted(up->became_occupied), sorted(occ)) << "iteration " << iter << " kind " << k;
    ASSERT_EQ(sorted(up->became_unoccupied), sorted(unocc)) << "iteration " << iter << " kind " << k;
    ASSERT_EQ(sorted(up->became_free), sorted(fr)) << "iteration " << iter << " kind " << k;
    ASSERT_EQ(up->updated.empty(), changed.empty());
    if (!changed.empty()) {
      ASSERT_EQ(up->updated.min, changed.min);
      ASSERT_EQ(up->updated.max, changed.max);
    }
    seen_occ += occ.size();
    seen_unocc += unocc.size();
    seen_free += fr.size();
  }
  EXPECT_GT(seen_occ, 0u);
  EXPECT_GT(seen_unocc, 0u);
  EXPECT_GT(seen_free, 0u);
}

TEST(VoxelMap, EachVoxelGetsOneUpdatePerIntegrationAndHitsWin) {
  VoxelMap map;
  const Vec3 o(0.025, 0.025, 0.025);  // centre of voxel (0,0,0)
  // 50 points in voxel (20,0,0), one point far behind it on the same ray, and
  // a second ray through the same free voxels.
  std::vector<Vec3f> pts;
  for (int i = 0; i < 50; ++i) pts.push_back(Vec3f(1.01f + 0.0007f * float(i), 0.026f, 0.024f));
  pts.push_back(Vec3f(2.025f, 0.025f, 0.025f));
  pts.push_back(Vec3f(3.025f, 0.025f, 0.025f));
  map.integrate_points(pts, o);
  const float l_hit = float(map.cell_hit()) / VoxelMap::kScale;
  const float l_miss = float(map.cell_miss()) / VoxelMap::kScale;
  EXPECT_FLOAT_EQ(map.log_odds({20, 0, 0}), l_hit);  // hit once, although crossed by two rays
  EXPECT_FLOAT_EQ(map.log_odds({40, 0, 0}), l_hit);  // hit and crossed by the 3 m ray
  EXPECT_FLOAT_EQ(map.log_odds({60, 0, 0}), l_hit);
  for (int i = 0; i < 60; ++i)
    if (i != 20 && i != 40) {
      EXPECT_FLOAT_EQ(map.log_odds({i, 0, 0}), l_miss) << i;
    }
  EXPECT_EQ(map.num_occupied(), 3u);
  EXPECT_EQ(map.last_stats().unique_hit_voxels, 3u);
  EXPECT_EQ(map.last_stats().rays_cast, 3u);

  // On a random scene: after one frame every known voxel changed by exactly one
  // hit or one miss.
  const sim::BoxWorld world = sim::multi_room();
  VoxelMap fresh;
  const Frame f = render(world, camera_pose({6.0, 2.0, 0.88}, 1.2, 0.3));
  fresh.integrate_depth(f.view(), f.K, f.T);
  size_t n = 0;
  fresh.cells().for_each([&](const VoxelIndex&, VoxelMap::Cell c) {
    if (c == VoxelMap::kUnknown) return;
    ++n;
    EXPECT_TRUE(c == fresh.cell_hit() || c == fresh.cell_miss()) << c;
  });
  EXPECT_GT(n, 1000u);
  // A second frame from elsewhere changes each voxel by one step at most.
  const Snapshot before = snapshot(fresh);
  const Frame g = render(world, camera_pose({6.5, 3.0, 0.88}, 2.0, 0.2));
  fresh.integrate_depth(g.view(), g.K, g.T);
  for (const auto& [v, c] : snapshot(fresh)) {
    auto it = before.find(v);
    const int c0 = it == before.end() ? 0 : it->second;
    const int hit = std::min(c0 + fresh.cell_hit(), int(fresh.cell_max()));
    const int miss = std::max(c0 + fresh.cell_miss(), int(fresh.cell_min()));
    EXPECT_TRUE(c == c0 || c == hit || c == miss) << c0 << " -> " << c;
  }
}

TEST(VoxelMap, ClampsAtPminAndPmax) {
  VoxelMap map;
  const Vec3 o(0.025, 0.025, 0.025);
  const std::vector<Vec3f> pts = {Vec3f(1.025f, 0.025f, 0.025f)};
  for (int i = 0; i < 200; ++i) map.integrate_points(pts, o);
  EXPECT_NEAR(map.log_odds({20, 0, 0}), std::log(0.98 / 0.02), 1e-3);
  EXPECT_NEAR(map.log_odds({5, 0, 0}), std::log(0.10 / 0.90), 1e-3);
  EXPECT_EQ(map.log_odds({20, 0, 0}), float(map.cell_max()) / VoxelMap::kScale);
  EXPECT_EQ(map.log_odds({5, 0, 0}), float(map.cell_min()) / VoxelMap::kScale);
  // Once clamped nothing changes, and nothing is reported.
  const OccupancyUpdate& up = map.integrate_points(pts, o);
  EXPECT_TRUE(up.empty());
  EXPECT_TRUE(up.updated.empty());
  // mark_occupied / mark_free / set_log_odds clamp too.
  const std::vector<VoxelIndex> v = {{100, 100, 100}};
  map.mark_occupied(v);
  EXPECT_EQ(map.cells().get(v[0]), map.cell_max());
  map.mark_free(v);
  EXPECT_EQ(map.cells().get(v[0]), map.cell_min());
  IndexBox box;
  box.extend(VoxelIndex{-3, -3, -3});
  box.extend(VoxelIndex{9, 4, 0});
  map.set_log_odds(box, 100.0f);
  box.for_each([&](const VoxelIndex& w) { EXPECT_EQ(map.cells().get(w), map.cell_max()); });
  map.set_log_odds(box, -100.0f);
  box.for_each([&](const VoxelIndex& w) { EXPECT_EQ(map.cells().get(w), map.cell_min()); });
  map.set_log_odds(box, 0.5f);
  box.for_each([&](const VoxelIndex& w) { EXPECT_FLOAT_EQ(map.log_odds(w), 0.5f); });
}

TEST(VoxelMap, DepthBeyondMaxRangeCarvesFreeSpaceToMaxRangeWithoutAHit) {
  VoxelMap map;
  const Vec3 o(0.025, 0.025, 0.025);
  const std::vector<Vec3f> pts = {Vec3f(8.025f, 0.025f, 0.025f)};
  map.integrate_points(pts, o);
  EXPECT_EQ(map.num_occupied(), 0u);
  EXPECT_TRUE(map.last_points_world().empty());
  for (int i = 0; i <= 100; ++i) EXPECT_EQ(map.state({i, 0, 0}), VoxelState::Free) << i;  // to 5.025 m
  for (int i = 101; i <= 170; ++i) EXPECT_EQ(map.state({i, 0, 0}), VoxelState::Unknown) << i;
  EXPECT_EQ(map.num_known(), 101u);

  // Through integrate_depth: a wall 7 m ahead gives free space only, and a
  // wall 4 m ahead gives hits.
  for (double wall_x : {7.0, 4.0}) {
    sim::BoxWorld world;
    world.add({wall_x, -20, -20}, {wall_x + 0.5, 20, 20}, "wall");
    const Frame f = render(world, camera_pose({0.0, 0.0, 0.0}, 0.0, 0.0), 40, 30);
    VoxelMap m;
    m.integrate_depth(f.view(), f.K, f.T);
    if (wall_x > 5.0) {
      EXPECT_EQ(m.num_occupied(), 0u);
      EXPECT_GT(m.num_known(), 1000u);
      EXPECT_EQ(m.last_stats().clipped_points, size_t(40 * 30));
      m.for_each_known([&](const VoxelIndex& v, float) { EXPECT_LE((m.geometry().center_of(v)).norm(), 5.0 + 0.05); });
    } else {
      EXPECT_EQ(occupied_set(m), surface_voxels(world, f, m.geometry(), 5.0));
      m.for_each_occupied([](const VoxelIndex& v) { EXPECT_EQ(v.x, 80); });  // solid behind x = 4
    }
  }
}

TEST(VoxelMap, LastPointsWorldHoldsTheValidHitsOfTheLastCall) {
  const sim::BoxWorld world = sim::multi_room();
  const Frame f = render(world, camera_pose({6.0, 2.0, 0.88}, 1.5707963, 0.0));
  VoxelMap map;
  map.integrate_depth(f.view(), f.K, f.T);
  std::vector<Vec3f> expected;
  for (const Vec3f& p : back_project(f, f.depth))
    if ((p.cast<double>() - f.T.translation()).norm() <= 5.0) expected.push_back(p);
  ASSERT_EQ(map.last_points_world().size(), expected.size());
  EXPECT_LT(expected.size(), back_project(f, f.depth).size());  // some beyond range
  for (size_t i = 0; i < expected.size(); ++i) ASSERT_EQ(map.last_points_world()[i], expected[i]);
  EXPECT_EQ(map.last_stats().hit_points, expected.size());
  const std::vector<Vec3f> two = {Vec3f(6.5f, 3.0f, 0.5f), Vec3f(6.0f, 9.9f, 0.5f)};
  map.integrate_points(two, f.T.translation());
  ASSERT_EQ(map.last_points_world().size(), 1u);
  EXPECT_EQ(map.last_points_world()[0], two[0]);
}

TEST(VoxelMap, IntegrateDepthAllocatesNothingInSteadyState) {
  const sim::BoxWorld world = sim::multi_room();
  const Frame a = render(world, camera_pose({6.0, 2.0, 0.88}, 1.5707963, 0.0), 320, 240);
  const Frame b = render(world, camera_pose({6.2, 2.5, 0.88}, 1.2, 0.3), 320, 240);
  VoxelMap map;
  map.integrate_depth(a.view(), a.K, a.T);
  map.integrate_depth(b.view(), b.K, b.T);
  map.integrate_depth(a.view(), a.K, a.T);
  const long before = g_allocations.load();
  map.integrate_depth(b.view(), b.K, b.T);
  map.integrate_depth(a.view(), a.K, a.T);
  const long after = g_allocations.load();
  EXPECT_EQ(after - before, 0);
  EXPECT_GT(map.last_stats().unique_hit_voxels, 1000u);
}

#if defined(__GLIBC__) && (__GLIBC__ > 2 || (__GLIBC__ == 2 && __GLIBC_MINOR__ >= 33))
TEST(VoxelMap, MemoryBytesMatchesTheHeapItUses) {
#if defined(__SANITIZE_ADDRESS__)
  GTEST_SKIP() << "AddressSanitizer replaces malloc, so glibc's mallinfo2 does not see the heap";
#endif
  const sim::BoxWorld world = sim::multi_room();
  const Frame a = render(world, camera_pose({6.0, 2.0, 0.88}, 1.5707963, 0.0), 320, 240);
  const Frame b = render(world, camera_pose({2.0, 4.0, 0.88}, 0.3, 0.3), 320, 240);
  // In-use heap bytes: small chunks (uordblks) plus mmap-served large ones (hblkhd).
  auto heap_in_use = [] {
    const struct mallinfo2 m = mallinfo2();
    return size_t(m.uordblks + m.hblkhd);
  };
  const size_t heap_before = heap_in_use();
  {
    VoxelMap map;
    map.integrate_depth(a.view(), a.K, a.T);
    map.integrate_depth(b.view(), b.K, b.T);
    const size_t heap_used = heap_in_use() - heap_before;
    const double ratio = double(map.memory_bytes()) / double(heap_used);
    EXPECT_NEAR(ratio, 1.0, 0.02) << map.memory_bytes() << " reported, " << heap_used << " on the heap";
    EXPECT_LT(map.occupancy_bytes(), map.memory_bytes());
    const double per_voxel = map.bytes_per_allocated_voxel();
    EXPECT_GT(per_voxel, 2.0);  // int16 per voxel plus block overhead
    EXPECT_LT(per_voxel, 2.3);
    EXPECT_DOUBLE_EQ(per_voxel, double(map.occupancy_bytes()) / double(map.num_allocated_voxels()));
  }
}
#endif

TEST(VoxelMap, CloneAndClear) {
  const sim::BoxWorld world = sim::room_with_table();
  const Frame f = render(world, camera_pose({-1.5, -1.0, 0.88}, 0.3, 0.3));
  VoxelMap map;
  map.integrate_depth(f.view(), f.K, f.T);
  VoxelMap copy = map.clone();
  EXPECT_EQ(snapshot(copy), snapshot(map));
  const Snapshot original = snapshot(map);
  const std::vector<VoxelIndex> v = {{0, 0, 60}};
  copy.mark_occupied(v);
  EXPECT_EQ(snapshot(map), original);
  map.clear();
  EXPECT_EQ(map.num_known(), 0u);
  EXPECT_EQ(map.num_allocated_voxels(), 0u);
  map.integrate_depth(f.view(), f.K, f.T);
  EXPECT_EQ(snapshot(map), original);
}

}  // namespace
}  // namespace travexplorer
