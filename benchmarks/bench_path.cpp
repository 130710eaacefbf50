// 3-D path search (Sec. V-B): the bucket-queue Dijkstra of PathSearch against
// a plain std::priority_queue Dijkstra on the same foothold graph, in one run.
//
// FROZEN SETTINGS -- do not change, results are compared across commits:
// three 10 x 8 m floor slabs 3.06 m apart joined by two straight 18-step
// stairs (1.2 m wide), r = 0.05 m, labelled with label_static from the ground
// floor, default inflation, ESDF (cap 1 m) and PathSearchConfig defaults. One
// search from a ground-floor corner to a third-floor corner (two targets: the
// goal and a far corner of floor 2), i.e. nearly the whole graph (~100k
// traversable voxels) is settled.
#include <benchmark/benchmark.h>

#include <vector>

#include "support/box_world.hpp"
#include "travexplorer/map/esdf.hpp"
#include "travexplorer/map/incremental_inflator.hpp"
#include "travexplorer/map/traversability_layer.hpp"
#include "travexplorer/map/voxel_map.hpp"
#include "travexplorer/planning/path_search.hpp"

namespace travexplorer {
namespace {

testing::BoxWorld three_floors() {
  testing::BoxWorld w;
  const int n = 18;
  const double H = n * testing::kRiser, L = n * testing::kTread, X = 10.0, Y = 8.0;
  for (int f = 0; f < 3; ++f) {
    const double z = f * H;
    // Floor slab with a stair opening above each flight.
    if (f == 0) {
      w.add({0, 0, -0.2}, {X, Y, 0}, "floor");
    } else {
      const double y0 = (f == 1) ? 1.0 : 6.0;  // opening above the flight arriving here
      w.add({0, 0, z - 0.2}, {X, y0, z}, "floor");
      w.add({0, y0 + 1.2, z - 0.2}, {X, Y, z}, "floor");
      w.add({0, y0, z - 0.2}, {2.0, y0 + 1.2, z}, "floor");
      w.add({2.0 + L, y0, z - 0.2}, {X, y0 + 1.2, z}, "floor");
    }
  }
  for (int f = 0; f < 2; ++f) {
    const double z0 = f * H, y0 = (f == 0) ? 1.0 : 6.0;
    for (int i = 1; i <= n; ++i) {
      const double xa = 2.0 + (i - 1) * testing::kTread, xb = 2.0 + i * testing::kTread;
      w.add({xa, y0, z0 - 0.2}, {xb, y0 + 1.2, z0 + i * testing::kRiser}, "stairs");
    }
  }
  w.start = {0.5, 6.0, 0.0};
  w.upper = {9.5, 7.5, 2 * H};
  return w;
}

struct World {
  VoxelMap map;
  TraversabilityLayer trav{TraversabilityConfig{}, map.geometry()};
  IncrementalInflator inflator{InflatorConfig{}, map.geometry()};
  Esdf esdf{EsdfConfig{}, map.geometry()};
  PathSearch search{PathSearchConfig{}, map.geometry()};
  int32_t source = -1;
  std::vector<int32_t> targets;
  World() {
    const testing::BoxWorld w = three_floors();
    map.mark_occupied(w.rasterize(map.geometry()));
    trav.label_static(map, std::vector<Vec3>{w.start});
    trav.apply_inflation(inflator, trav.pending_candidates(), inflator.inflate_full(map, trav));
    IndexBox domain;
    map.for_each_occupied([&](const VoxelIndex& v) { domain.extend(v); });
    esdf.compute_full(inflator, domain.expanded(20, 20, 20));
    search.rebuild(trav, &esdf);
    source = search.snap_point(w.start);
    targets = {search.snap_point(w.upper), search.snap_point({9.5, 0.5, 3.06})};
  }
};

World& world() {
  static World w;
  return w;
}

void BM_PathSearch(benchmark::State& state) {
  World& w = world();
  std::vector<uint32_t> costs(w.targets.size());
  for (auto _ : state) {
    w.search.search(w.source, w.targets, costs);
    benchmark::DoNotOptimize(costs.data());
  }
  state.counters["nodes"] = double(w.search.num_nodes());
  state.counters["edges"] = double(w.search.num_edges());
  state.counters["settled"] = double(w.search.last_stats().settled);
  state.counters["cost_m"] = costs[0] / 1000.0;
}
BENCHMARK(BM_PathSearch)->Unit(benchmark::kMillisecond);

void BM_PathSearchHeap(benchmark::State& state) {
  World& w = world();
  std::vector<uint32_t> costs(w.targets.size());
  for (auto _ : state) {
    w.search.search_heap(w.source, w.targets, costs);
    benchmark::DoNotOptimize(costs.data());
  }
  state.counters["settled"] = double(w.search.last_stats().settled);
  state.counters["cost_m"] = costs[0] / 1000.0;
}
BENCHMARK(BM_PathSearchHeap)->Unit(benchmark::kMillisecond);

void BM_PathGraphRebuild(benchmark::State& state) {
  World& w = world();
  for (auto _ : state) w.search.rebuild(w.trav, &w.esdf);
  state.counters["nodes"] = double(w.search.num_nodes());
}
BENCHMARK(BM_PathGraphRebuild)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace travexplorer

BENCHMARK_MAIN();
