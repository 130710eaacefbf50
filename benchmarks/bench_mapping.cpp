/// Mapping benchmark: one depth frame into VoxelMap versus OctoMap's
/// insertPointCloud on the same points, in the same binary.
///
/// FROZEN SETTINGS — do not change, results are compared across commits:
/// sim::multi_room(), one 640x480 depth frame, HFOV 79 deg, camera at
/// (6.0, 2.0, 0.88) m looking along +y (yaw 90 deg, pitch 0), rendered once
/// with a 1000 m render range (so walls beyond 5 m give depth that the maps
/// clip); resolution 0.05 m, max range 5 m, p_hit 0.90, p_miss 0.48, clamping
/// 0.10 / 0.98, occupied at 0.80. Every iteration starts from an empty map
/// (cleared while the timer is paused, for both maps).
///
/// Counters on BM_IntegrateDepth compare the occupied voxel sets after one
/// frame: jaccard = |A n B| / |A u B| and recall_of_octomap = |A n B| / |B|
/// (A ours, B OctoMap's from the same points). The *_pushed counters are a
/// diagnostic only: OctoMap fed the endpoints pushed 1e-4 m of z-depth along
/// their rays, the boundary rule VoxelMap uses, to show where the two disagree.
///
/// BM_IntegrateDepthOffGrid / BM_OctomapInsertOffGrid: the same scene and
/// camera shifted by (0.013, 0.021, 0.017) m, so that no surface lies exactly
/// on a voxel boundary (as in real data). multi_room's faces all sit on the
/// 0.05 m grid, where OctoMap bins float-rounded endpoints to either side of
/// the face; the off-grid scene shows the agreement away from that degenerate
/// case. Both scenes are reported; neither replaces the other.
///
/// BM_IntegrateDepthSequence / BM_IntegrateDepthSequenceBaseline: VoxelMap
/// against testing::ReferenceDepthIntegrator (the previous implementation,
/// tests/support/reference_voxel_map.hpp) on the same 24 frames of a camera
/// turning as it walks along the middle room of multi_room (depth NaN beyond
/// 5 m as RgbdCamera renders it, pitch 0 and 0.3 rad alternating), integrated
/// in order into one map that starts empty (cleared while the timer is
/// paused); later frames update already observed voxels, as in an episode.
/// BM_IntegrateDepthBaseline is the reference on BM_IntegrateDepth's frame.
///
/// Run: build/benchmarks/bench_mapping --benchmark_repetitions=5
///      --benchmark_report_aggregates_only=true

#include <benchmark/benchmark.h>
#include <octomap/OcTree.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <vector>

#include "travexplorer/map/voxel_map.hpp"
#include "travexplorer/sim/box_world.hpp"
#include "support/reference_voxel_map.hpp"

namespace travexplorer {
namespace {

constexpr double kResolution = 0.05;
constexpr double kMaxRange = 5.0;

struct Scene {
  CameraIntrinsics K = CameraIntrinsics::from_hfov(640, 480, 79.0);
  Pose T = camera_pose({6.0, 2.0, 0.88}, 0.5 * std::numbers::pi, 0.0);
  std::vector<float> depth;
  octomap::Pointcloud cloud;         // every valid pixel's point, world frame
  octomap::Pointcloud cloud_pushed;  // the same, pushed as VoxelMap pushes hits (diagnostic)
  octomap::point3d origin;

