// travexplorer-plan's query-local build (TraversableMapper::build_static_local)
// against the whole-map build_static: the same M_trav, the same inflation
// where it is read, the same search penalties and edges, and the same paths
// (voxels and cost) on the plan stand-in maps (an office with a stair up to a
// platform, desks and boxes; a corridor with rooms).

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <memory>
#include <vector>

#include "travexplorer/map/traversable_mapper.hpp"
#include "travexplorer/planning/path_search.hpp"
#include "support/plan_maps.hpp"

namespace travexplorer {
namespace {

struct Built {
  std::unique_ptr<TraversableMapper> mapper;
  std::unique_ptr<PathSearch> search;
};

Built build(const VoxelMap& map, std::span<const Vec3> seeds, bool local) {
  TraversableMapperConfig config;
  config.map.resolution_m = map.geometry().resolution_m();
  Built b;
  b.mapper = std::make_unique<TraversableMapper>(config, map.clone());
  const PathSearchConfig search_config;
  if (local)
    b.mapper->build_static_local(seeds, search_config.d_safe_m);
  else
    b.mapper->build_static(seeds);
  b.search = std::make_unique<PathSearch>(search_config, b.mapper->geometry());
  b.search->rebuild(b.mapper->traversability(), &b.mapper->esdf());
  return b;
}

std::vector<VoxelIndex> traversable(const TraversabilityLayer& trav) {
  std::vector<VoxelIndex> out;
  trav.for_each_traversable([&](const VoxelIndex& v) { out.push_back(v); });
  std::sort(out.begin(), out.end());
  return out;
}

void expect_same_plans(const testing::PlanMap& m) {
  const std::vector<Vec3> seeds{m.start, m.goal};
  const Built whole = build(m.map, seeds, false);
  const Built local = build(m.map, seeds, true);

  // M_trav (Eq. 1): the same set.
  const std::vector<VoxelIndex> t = traversable(whole.mapper->traversability());
  ASSERT_GT(t.size(), 5000u);
  ASSERT_EQ(t, traversable(local.mapper->traversability()));

  // O_inf: equal near the candidates (sampled every third voxel of the
  // reach cube), a subset elsewhere.
  const IncrementalInflator& wi = whole.mapper->inflator();
  const IncrementalInflator& li = local.mapper->inflator();
  const double r = m.map.geometry().resolution_m();
  const int32_t reach = int32_t(std::ceil(PathSearchConfig{}.d_safe_m / r - 1e-9));
  size_t inflated_near = 0;
  whole.mapper->traversability().for_each_flagged([&](const VoxelIndex& c, uint8_t f) {
    if (!(f & TraversabilityLayer::kCandidate)) return;
    for (int32_t dz = -reach; dz <= reach; dz += 3)
      for (int32_t dy = -reach; dy <= reach; dy += 3)
        for (int32_t dx = -reach; dx <= reach; dx += 3) {
          const VoxelIndex u = c + VoxelIndex{dx, dy, dz};
          ASSERT_EQ(wi.coverage(u), li.coverage(u)) << u.x << ' ' << u.y << ' ' << u.z;
          inflated_near += wi.is_inflated(u);
        }
  });
  EXPECT_GT(inflated_near, 1000u);
  for (const auto& block : li.counts().blocks())
    for (int o = 0; o < BlockGrid<uint16_t>::kVoxelsPerBlock; ++o) {
      const VoxelIndex u = BlockGrid<uint16_t>::voxel_of(block->index, o);
      ASSERT_LE(block->data[size_t(o)], wi.coverage(u));
    }

  // The graph: same nodes, edges and penalties; the ESDF equal below d_safe.
  const PathSearch& ws = *whole.search;
  const PathSearch& ls = *local.search;
  ASSERT_EQ(ws.num_nodes(), ls.num_nodes());
  ASSERT_EQ(ws.num_edges(), ls.num_edges());
  const double d_safe = ws.config().d_safe_m;
  size_t penalised = 0;
  for (int32_t n = 0; n < int32_t(ws.num_nodes()); ++n) {
    ASSERT_EQ(ws.voxel_of(n), ls.voxel_of(n));
    ASSERT_EQ(ws.penalty_mm(n), ls.penalty_mm(n));
    const double dw = whole.mapper->esdf().distance_m(ws.voxel_of(n));
    const double dl = local.mapper->esdf().distance_m(ls.voxel_of(n));
    if (dw < d_safe)
      ASSERT_EQ(dw, dl);
    else
      ASSERT_GE(dl, d_safe);
    ASSERT_EQ(ws.edge_end(n) - ws.edge_begin(n), ls.edge_end(n) - ls.edge_begin(n));
    for (uint32_t e = ws.edge_begin(n), f = ls.edge_begin(n); e < ws.edge_end(n); ++e, ++f)
      ASSERT_EQ(ws.edge_cost_mm(e), ls.edge_cost_mm(f));
    penalised += ws.penalty_mm(n) > 0;
  }
  EXPECT_GT(penalised, 500u);

  // Paths: the query itself and node pairs from a fixed sequence.
  ASSERT_EQ(ws.snap_point(m.start), ls.snap_point(m.start));
  ASSERT_EQ(ws.snap_point(m.goal), ls.snap_point(m.goal));
  std::vector<std::pair<int32_t, int32_t>> queries{{ws.snap_point(m.start), ws.snap_point(m.goal)}};
  uint64_t state = 12345;
  auto next = [&] {
    state = state * 6364136223846793005ull + 1442695040888963407ull;
    return int32_t((state >> 33) % ws.num_nodes());
  };
  for (int i = 0; i < 6; ++i) queries.emplace_back(next(), next());
  for (const auto& [s, g] : queries) {
    ASSERT_GE(s, 0);
    ASSERT_GE(g, 0);
    const auto pw = whole.search->find_path(s, g);
    const auto pl = local.search->find_path(s, g);
    ASSERT_EQ(pw.has_value(), pl.has_value());
    if (!pw) continue;
    EXPECT_EQ(pw->voxels, pl->voxels);
    EXPECT_EQ(pw->cost_mm, pl->cost_mm);
  }
  // The stand-in's own query climbs the stair (office) or runs the corridor.
  const auto path = whole.search->find_path(queries[0].first, queries[0].second);
  ASSERT_TRUE(path.has_value());
  EXPECT_GT(path->voxels.size(), 50u);
}

TEST(StaticPlan, LocalBuildEqualsWholeMapOnTheOffice) { expect_same_plans(testing::office_map(0.05)); }

TEST(StaticPlan, LocalBuildEqualsWholeMapOnTheFinerOffice) { expect_same_plans(testing::office_map(0.04)); }

TEST(StaticPlan, LocalBuildEqualsWholeMapOnTheCorridor) { expect_same_plans(testing::corridor_map(0.08)); }

/// The office's goal lies on the platform, 0.45 m up the three steps.
TEST(StaticPlan, OfficePathClimbsTheStair) {
  const testing::PlanMap m = testing::office_map(0.05);
  const std::vector<Vec3> seeds{m.start, m.goal};
  const Built b = build(m.map, seeds, true);
  const auto path = b.search->find_path(b.search->snap_point(m.start), b.search->snap_point(m.goal));
  ASSERT_TRUE(path.has_value());
  EXPECT_EQ(path->voxels.front().z, -1);
  EXPECT_EQ(path->voxels.back().z, 8);  // the platform's top voxel at 0.05 m
}

}  // namespace
}  // namespace travexplorer
