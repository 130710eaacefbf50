// Incremental obstacle inflation (Sec. III-B, Eqs. 2-3) against full
// re-inflation, and the ESDF update, on synthetic buildings.
//
// FROZEN SETTINGS -- do not change; figures in the docs compare against them.
//   resolution 0.05 m; InflatorConfig and EsdfConfig defaults
//   (r_xy 0.18 m, min/max height 0.25/0.88 m, ESDF cap 1.0 m).
//   Building of size S x S x H m: levels every 3.0 m (floor(H / 3) levels);
//   each level a one-voxel floor (the support layer, k = -1 under the level)
//   and a grid of 5 x 5 m rooms with 2.5 m walls two voxels (0.1 m) thick; a
//   1 m x 2 m door in the middle of every inner wall segment. Candidates
//   (traversable support voxels) = floor voxels not under a wall.
//   The change of size n: a partition 2 voxels thick and 32 voxels (1.6 m)
//   tall, n / 64 voxels long along x at the centre line of a room row near the
//   map centre (it runs through the doors, so all n voxels flip). Each
//   iteration alternately adds and removes it (timed: the inflator update with
//   its VoxelMap/candidate lookups), so the state stays bounded.
//   Sizes: 20x20x6, 40x40x10, 80x80x12 m; n = 64 ... 16384 (x4) in 40x40x10.
// Run: build/benchmarks/bench_inflation --benchmark_repetitions=3 --benchmark_report_aggregates_only=true

#include <benchmark/benchmark.h>

#include <algorithm>
#include <ctime>
#include <map>
#include <memory>
#include <vector>

#include "travexplorer/map/esdf.hpp"
#include "travexplorer/map/incremental_inflator.hpp"
#include "travexplorer/map/voxel_map.hpp"

namespace travexplorer {
namespace {

constexpr double kRes = 0.05;
constexpr int kRoom = 100;                 // 5 m
constexpr int kWallTop = 50;               // 2.5 m
constexpr int kDoorTop = 40;               // 2 m
constexpr int kDoorLo = 40, kDoorHi = 60;  // door at 2 .. 3 m of each 5 m segment
constexpr int kLevel = 60;                 // 3 m
constexpr int kMaxN = 16384;               // largest change

struct Scene {
  explicit Scene(int size_m, int height_m)
      : n_xy(int(size_m / kRes)),
        levels(height_m / 3),
        rooms(n_xy / kRoom),
        inflator(InflatorConfig{}, GridGeometry(kRes)) {}
  int n_xy, levels, rooms;
  VoxelMap map{VoxelMapConfig{}};             ///< the building
  VoxelMap with_partition{VoxelMapConfig{}};  ///< the building plus the largest partition
  BlockGrid<uint8_t> candidates{0};
  IncrementalInflator inflator;
  std::vector<VoxelIndex> scratch;
  size_t sources = 0;  ///< at the last full re-inflation
  IndexBox box;

