// Traversable frontier update (Sec. III-C): incremental update around B_m^t
// vs full re-extraction, after integrating one 640x480 frame into a
// multi-room map.
//
// FROZEN SETTINGS -- do not change; figures in the docs compare against them.
//   World sim::multi_room(); resolution 0.05 m; VoxelMap, Traversability
//   (geometric mode), Inflator and Frontier configs at their defaults.
//   Camera from_hfov(640, 480, 79 deg), 5 m range, height 0.88 m above the
//   support point, pitch 0. Map A: standing points x 1.5, 4.5, 7.5 by
//   y 1.5, 6, 8.5 plus (10.5, 8.5), 8 headings each (45 deg steps); the room
//   at x > 9.5, y < 5 is unseen. Frame: from (10.5, 3.5) yaw -1.2 rad into
//   that room; map B = A + this frame. The inputs are the M_trav change
//   sets A -> B and B -> A (the reverse lists on a second layer), applied
//   alternately, so every iteration is one real incremental update.
//   BM_FrontierFull: extract_full on map B.
//   BM_Frontier3dCells / BM_Frontier3dCellsPerVoxel: the frontier3d
//   baseline's cell scan on map B's occupancy, block-wise (the library) vs
//   per voxel through VoxelMap::state (the definition, as before session 8).
// Run: build/benchmarks/bench_frontier --benchmark_repetitions=3 --benchmark_report_aggregates_only=true

#include <benchmark/benchmark.h>

#include <memory>
#include <vector>

#include "travexplorer/frontier/baseline_frontiers.hpp"
#include "travexplorer/frontier/frontier_manager.hpp"
#include "travexplorer/map/traversable_mapper.hpp"
#include "travexplorer/sim/box_world.hpp"
#include "support/reference_frontiers.hpp"

namespace travexplorer {
namespace {

/// The explorer's map pipeline (TraversableMapper) on box-world frames, m = g.
struct Mapper {
  const TraversableUpdate& frame(const sim::BoxWorld& w, const CameraIntrinsics& K, const Vec3& support, double yaw) {
    const Pose T = camera_pose(support + Vec3(0, 0, 0.88), yaw, 0.0);
    const std::vector<float> depth = w.render_depth(K, T, 5.0);
    MapperFrame f;
    f.depth = DepthImageView{depth.data(), K.width, K.height};
    f.K = K;
    f.T_world_camera = T;
    f.feet_world = support;
    return *mapper.integrate(f).traversable;
  }
  [[nodiscard]] const VoxelMap& map() const { return mapper.map(); }
  [[nodiscard]] const TraversabilityLayer& trav() const { return mapper.traversability(); }
  TraversableMapper mapper{TraversableMapperConfig{}};
};

std::vector<Vec3> standing_points() {
  std::vector<Vec3> out;
  for (double x : {1.5, 4.5, 7.5})
    for (double y : {1.5, 6.0, 8.5}) out.emplace_back(x, y, 0.0);
  out.emplace_back(10.5, 8.5, 0.0);
  return out;
}

struct Fixture {
  Fixture() {
    const sim::BoxWorld w = sim::multi_room();
    const CameraIntrinsics K = CameraIntrinsics::from_hfov(640, 480, 79.0);
    for (Mapper* m : {&a, &b})
      for (const Vec3& p : standing_points())
        for (int k = 0; k < 8; ++k) m->frame(w, K, p, k * M_PI / 4);
    const TraversableUpdate& u = b.frame(w, K, Vec3(10.5, 3.5, 0), -1.2);
    forward.became_traversable = u.became_traversable;
    forward.became_untraversable = u.became_untraversable;
    forward.updated = u.updated;
    backward.became_traversable = u.became_untraversable;
    backward.became_untraversable = u.became_traversable;
    backward.updated = u.updated;
  }
  Mapper a, b;  ///< map A and map B = A + one frame
  TraversableUpdate forward, backward;
};

Fixture& fixture() {
  static Fixture f;
  return f;
}

void BM_FrontierIncremental(benchmark::State& state) {
  Fixture& f = fixture();
  FrontierManager probe(FrontierConfig{}, f.a.map().geometry());  // counters of the A -> B step
  probe.extract_full(f.a.trav());
  probe.update(f.b.trav(), f.forward);
  FrontierManager m(FrontierConfig{}, f.a.map().geometry());
  m.extract_full(f.a.trav());
  bool on_b = false;
  for (auto _ : state) {
    if (!on_b)
      m.update(f.b.trav(), f.forward);
    else
      m.update(f.a.trav(), f.backward);
    on_b = !on_b;
    benchmark::DoNotOptimize(m.clusters().data());
  }
  state.counters["changed_voxels"] =
      double(f.forward.became_traversable.size() + f.forward.became_untraversable.size());
  state.counters["clusters_B"] = double(probe.clusters().size());
  state.counters["evaluated"] = double(probe.last_stats().evaluated);
  state.counters["grown_cells"] = double(probe.last_stats().grown_cells);
  state.counters["removed"] = double(probe.last_stats().removed);
}
BENCHMARK(BM_FrontierIncremental)->Unit(benchmark::kMicrosecond);

void BM_FrontierFull(benchmark::State& state) {
  Fixture& f = fixture();
  FrontierManager m(FrontierConfig{}, f.b.map().geometry());
  for (auto _ : state) {
    m.extract_full(f.b.trav());
    benchmark::DoNotOptimize(m.clusters().data());
  }
  state.counters["clusters_B"] = double(m.clusters().size());
  state.counters["evaluated"] = double(m.last_stats().evaluated);
}
BENCHMARK(BM_FrontierFull)->Unit(benchmark::kMicrosecond);

void BM_Frontier3dCells(benchmark::State& state) {
  Fixture& f = fixture();
  std::vector<VoxelIndex> cells;
  for (auto _ : state) {
    unconstrained_3d_frontier_cells(f.b.map(), cells);
    benchmark::DoNotOptimize(cells.data());
  }
  state.counters["cells"] = double(cells.size());
  state.counters["blocks"] = double(f.b.map().cells().num_blocks());
}
BENCHMARK(BM_Frontier3dCells)->Unit(benchmark::kMicrosecond);

/// The baseline: the voxel definition, one VoxelMap::state lookup per voxel
/// and neighbour.
void BM_Frontier3dCellsPerVoxel(benchmark::State& state) {
  Fixture& f = fixture();
  std::vector<VoxelIndex> cells;
  for (auto _ : state) {
    testing::unconstrained_3d_frontier_cells_per_voxel(f.b.map(), cells);
    benchmark::DoNotOptimize(cells.data());
  }
  state.counters["cells"] = double(cells.size());
}
BENCHMARK(BM_Frontier3dCellsPerVoxel)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace travexplorer

BENCHMARK_MAIN();