  explicit Scene(const Vec3& offset = Vec3::Zero()) {
    sim::BoxWorld world = sim::multi_room();
    for (sim::Box& b : world.boxes) {
      b.min += offset;
      b.max += offset;
    }
    T.translation() += offset;
    depth = world.render_depth(K, T, 1000.0);
    const Vec3 o = T.translation();
    origin = octomap::point3d(float(o.x()), float(o.y()), float(o.z()));
    for (int v = 0; v < K.height; ++v)
      for (int u = 0; u < K.width; ++u) {
        const float z = depth[size_t(v) * K.width + u];
        if (!std::isfinite(z) || z <= 0.0f) continue;
        const Vec3f p = depth_point_world(T, K.ray(u, v), z);
        cloud.push_back(p.x(), p.y(), p.z());
        const Vec3f q = depth_ray_point_world(T, K.ray(u, v), double(z) + 1e-4).cast<float>();
        cloud_pushed.push_back(q.x(), q.y(), q.z());
      }
  }
  DepthImageView view() const { return {depth.data(), K.width, K.height}; }
};

const Scene& scene() {
  static const Scene s;
  return s;
}
const Scene& scene_off_grid() {
  static const Scene s(Vec3(0.013, 0.021, 0.017));
  return s;
}

VoxelMapConfig map_config() {
  VoxelMapConfig c;
  c.resolution_m = kResolution;
  c.max_range_m = kMaxRange;
  return c;  // p_hit 0.90, p_miss 0.48, clamping 0.10 / 0.98, occupied 0.80
}

void configure(octomap::OcTree& tree) {
  tree.setProbHit(0.90);
  tree.setProbMiss(0.48);
  tree.setClampingThresMin(0.10);
  tree.setClampingThresMax(0.98);
  tree.setOccupancyThres(0.80);
}

std::vector<uint64_t> occupied_keys(const VoxelMap& map) {
  std::vector<uint64_t> out;
  map.for_each_occupied([&](const VoxelIndex& v) { out.push_back(pack_index(v)); });
  std::sort(out.begin(), out.end());
  return out;
}

std::vector<uint64_t> occupied_keys(const octomap::OcTree& tree) {
  std::vector<uint64_t> out;
  for (auto it = tree.begin_leafs(), end = tree.end_leafs(); it != end; ++it) {
    if (!tree.isNodeOccupied(*it)) continue;
    const octomap::OcTreeKey k = it.getIndexKey();
    const int side = 1 << (16 - int(it.getDepth()));
    for (int z = 0; z < side; ++z)
      for (int y = 0; y < side; ++y)
        for (int x = 0; x < side; ++x)
          out.push_back(pack_index({int(k[0]) - 32768 + x, int(k[1]) - 32768 + y, int(k[2]) - 32768 + z}));
  }
  std::sort(out.begin(), out.end());
  return out;
}

size_t intersection_size(const std::vector<uint64_t>& a, const std::vector<uint64_t>& b) {
  size_t n = 0;
  for (size_t i = 0, j = 0; i < a.size() && j < b.size();) {
    if (a[i] < b[j])
      ++i;
    else if (b[j] < a[i])
      ++j;
    else {
      ++n;
      ++i;
      ++j;
    }
  }
  return n;
}

void integrate_depth_bench(benchmark::State& state, const Scene& s) {
  VoxelMap map(map_config());
  map.integrate_depth(s.view(), s.K, s.T);  // warm the scratch buffers
  for (auto _ : state) {
    state.PauseTiming();
    map.clear();
    state.ResumeTiming();
    const OccupancyUpdate& up = map.integrate_depth(s.view(), s.K, s.T);
    benchmark::DoNotOptimize(up.became_occupied.data());
  }

  // Agreement with OctoMap after one frame (outside the timed loop).
  octomap::OcTree tree(kResolution), tree_pushed(kResolution);
  configure(tree);
  configure(tree_pushed);
  tree.insertPointCloud(s.cloud, s.origin, kMaxRange);
  tree_pushed.insertPointCloud(s.cloud_pushed, s.origin, kMaxRange);
  const std::vector<uint64_t> ours = occupied_keys(map), theirs = occupied_keys(tree),
                              theirs_pushed = occupied_keys(tree_pushed);
  const size_t both = intersection_size(ours, theirs);
  const size_t both_pushed = intersection_size(ours, theirs_pushed);
  state.counters["occupied_ours"] = double(ours.size());
  state.counters["occupied_octomap"] = double(theirs.size());
  state.counters["jaccard"] = double(both) / double(ours.size() + theirs.size() - both);
  state.counters["recall_of_octomap"] = double(both) / double(theirs.size());
  state.counters["jaccard_pushed"] = double(both_pushed) / double(ours.size() + theirs_pushed.size() - both_pushed);
  state.counters["recall_of_octomap_pushed"] = double(both_pushed) / double(theirs_pushed.size());
  state.counters["points"] = double(s.cloud.size());
  state.counters["free_voxels"] = double(map.num_known() - ours.size());
}
void BM_IntegrateDepth(benchmark::State& state) { integrate_depth_bench(state, scene()); }
void BM_IntegrateDepthOffGrid(benchmark::State& state) { integrate_depth_bench(state, scene_off_grid()); }
BENCHMARK(BM_IntegrateDepth)->Unit(benchmark::kMillisecond);

void octomap_insert_bench(benchmark::State& state, const Scene& s) {
  octomap::OcTree tree(kResolution);
  configure(tree);
  for (auto _ : state) {
    state.PauseTiming();
    tree.clear();
    state.ResumeTiming();
    tree.insertPointCloud(s.cloud, s.origin, kMaxRange);
    benchmark::DoNotOptimize(tree.size());
  }
  state.counters["points"] = double(s.cloud.size());
}
void BM_OctomapInsert(benchmark::State& state) { octomap_insert_bench(state, scene()); }
void BM_OctomapInsertOffGrid(benchmark::State& state) { octomap_insert_bench(state, scene_off_grid()); }
BENCHMARK(BM_OctomapInsert)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_IntegrateDepthOffGrid)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_OctomapInsertOffGrid)->Unit(benchmark::kMillisecond);

