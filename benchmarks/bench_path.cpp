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
//
// Graph updates (also frozen): a frame change of 500 voxels, applied in
// place (BM_PathUpdateIncremental) and by a full rebuild of the same set
// (BM_PathUpdateRebuild); iterations alternate "remove the 500" and "add
// them back". Arg 0: one 25 x 20 patch of floor 2 (x in [6, 7.25), y in
// [3, 4) m), the shape of newly seen floor; arg 1: 500 voxels scattered over
// the whole graph (seed 1), the worst case for locality.
// BM_PathSearchAfterUpdates: BM_PathSearch's query on a graph that went
// through 200 frame changes (ids no longer in (x, y, z) order).
#include <benchmark/benchmark.h>

#include <algorithm>
#include <random>
#include <vector>

#include "travexplorer/map/traversable_mapper.hpp"
#include "travexplorer/planning/path_search.hpp"
#include "travexplorer/sim/box_world.hpp"

namespace travexplorer {
namespace {

sim::BoxWorld three_floors() {
  sim::BoxWorld w;
  const int n = 18;
  const double H = n * sim::kRiser, L = n * sim::kTread, X = 10.0, Y = 8.0;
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
      const double xa = 2.0 + (i - 1) * sim::kTread, xb = 2.0 + i * sim::kTread;
      w.add({xa, y0, z0 - 0.2}, {xb, y0 + 1.2, z0 + i * sim::kRiser}, "stairs");
    }
  }
  w.start = {0.5, 6.0, 0.0};
  w.upper = {9.5, 7.5, 2 * H};
  return w;
}

