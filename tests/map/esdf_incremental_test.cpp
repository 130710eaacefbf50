// Esdf::update (incremental) against compute_full and update_box_recompute:
// changes spanning block boundaries and negative coordinates, several
// clusters whose regions overlap, removals, flip-backs within one update,
// the large-change fallback, and no heap allocation in steady state.

#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstdlib>
#include <new>
#include <random>
#include <unordered_set>
#include <vector>

#include "travexplorer/map/esdf.hpp"

// Counts heap allocations while enabled (this test binary only).
namespace {
std::atomic<bool> g_counting{false};
std::atomic<size_t> g_allocations{0};
}  // namespace

void* operator new(size_t size) {
  if (g_counting.load(std::memory_order_relaxed)) g_allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(size == 0 ? 1 : size)) return p;
  throw std::bad_alloc();
}
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, size_t) noexcept { std::free(p); }
#pragma GCC diagnostic pop

namespace travexplorer {
namespace {

constexpr double kRes = 0.05;

InflatorConfig small_kernel() {  // plus-shaped disc on the source's layer and the one below
  InflatorConfig c;
  c.radius_xy_m = 0.05;
  c.min_height_m = 0.0;
  c.max_height_m = 0.05;
  return c;
}

InflatorConfig tall_kernel() {  // disc of radius 2 voxels, layers 1..4 below the source
  InflatorConfig c;
  c.radius_xy_m = 0.1;
  c.min_height_m = 0.05;
  c.max_height_m = 0.2;
  return c;
}

EsdfConfig cap(double m) {
  EsdfConfig c;
  c.max_distance_m = m;
  return c;
}

// Drives an inflator from an explicit source set.
struct World {
  explicit World(const InflatorConfig& k) : inflator(k, GridGeometry(kRes)) {}
  const InflationUpdate& apply(const std::vector<VoxelIndex>& listed) {
    return inflator.update({std::span<const VoxelIndex>(listed)},
                           [&](const VoxelIndex& v) { return sources.count(v) > 0; });
  }
  IncrementalInflator inflator;
  std::unordered_set<VoxelIndex> sources;
};

struct IncrementalCase {
  InflatorConfig kernel;
  double cap_m;
  int steps;
  uint32_t seed;
  const char* name;
};

class EsdfIncrementalRandom : public ::testing::TestWithParam<IncrementalCase> {};

// Clusters of flips around spots 1-3 caps apart (regions that overlap, touch
// or stay apart), on both sides of 0 (negative block indices); some steps
// clear a whole cluster, some list voxels that flip back within the update.
// After every step: update() == compute_full == update_box_recompute on every
// voxel, `changed` lists exactly the voxels whose distance changed, once, and
// update() returns exactly what update_reference() returns (same `changed`
// order, same boxes).
TEST_P(EsdfIncrementalRandom, EqualsComputeFullAndBoxRecompute) {
  const IncrementalCase tc = GetParam();
  const GridGeometry g(kRes);
  World world(tc.kernel);
  Esdf incremental(cap(tc.cap_m), g), reference(cap(tc.cap_m), g), box(cap(tc.cap_m), g), full(cap(tc.cap_m), g);
  const int32_t R = incremental.cap_voxels();
  std::mt19937 rng(tc.seed);
  // Spots straddling 0 in every axis (negative block indices): a close pair
  // whose regions overlap, a pair whose regions touch, and a distant one.
  const int spread = 4;  // cluster half-width, voxels
  const int S = 2 * R + 2 * spread + 24;
  const std::vector<VoxelIndex> spots{{-4, -3, -2}, {5, 2, 1}, {S, 7, -9}, {S, 7 + 2 * R + 5, -6}, {-S - 10, -1, 3}};
  IndexBox domain;
  for (const VoxelIndex& s : spots) {
    domain.extend(VoxelIndex{s.x - spread - 2, s.y - spread - 2, s.z - spread - 2});
    domain.extend(VoxelIndex{s.x + spread + 2, s.y + spread + 2, s.z + spread + 2});
  }
  domain = domain.expanded(R + 1, R + 1, R + 1);
  auto index_of = [&](const VoxelIndex& v) {
    return (size_t(v.z - domain.min.z) * size_t(domain.max.y - domain.min.y + 1) + size_t(v.y - domain.min.y)) *
               size_t(domain.max.x - domain.min.x + 1) +
           size_t(v.x - domain.min.x);
  };
  std::vector<uint8_t> listed_changed(size_t(domain.volume()), 0);
  std::vector<uint16_t> previous(size_t(domain.volume()), incremental.cap_squared_voxels());
  std::vector<VoxelIndex> listed;
  size_t raised_steps = 0, multi_region_steps = 0;
  for (int step = 0; step < tc.steps; ++step) {
    listed.clear();
    const int kind = int(rng() % 10);
    if (kind == 0 && !world.sources.empty()) {
      // Clear every source of one spot's cluster.
      const VoxelIndex s = spots[rng() % spots.size()];
      for (auto it = world.sources.begin(); it != world.sources.end();) {
        if (std::abs(it->x - s.x) <= spread && std::abs(it->y - s.y) <= spread && std::abs(it->z - s.z) <= spread) {
          listed.push_back(*it);
          it = world.sources.erase(it);
        } else {
          ++it;
        }
      }
    } else {
      const int clusters = 1 + int(rng() % 3);
      for (int c = 0; c < clusters; ++c) {
        const VoxelIndex s = spots[rng() % spots.size()];
        const int flips = 1 + int(rng() % 12);
        for (int i = 0; i < flips; ++i) {
          const VoxelIndex v{s.x + int(rng() % (2 * spread + 1)) - spread, s.y + int(rng() % (2 * spread + 1)) - spread,
                             s.z + int(rng() % (2 * spread + 1)) - spread};
          if (!world.sources.erase(v)) world.sources.insert(v);
          listed.push_back(v);
          if (rng() % 8 == 0) {  // flips back: listed twice, no net change
            if (!world.sources.erase(v)) world.sources.insert(v);
            listed.push_back(v);
          }
        }
      }
    }
    const InflationUpdate& inflation = world.apply(listed);
    const EsdfUpdate& up = incremental.update(world.inflator, inflation);
    ASSERT_FALSE(incremental.last_stats().box_fallback);
    raised_steps += incremental.last_stats().recomputed_voxels > 0;
    multi_region_steps += incremental.last_stats().regions > 1;
    const std::vector<VoxelIndex> changed = up.changed;
    const IndexBox updated = up.updated;
    const EsdfUpdate& ref = reference.update_reference(world.inflator, inflation);
    ASSERT_EQ(changed, ref.changed) << "step " << step;
    ASSERT_EQ(updated.min, ref.updated.min) << "step " << step;
    ASSERT_EQ(updated.max, ref.updated.max) << "step " << step;
    ASSERT_EQ(up.recomputed.min, ref.recomputed.min) << "step " << step;
    ASSERT_EQ(up.recomputed.max, ref.recomputed.max) << "step " << step;
    ASSERT_EQ(incremental.last_stats().raised_voxels, reference.last_stats().raised_voxels) << "step " << step;
    ASSERT_EQ(incremental.last_stats().recomputed_voxels, reference.last_stats().recomputed_voxels);
    box.update_box_recompute(world.inflator, inflation);
    full.compute_full(world.inflator, domain);

    for (const VoxelIndex& v : changed) {
      ASSERT_TRUE(domain.contains(v)) << "step " << step;  // nothing changes beyond the cap of every spot
      ASSERT_TRUE(updated.contains(v));
      ASSERT_EQ(listed_changed[index_of(v)], 0) << "listed twice, step " << step;
      listed_changed[index_of(v)] = 1;
    }
    size_t mismatches = 0, box_mismatches = 0, unreported = 0, spurious = 0, i = 0;
    domain.for_each([&](const VoxelIndex& v) {
      const uint16_t d = incremental.squared_distance_voxels(v);
      mismatches += d != full.squared_distance_voxels(v) || d != reference.squared_distance_voxels(v);
      box_mismatches += d != box.squared_distance_voxels(v);
      const bool differs = d != previous[i];
      unreported += differs && !listed_changed[i];
      spurious += !differs && listed_changed[i];
      listed_changed[i] = 0;
      previous[i++] = d;
    });
    ASSERT_EQ(mismatches, 0u) << "step " << step;
    ASSERT_EQ(box_mismatches, 0u) << "step " << step;
    ASSERT_EQ(unreported, 0u) << "step " << step;
    ASSERT_EQ(spurious, 0u) << "step " << step;
  }
  EXPECT_GT(raised_steps, size_t(tc.steps / 4));         // removals that needed a recompute
  EXPECT_GT(multi_region_steps, size_t(tc.steps / 10));  // separate regions within one update
}

std::string case_name(const ::testing::TestParamInfo<IncrementalCase>& info) { return info.param.name; }

INSTANTIATE_TEST_SUITE_P(Kernels, EsdfIncrementalRandom,
                         ::testing::Values(IncrementalCase{small_kernel(), 0.3, 150, 21u, "SmallKernelCap030"},
                                           IncrementalCase{tall_kernel(), 0.4, 100, 22u, "TallKernelCap040"},
                                           IncrementalCase{small_kernel(), 0.17, 150, 23u, "SmallKernelCap017"}),
                         case_name);

// Analytic: a wall x = 0 (y, z in [-10, 10]) gives d = x r in front of it;
// removing all but one voxel leaves the distance to that voxel; removing it
// leaves the cap everywhere.
TEST(EsdfIncremental, RemovalsRaiseToTheRemainingObstacle) {
  const GridGeometry g(kRes);
  World world(small_kernel());
  Esdf esdf(EsdfConfig{}, g);
  std::vector<VoxelIndex> wall;
  for (int y = -10; y <= 10; ++y)
    for (int z = -10; z <= 10; ++z) wall.push_back({0, y, z});
  // Sources directly: the small kernel inflates (x +- 1, y +- 1) on z and z - 1.
  std::vector<VoxelIndex> listed = wall;
  world.sources.insert(wall.begin(), wall.end());
  esdf.update(world.inflator, world.apply(listed));
  EXPECT_EQ(esdf.last_stats().recomputed_voxels, 0u);                // insertions only
  EXPECT_DOUBLE_EQ(esdf.distance_m(VoxelIndex{6, 0, 0}), 5 * kRes);  // inflated up to x = 1
  // Keep only (0, 0, 0): O_inf is its plus on z = 0 and z = -1.
  listed.clear();
  for (const VoxelIndex& v : wall)
    if (!(v == VoxelIndex{0, 0, 0})) {
      world.sources.erase(v);
      listed.push_back(v);
    }
  esdf.update(world.inflator, world.apply(listed));
  EXPECT_GT(esdf.last_stats().recomputed_voxels, 0u);
  EXPECT_GT(esdf.last_stats().removed, 0u);
  EXPECT_DOUBLE_EQ(esdf.distance_m(VoxelIndex{6, 0, 0}), 5 * kRes);
  EXPECT_NEAR(esdf.distance_m(VoxelIndex{6, 8, 0}), std::sqrt(36.0 + 49.0) * kRes, 1e-12);  // to (0, 1, 0)
  EXPECT_NEAR(esdf.distance_m(VoxelIndex{0, 0, 9}), 9 * kRes, 1e-12);
  EXPECT_NEAR(esdf.distance_m(VoxelIndex{0, 3, -9}), std::sqrt(4.0 + 64.0) * kRes, 1e-12);     // to (0, 1, -1)
  EXPECT_NEAR(esdf.distance_m(VoxelIndex{0, 10, 10}), std::sqrt(81.0 + 100.0) * kRes, 1e-12);  // to (0, 1, 0)
  // Remove the last one.
  listed.assign({VoxelIndex{0, 0, 0}});
  world.sources.clear();
  const EsdfUpdate& up = esdf.update(world.inflator, world.apply(listed));
  EXPECT_FALSE(up.changed.empty());
  for (const VoxelIndex& v : up.changed) EXPECT_DOUBLE_EQ(esdf.distance_m(v), 1.0);
  EXPECT_DOUBLE_EQ(esdf.distance_m(VoxelIndex{1, 0, 0}), 1.0);
  EXPECT_DOUBLE_EQ(esdf.distance_m(VoxelIndex{6, 0, 0}), 1.0);
}

// Voxels listed although they flipped back within the update (inflated ->
// not -> inflated, or the reverse) are no net change: nothing moves.
TEST(EsdfIncremental, FlipBacksChangeNothing) {
  const GridGeometry g(kRes);
  World world(small_kernel());
  Esdf esdf(EsdfConfig{}, g);
  world.sources = {{0, 0, 0}, {5, 0, 0}};
  std::vector<VoxelIndex> listed(world.sources.begin(), world.sources.end());
  esdf.update(world.inflator, world.apply(listed));
  InflationUpdate flips;
  flips.became_inflated = {VoxelIndex{40, 0, 0}};   // not inflated now
  flips.became_uninflated = {VoxelIndex{1, 0, 0}};  // still inflated
  for (const VoxelIndex& v : {VoxelIndex{40, 0, 0}, VoxelIndex{1, 0, 0}}) flips.updated.extend(v);
  ASSERT_FALSE(world.inflator.is_inflated({40, 0, 0}));
  ASSERT_TRUE(world.inflator.is_inflated({1, 0, 0}));
  const EsdfUpdate& up = esdf.update(world.inflator, flips);
  EXPECT_TRUE(up.changed.empty());
  EXPECT_EQ(esdf.last_stats().added + esdf.last_stats().removed, 0u);
  EXPECT_DOUBLE_EQ(esdf.distance_m(VoxelIndex{1, 0, 0}), 0.0);
  EXPECT_DOUBLE_EQ(esdf.distance_m(VoxelIndex{40, 0, 0}), 1.0);
  EXPECT_DOUBLE_EQ(esdf.distance_m(VoxelIndex{20, 0, 0}), 14 * kRes);  // to (6, 0, 0)
}

// More than 65536 listed inflation changes: the box recompute, still exact.
TEST(EsdfIncremental, LargeChangeFallsBackToTheBoxRecompute) {
  const GridGeometry g(kRes);
  World world(tall_kernel());
  Esdf esdf(cap(0.3), g), full(cap(0.3), g);
  std::vector<VoxelIndex> listed;
  for (int x = 0; x < 100; ++x)
    for (int y = 0; y < 100; ++y)
      for (int z = 0; z < 8; z += 2) listed.push_back({x, y, z});
  world.sources.insert(listed.begin(), listed.end());
  const InflationUpdate& inflation = world.apply(listed);
  ASSERT_GT(inflation.became_inflated.size(), 65536u);
  esdf.update(world.inflator, inflation);
  EXPECT_TRUE(esdf.last_stats().box_fallback);
  const IndexBox domain{{-40, -12, -16}, {145, 112, 16}};
  full.compute_full(world.inflator, domain);
  size_t mismatches = 0;
  domain.for_each(
      [&](const VoxelIndex& v) { mismatches += esdf.squared_distance_voxels(v) != full.squared_distance_voxels(v); });
  EXPECT_EQ(mismatches, 0u);
  // A small change afterwards is incremental again (two distant regions) and exact.
  listed.assign({VoxelIndex{-25, 50, 2}, VoxelIndex{130, 50, 2}});
  world.sources.insert(listed.begin(), listed.end());
  esdf.update(world.inflator, world.apply(listed));
  EXPECT_FALSE(esdf.last_stats().box_fallback);
  EXPECT_EQ(esdf.last_stats().regions, 2u);
  full.compute_full(world.inflator, domain);
  mismatches = 0;
  domain.for_each(
      [&](const VoxelIndex& v) { mismatches += esdf.squared_distance_voxels(v) != full.squared_distance_voxels(v); });
  EXPECT_EQ(mismatches, 0u);
}

// Toggling the same changes: after a warm-up, Esdf::update allocates nothing
// (its scratch buffers and the field's blocks already exist).
TEST(EsdfIncremental, SteadyStateUpdateDoesNotAllocate) {
  const GridGeometry g(kRes);
  World world(InflatorConfig{});
  Esdf esdf(EsdfConfig{}, g);
  std::vector<VoxelIndex> walls, patch;
  for (int y = -40; y <= 40; ++y)
    for (int z = 0; z < 30; ++z) {
      walls.push_back({-30, y, z});
      walls.push_back({30, y, z});
    }
  for (int x = -5; x < 11; ++x)
    for (int z = 0; z < 20; ++z) patch.push_back({x, 3, z});
  world.sources.insert(walls.begin(), walls.end());
  esdf.update(world.inflator, world.apply(walls));
  size_t allocations = 0;
  for (int cycle = 0; cycle < 6; ++cycle) {
    const bool add = cycle % 2 == 0;
    for (const VoxelIndex& v : patch) {
      if (add)
        world.sources.insert(v);
      else
        world.sources.erase(v);
    }
    const InflationUpdate& inflation = world.apply(patch);
    g_allocations = 0;
    g_counting = true;
    const EsdfUpdate& up = esdf.update(world.inflator, inflation);
    g_counting = false;
    EXPECT_GT(up.changed.size(), 1000u);
    if (cycle >= 2) allocations += g_allocations;
  }
  EXPECT_EQ(allocations, 0u);
}

}  // namespace
}  // namespace travexplorer