void BM_IntegrateDepthBaseline(benchmark::State& state) {
  const Scene& s = scene();
  const VoxelMap like(map_config());
  testing::ReferenceDepthIntegrator ref(like);
  ref.integrate_depth(s.view(), s.K, s.T);
  for (auto _ : state) {
    state.PauseTiming();
    ref.clear();
    state.ResumeTiming();
    const OccupancyUpdate& up = ref.integrate_depth(s.view(), s.K, s.T);
    benchmark::DoNotOptimize(up.became_occupied.data());
  }
}
BENCHMARK(BM_IntegrateDepthBaseline)->Unit(benchmark::kMillisecond);

struct Sequence {
  static constexpr int kFrames = 24;
  CameraIntrinsics K = CameraIntrinsics::from_hfov(640, 480, 79.0);
  std::vector<Pose> poses;
  std::vector<std::vector<float>> depth;
  Sequence() {
    const sim::BoxWorld world = sim::multi_room();
    for (int i = 0; i < kFrames; ++i) {
      const Vec3 p(6.0, 1.5 + 0.28 * i, 0.88);
      poses.push_back(camera_pose(p, 0.5 * std::numbers::pi + 0.45 * i, (i % 2) ? 0.3 : 0.0));
      depth.push_back(world.render_depth(K, poses.back(), 5.0));
    }
  }
  DepthImageView view(int i) const { return {depth[size_t(i)].data(), K.width, K.height}; }
};
const Sequence& sequence() {
  static const Sequence s;
  return s;
}

template <typename Map>
void integrate_sequence_bench(benchmark::State& state, Map& map) {
  const Sequence& s = sequence();
  for (int i = 0; i < Sequence::kFrames; ++i) map.integrate_depth(s.view(i), s.K, s.poses[size_t(i)]);
  for (auto _ : state) {
    state.PauseTiming();
    map.clear();
    state.ResumeTiming();
    for (int i = 0; i < Sequence::kFrames; ++i) {
      const OccupancyUpdate& up = map.integrate_depth(s.view(i), s.K, s.poses[size_t(i)]);
      benchmark::DoNotOptimize(up.became_occupied.data());
    }
  }
  state.SetItemsProcessed(int64_t(state.iterations()) * Sequence::kFrames);
}
void BM_IntegrateDepthSequence(benchmark::State& state) {
  VoxelMap map(map_config());
  integrate_sequence_bench(state, map);
  // Per frame: blocks split into octants, blocks found all free, voxels
  // projected one by one.
  const Sequence& s = sequence();
  map.clear();
  double tested = 0.0, free = 0.0, voxels = 0.0;
  for (int i = 0; i < Sequence::kFrames; ++i) {
    map.integrate_depth(s.view(i), s.K, s.poses[size_t(i)]);
    tested += double(map.last_stats().blocks_tested) / Sequence::kFrames;
    free += double(map.last_stats().blocks_free) / Sequence::kFrames;
    voxels += double(map.last_stats().voxels_tested) / Sequence::kFrames;
  }
  state.counters["voxels_tested"] = voxels;
  state.counters["blocks_tested"] = tested;
  state.counters["blocks_free"] = free;
}
void BM_IntegrateDepthSequenceBaseline(benchmark::State& state) {
  const VoxelMap like(map_config());
  testing::ReferenceDepthIntegrator ref(like);
  integrate_sequence_bench(state, ref);
}
BENCHMARK(BM_IntegrateDepthSequence)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_IntegrateDepthSequenceBaseline)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace travexplorer

BENCHMARK_MAIN();