struct World {
  TraversableMapper mapper{TraversableMapperConfig{}, rasterized()};
  const VoxelMap& map = mapper.map();
  const TraversabilityLayer& trav = mapper.traversability();
  const Esdf& esdf = mapper.esdf();
  PathSearch search{PathSearchConfig{}, mapper.geometry()};
  int32_t source = -1;
  std::vector<int32_t> targets;
  static VoxelMap rasterized() {
    VoxelMap map;
    map.mark_occupied(three_floors().rasterize(map.geometry()));
    return map;
  }
  World() {
    const sim::BoxWorld w = three_floors();
    mapper.build_static(std::vector<Vec3>{w.start});
    search.rebuild(mapper.traversability(), &mapper.esdf());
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
    w.search.clear_search();  // from scratch, not the tree of the last iteration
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

/// Stops once `k` targets are settled (at a complete cost level), as the
/// explorer's frontier ranking does with its frontier_limit nearest.
class NearestK final : public SearchStop {
 public:
  explicit NearestK(size_t k) : k_(k) {}
  void settled(int32_t /*node*/, uint32_t /*cost_mm*/) override { ++found_; }
  [[nodiscard]] bool done() const override { return found_ >= k_; }

 private:
  size_t k_, found_ = 0;
};

/// The frontier ranking: J_geo from the robot to 40 frontier goals spread
/// over the three floors; Arg 0 settles all of them (the baseline), Arg 1
/// stops at the 10 nearest (frontier_limit). Same costs for those 10.
void BM_FrontierRanking(benchmark::State& state) {
  World& w = world();
  std::vector<int32_t> goals;
  const size_t n = w.search.num_nodes();
  for (size_t i = 0; i < 40; ++i) goals.push_back(int32_t((i * 7919 + 13) % n));
  std::vector<uint32_t> costs(goals.size());
  const bool stop_early = state.range(0) == 1;
  for (auto _ : state) {
    NearestK stop(10);
    w.search.clear_search();
    w.search.search(w.source, goals, costs, stop_early ? &stop : nullptr);
    benchmark::DoNotOptimize(costs.data());
  }
  state.counters["settled"] = double(w.search.last_stats().settled);
  state.counters["reported"] =
      double(std::count_if(costs.begin(), costs.end(), [](uint32_t c) { return c < kInfiniteCostMm; }));
}
BENCHMARK(BM_FrontierRanking)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

/// One explorer step's searches from the robot: the frontier ranking (stop
/// at the 10 nearest of 40 goals), the reachability check of 3 stair goals
/// and the tour's robot row to the 10 ranked goals. Arg 0 starts every search
/// from scratch (the baseline); Arg 1 lets each resume the previous one's
/// tree (PathSearch::search's rule). Same costs and paths.
void BM_RobotSearches(benchmark::State& state) {
  World& w = world();
  const size_t n = w.search.num_nodes();
  std::vector<int32_t> goals, stairs;
  for (size_t i = 0; i < 40; ++i) goals.push_back(int32_t((i * 7919 + 13) % n));
  for (size_t i = 0; i < 3; ++i) stairs.push_back(int32_t((i * 104729 + 5) % n));
  std::vector<uint32_t> costs(goals.size()), stair_costs(stairs.size());
  std::vector<int32_t> ranked;
  std::vector<uint32_t> row;
  const bool resume = state.range(0) == 1;
  uint32_t settled = 0;
  for (auto _ : state) {
    settled = 0;
    w.search.clear_search();
    NearestK stop(10);
    w.search.search(w.source, goals, costs, &stop);
    settled += w.search.last_stats().settled;
    ranked.clear();
    for (size_t i = 0; i < goals.size(); ++i)
      if (costs[i] < kInfiniteCostMm) ranked.push_back(goals[i]);
    if (!resume) w.search.clear_search();
    w.search.search(w.source, stairs, stair_costs);
    settled += w.search.last_stats().settled;
    row.resize(ranked.size());
    if (!resume) w.search.clear_search();
    w.search.search(w.source, ranked, row);
    settled += w.search.last_stats().settled;
    benchmark::DoNotOptimize(row.data());
  }
  state.counters["settled"] = double(settled);
  state.counters["ranked"] = double(ranked.size());
}
BENCHMARK(BM_RobotSearches)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

/// The tour planner's candidate rows when every candidate is new or moved,
/// with the explorer's kind of pool: 10 frontier goals on the ground floor
/// near the robot and 2 far goals (a stair top and the upper floor's far
/// corner). Arg 0, the baseline: rows 0 .. n-2 in pool order, each searched
/// to all n goals. Arg 1: in pool order, each row searched only to the goals
/// whose entries are still missing (the earlier rows' columns filled the
/// rest), as TourPlanner::plan does. Arg 2: as 1, the rows farthest from the
/// robot first (an order tried for the planner and not kept; RESULTS.md).
/// The same entries in every variant.
void BM_CandidateRows(benchmark::State& state) {
  World& w = world();
  std::vector<int32_t> goals;
  for (int k = 0; k < 10; ++k) goals.push_back(w.search.snap_point({0.6 + 0.35 * k, 3.5 + 0.25 * (k % 4), 0.0}));
  goals.push_back(w.targets[1]);
  goals.push_back(w.targets[0]);
  std::vector<uint32_t> from_robot(goals.size());
  w.search.clear_search();
  w.search.search(w.source, goals, from_robot);
  std::vector<size_t> order(goals.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = i;
  if (state.range(0) == 2)
    std::sort(order.begin(), order.end(), [&](size_t a, size_t b) {
      return from_robot[a] != from_robot[b] ? from_robot[a] > from_robot[b] : a < b;
    });
  const bool missing_only = state.range(0) >= 1;
  std::vector<int32_t> targets;
  std::vector<uint32_t> costs;
  std::vector<bool> filled(goals.size() * goals.size());
  uint32_t settled = 0;
  for (auto _ : state) {
    settled = 0;
    std::fill(filled.begin(), filled.end(), false);
    for (size_t r = 0; r + 1 < order.size(); ++r) {
      const size_t i = order[r];
      targets.clear();
      for (size_t j = 0; j < goals.size(); ++j)
        if (j != i && (!missing_only || !filled[i * goals.size() + j])) targets.push_back(goals[j]);
      for (size_t j = 0; j < goals.size(); ++j) filled[i * goals.size() + j] = filled[j * goals.size() + i] = true;
      if (targets.empty()) continue;
      costs.resize(targets.size());
      w.search.search(goals[i], targets, costs);
      settled += w.search.last_stats().settled;
      benchmark::DoNotOptimize(costs.data());
    }
  }
  state.counters["settled"] = double(settled);
}
BENCHMARK(BM_CandidateRows)->Arg(0)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond);

void BM_PathGraphRebuild(benchmark::State& state) {
  World& w = world();
  for (auto _ : state) w.search.rebuild(w.trav, &w.esdf);
  state.counters["nodes"] = double(w.search.num_nodes());
}
BENCHMARK(BM_PathGraphRebuild)->Unit(benchmark::kMillisecond);

/// The changed set of arg `kind` (see the header comment).
std::vector<VoxelIndex> change_set(const World& w, int kind) {
  std::vector<VoxelIndex> all;
  w.trav.for_each_traversable([&](const VoxelIndex& v) { all.push_back(v); });
  std::sort(all.begin(), all.end());
  std::vector<VoxelIndex> out;
  const GridGeometry& g = w.map.geometry();
  if (kind == 0) {
    for (const VoxelIndex& v : all) {
      const Vec3 c = g.center_of(v);
      if (c.x() >= 6.0 && c.x() < 7.25 && c.y() >= 3.0 && c.y() < 4.0 && std::abs(c.z() - 3.035) < 0.1)
        out.push_back(v);
    }
  } else {
    std::mt19937 rng(1);
    std::shuffle(all.begin(), all.end(), rng);
    out.assign(all.begin(), all.begin() + 500);
  }
  return out;
}

void BM_PathUpdateIncremental(benchmark::State& state) {
  World& w = world();
  PathSearch search(PathSearchConfig{}, w.map.geometry());
  search.rebuild(w.trav, &w.esdf);
  const std::vector<VoxelIndex> change = change_set(w, int(state.range(0)));
  const std::span<const VoxelIndex> none;
  bool present = true;
  for (auto _ : state) {
    if (present) {
      search.update(none, change, &w.esdf);
    } else {
      search.update(change, none, &w.esdf);
    }
    present = !present;
  }
  state.counters["changed"] = double(change.size());
  state.counters["nodes"] = double(search.num_nodes());
}
BENCHMARK(BM_PathUpdateIncremental)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

void BM_PathUpdateRebuild(benchmark::State& state) {
  World& w = world();
  PathSearch search(PathSearchConfig{}, w.map.geometry());
  const std::vector<VoxelIndex> change = change_set(w, int(state.range(0)));
  std::vector<VoxelIndex> with, without;
  w.trav.for_each_traversable([&](const VoxelIndex& v) { with.push_back(v); });
  std::vector<VoxelIndex> sorted_change = change;
  std::sort(sorted_change.begin(), sorted_change.end());
  for (const VoxelIndex& v : with)
    if (!std::binary_search(sorted_change.begin(), sorted_change.end(), v)) without.push_back(v);
  bool present = true;
  for (auto _ : state) {
    search.rebuild(present ? without : with, &w.esdf);
    present = !present;
  }
  state.counters["changed"] = double(change.size());
  state.counters["nodes"] = double(search.num_nodes());
}
BENCHMARK(BM_PathUpdateRebuild)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

void BM_PathSearchAfterUpdates(benchmark::State& state) {
  World& w = world();
  PathSearch search(PathSearchConfig{}, w.map.geometry());
  search.rebuild(w.trav, &w.esdf);
  std::vector<VoxelIndex> all;
  w.trav.for_each_traversable([&](const VoxelIndex& v) { all.push_back(v); });
  std::sort(all.begin(), all.end());
  // 200 frame changes: a random 10 x 10 column patch vanishes, the previous one comes back.
  std::mt19937 rng(2);
  std::uniform_int_distribution<size_t> pick(0, all.size() - 1);
  std::vector<VoxelIndex> gone;
  for (int frame = 0; frame < 200; ++frame) {
    const VoxelIndex c = all[pick(rng)];
    std::vector<VoxelIndex> patch;
    for (const VoxelIndex& v : all)
      if (std::abs(v.x - c.x) < 5 && std::abs(v.y - c.y) < 5 && std::abs(v.z - c.z) <= 4) patch.push_back(v);
    search.update(gone, patch, &w.esdf);
    gone = patch;
  }
  search.update(gone, {}, &w.esdf);
  const VoxelIndex sv = w.search.voxel_of(w.source);
  const int32_t source = search.node_of(sv);
  std::vector<int32_t> targets;
  for (int32_t t : w.targets) targets.push_back(search.node_of(w.search.voxel_of(t)));
  std::vector<uint32_t> costs(targets.size());
  for (auto _ : state) {
    search.clear_search();
    search.search(source, targets, costs);
    benchmark::DoNotOptimize(costs.data());
  }
  state.counters["nodes"] = double(search.num_nodes());
  state.counters["settled"] = double(search.last_stats().settled);
  state.counters["cost_m"] = costs[0] / 1000.0;
}
BENCHMARK(BM_PathSearchAfterUpdates)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace travexplorer

BENCHMARK_MAIN();