  [[nodiscard]] bool is_source(const VoxelIndex& v) const { return map.is_occupied(v) && !candidates.get(v); }
  [[nodiscard]] bool on_wall(int c) const { return c % kRoom <= 1; }
  [[nodiscard]] bool wall_column(int x, int y) const { return on_wall(x) || on_wall(y); }
  /// Below a door lintel: inner wall, middle metre of the segment.
  [[nodiscard]] bool door_column(int x, int y) const {
    auto inner = [&](int c) { return on_wall(c) && c / kRoom > 0 && c / kRoom < rooms; };
    auto mid = [&](int c) { return !on_wall(c) && c % kRoom >= kDoorLo && c % kRoom < kDoorHi; };
    return (inner(x) && mid(y)) || (inner(y) && mid(x));
  }
};

// The partition of n voxels on the ground level near the map centre.
std::vector<VoxelIndex> partition(const Scene& s, int n) {
  const int length = n / 64;
  const int room = s.rooms / 2;
  const int y0 = room * kRoom + kRoom / 2;
  const int x0 = room * kRoom + 10;
  std::vector<VoxelIndex> out;
  for (int z = 0; z < 32; ++z)
    for (int y = y0; y < y0 + 2; ++y)
      for (int x = x0; x < x0 + length; ++x) out.push_back({x, y, z});
  return out;
}

void flush(Scene& s) {
  s.map.mark_occupied(s.scratch);
  for (const VoxelIndex& v : s.scratch) s.box.extend(v);
  s.scratch.clear();
}

std::unique_ptr<Scene> build_scene(int size_m, int height_m) {
  auto s = std::make_unique<Scene>(size_m, height_m);
  const int n = s->rooms * kRoom + 2;
  for (int level = 0; level < s->levels; ++level) {
    const int z0 = level * kLevel;
    for (int y = 0; y < n; ++y)
      for (int x = 0; x < n; ++x) {
        s->scratch.push_back({x, y, z0 - 1});
        const bool wall = s->wall_column(x, y), door = s->door_column(x, y);
        if (!wall || door) s->candidates.at({x, y, z0 - 1}) = 1;
        for (int z = door ? kDoorTop : 0; wall && z < kWallTop; ++z) s->scratch.push_back({x, y, z0 + z});
        if (s->scratch.size() > (1u << 20)) flush(*s);
      }
    flush(*s);
  }
  s->scratch.clear();
  s->map.for_each_occupied([&](const VoxelIndex& v) {
    if (!s->candidates.get(v)) s->scratch.push_back(v);
  });
  s->with_partition = s->map.clone();
  s->with_partition.mark_occupied(partition(*s, kMaxN));
  s->inflator.inflate_full(s->scratch);
  s->inflator.shrink_buffers();  // the first full update lists every inflated voxel
  s->scratch.clear();
  s->scratch.shrink_to_fit();
  return s;
}

Scene& scene(int size_m) {
  static std::map<int, std::unique_ptr<Scene>> cache;
  auto& slot = cache[size_m];
  if (!slot) slot = build_scene(size_m, size_m == 20 ? 6 : size_m == 40 ? 10 : 12);
  return *slot;
}

// Adds or removes the partition. The occupancy edit is precomputed: `map`
// is the building without it and `with_partition` the building with the
// largest one, so the predicate reads a real VoxelMap in either state and the
// timed loop needs no untimed map edit (PauseTiming costs microseconds in a
// VM). Only voxels of `patch` are listed, so `with_partition` stands for the
// building plus exactly this patch.
const InflationUpdate& toggle(Scene& s, const std::vector<VoxelIndex>& patch, bool& present) {
  present = !present;
  const VoxelMap& map = present ? s.with_partition : s.map;
  return s.inflator.update({patch}, [&](const VoxelIndex& v) { return map.is_occupied(v) && !s.candidates.get(v); });
}

void full(Scene& s, bool present) {
  const VoxelMap& map = present ? s.with_partition : s.map;
  s.scratch.clear();
  map.for_each_occupied([&](const VoxelIndex& v) {
    if (!s.candidates.get(v)) s.scratch.push_back(v);
  });
  s.inflator.inflate_full(s.scratch);
  s.sources = s.scratch.size();
  s.scratch.clear();
  s.scratch.shrink_to_fit();
}

void restore(Scene& s, const std::vector<VoxelIndex>& patch, bool present) {
  if (present) toggle(s, patch, present);
}

void run_incremental(benchmark::State& state, Scene& s, int n) {
  const std::vector<VoxelIndex> patch = partition(s, n);
  bool present = false;
  size_t changes = 0, iterations = 0;
  for (auto _ : state) {
    const InflationUpdate& inf = toggle(s, patch, present);
    benchmark::DoNotOptimize(inf.became_inflated.data());
    changes += inf.became_inflated.size() + inf.became_uninflated.size();
    ++iterations;
  }
  restore(s, patch, present);
  state.counters["changed_voxels"] = double(patch.size());
  state.counters["inflation_changes"] = double(changes) / double(iterations);
  state.SetComplexityN(n);
}

void BM_InflateIncremental(benchmark::State& state) { run_incremental(state, scene(40), int(state.range(0))); }
BENCHMARK(BM_InflateIncremental)
    ->RangeMultiplier(4)
    ->Range(64, 16384)
    ->Unit(benchmark::kMicrosecond)
    ->Complexity(benchmark::oN);

void BM_InflateFull(benchmark::State& state) {
  Scene& s = scene(40);
  const std::vector<VoxelIndex> patch = partition(s, int(state.range(0)));
  bool present = false;
  for (auto _ : state) {
    present = !present;
    full(s, present);
  }
  if (present) full(s, false);
  state.counters["sources"] = double(s.sources);
}
BENCHMARK(BM_InflateFull)->RangeMultiplier(4)->Range(64, 16384)->Unit(benchmark::kMillisecond)->Iterations(2);

// n = 1024 across map sizes: the incremental cost does not grow with the map.
void BM_InflateIncrementalMapSize(benchmark::State& state) {
  Scene& s = scene(int(state.range(0)));
  run_incremental(state, s, 1024);
  const double voxels = double(s.map.num_allocated_voxels());
  state.counters["map_voxels"] = voxels;
  state.counters["occupancy_B_per_voxel"] = double(s.map.memory_bytes()) / voxels;
  state.counters["inflator_B_per_voxel"] =
      double(s.inflator.memory_bytes()) / double(s.inflator.num_allocated_voxels());
  // Occupancy + candidates (stand-in for the traversability byte) + inflator,
  // per allocated occupancy voxel (the ESDF adds ~2.1: BM_EsdfUpdateBox).
  state.counters["stack_B_per_map_voxel"] =
      double(s.map.memory_bytes() + s.candidates.memory_bytes() + s.inflator.memory_bytes()) / voxels;
}
BENCHMARK(BM_InflateIncrementalMapSize)->Arg(20)->Arg(40)->Arg(80)->Unit(benchmark::kMicrosecond);

// Full re-inflation across map sizes (slow on the largest map: one iteration).
void BM_InflateFullMapSize(benchmark::State& state) {
  Scene& s = scene(int(state.range(0)));
  for (auto _ : state) full(s, false);
  state.counters["sources"] = double(s.sources);
}
BENCHMARK(BM_InflateFullMapSize)->Arg(20)->Arg(40)->Arg(80)->Unit(benchmark::kMillisecond)->Iterations(1);

// ESDF after a frame change: the partition of n voxels appearing or
// disappearing (timed: the ESDF update only), incremental (Esdf::update) and
// the former box recompute (Esdf::update_box_recompute) on the same changes.
template <bool kIncremental>
void run_esdf(benchmark::State& state) {
  Scene& s = scene(40);
  const std::vector<VoxelIndex> patch = partition(s, int(state.range(0)));
  IndexBox domain;
  for (const VoxelIndex& v : patch) domain.extend(v);
  Esdf esdf(EsdfConfig{}, GridGeometry(kRes));
  esdf.compute_full(s.inflator, domain.expanded(60, 60, 60));
  bool present = false;
  size_t changed = 0, volume = 0, recomputed = 0, iterations = 0;
  std::vector<double> add_ms, remove_ms;  // thread CPU time per direction
  add_ms.reserve(1 << 16);
  remove_ms.reserve(1 << 16);
  auto cpu_ms = [] {
    timespec t{};
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
    return double(t.tv_sec) * 1e3 + double(t.tv_nsec) * 1e-6;
  };
  for (auto _ : state) {
    state.PauseTiming();
    const InflationUpdate& inf = toggle(s, patch, present);
    state.ResumeTiming();
    const double t0 = cpu_ms();
    const EsdfUpdate& up = kIncremental ? esdf.update(s.inflator, inf) : esdf.update_box_recompute(s.inflator, inf);
    const double t1 = cpu_ms();
    std::vector<double>& times = present ? add_ms : remove_ms;
    if (times.size() < times.capacity()) times.push_back(t1 - t0);
    changed += up.changed.size();
    volume += kIncremental ? esdf.last_stats().examined_voxels : size_t(up.recomputed.volume());
    recomputed += kIncremental ? esdf.last_stats().recomputed_voxels : size_t(up.recomputed.volume());
    ++iterations;
  }
  restore(s, patch, present);
  state.counters["changed_voxels"] = double(changed) / double(iterations);
  state.counters["examined_voxels"] = double(volume) / double(iterations);
  state.counters["recomputed_voxels"] = double(recomputed) / double(iterations);
  state.counters["esdf_B_per_voxel"] = double(esdf.memory_bytes()) / double(esdf.num_allocated_voxels());
  for (auto* times : {&add_ms, &remove_ms}) std::sort(times->begin(), times->end());
  if (!add_ms.empty()) state.counters["add_median_cpu_ms"] = add_ms[add_ms.size() / 2];
  if (!remove_ms.empty()) state.counters["remove_median_cpu_ms"] = remove_ms[remove_ms.size() / 2];
}
void BM_EsdfUpdateIncremental(benchmark::State& state) { run_esdf<true>(state); }
BENCHMARK(BM_EsdfUpdateIncremental)->Arg(64)->Arg(256)->Arg(1024)->Unit(benchmark::kMillisecond);
void BM_EsdfUpdateBox(benchmark::State& state) { run_esdf<false>(state); }
BENCHMARK(BM_EsdfUpdateBox)->Arg(64)->Arg(256)->Arg(1024)->Unit(benchmark::kMillisecond);

// Baseline: the ESDF of one whole level of the 40 x 40 m building from scratch.
void BM_EsdfFull(benchmark::State& state) {
  Scene& s = scene(40);
  IndexBox level = s.box;
  level.min.z = -2;
  level.max.z = kLevel - 2;
  Esdf esdf(EsdfConfig{}, GridGeometry(kRes));
  for (auto _ : state) esdf.compute_full(s.inflator, level);
  state.counters["voxels"] = double(level.volume());
  state.counters["esdf_B_per_voxel"] = double(esdf.memory_bytes()) / double(esdf.num_allocated_voxels());
}
BENCHMARK(BM_EsdfFull)->Unit(benchmark::kMillisecond)->Iterations(1);

}  // namespace
}  // namespace travexplorer

BENCHMARK_MAIN();
