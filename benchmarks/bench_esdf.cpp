// ESDF update per exploration frame: the incremental Esdf::update against
// its reference (Esdf::update_reference: the same method with d_A and d_R
// materialised per tile, same results) and the former box recompute
// (Esdf::update_box_recompute), on the same frames in one run.
//
// FROZEN SETTINGS -- do not change; figures in the docs compare against them.
//   World sim::multi_room(); resolution 0.05 m; VoxelMap,
//   Traversability (geometric mode), Inflator and Esdf configs at their
//   defaults (ESDF cap 1.0 m). Camera from_hfov(640, 480, 79 deg), 5 m range,
//   0.88 m above the support point, pitch 0. The robot walks the waypoints
//   of kRoute (through the doors of every room) in 0.25 m steps, one frame
//   per step, heading = direction of travel + 0.6 sin(0.7 k) rad (a looking
//   sweep). Each frame runs the real pipeline (integrate_depth,
//   update_geometric, inflator update, apply_inflation); the net source flips
//   of every frame are recorded. The stages are called one by one, in
//   TraversableMapper's order, not through the mapper: the flips are read
//   between the inflator's update and apply_inflation, and the frozen frames
//   were recorded without the footprint and update_support stages the
//   mapper runs.
//   Timed: only the ESDF update. The recorded flips are replayed on a fresh
//   inflator frame by frame along the route (after the last frame the
//   inflator and the ESDF restart empty, untimed), so every iteration is one
//   real exploration frame; both benchmarks replay the same sequence.
//   Counters: means per frame, and the median / 90th percentile of the
//   per-frame thread CPU time of the ESDF update.
// Run: build/benchmarks/bench_esdf --benchmark_repetitions=3 --benchmark_report_aggregates_only=true

#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <ctime>
#include <memory>
#include <span>
#include <vector>

#include "travexplorer/map/esdf.hpp"
#include "travexplorer/map/incremental_inflator.hpp"
#include "travexplorer/map/traversability_layer.hpp"
#include "travexplorer/map/voxel_map.hpp"
#include "travexplorer/sim/box_world.hpp"
#include "support/route.hpp"

namespace travexplorer {
namespace {

const Vec3 kRoute[] = {{6.0, 2.0, 0}, {6.0, 7.5, 0}, {9.0, 7.5, 0}, {10.0, 5.5, 0}, {10.0, 2.5, 0},
                       {6.0, 2.5, 0}, {2.0, 2.5, 0}, {2.0, 5.5, 0}, {2.0, 7.5, 0}};

struct FrameFlips {
  std::vector<VoxelIndex> voxels;  ///< voxels whose source status flipped in this frame
  std::vector<uint8_t> after;      ///< their status after the frame
  size_t became_occupied = 0;
  size_t inflation_changes = 0;
};

struct Sequence {
  Sequence() {
    const sim::BoxWorld w = sim::multi_room();
    const CameraIntrinsics K = CameraIntrinsics::from_hfov(640, 480, 79.0);
    VoxelMap map;
    TraversabilityLayer trav(TraversabilityConfig{}, map.geometry());
    IncrementalInflator inflator(InflatorConfig{}, map.geometry());
    std::vector<VoxelIndex> listed;
    std::vector<uint8_t> before;
    for (const testing::RoutePose& pose : testing::route_poses(kRoute)) {
      const Vec3& support = pose.support;
      const Pose& T = pose.T_world_camera;
      const std::vector<float> depth = w.render_depth(K, T, 5.0);
      const OccupancyUpdate& occ = map.integrate_depth(DepthImageView{depth.data(), K.width, K.height}, K, T);
      trav.update_geometric(map, map.last_points_world(), support);
      const TraversabilityUpdate& cand = trav.pending_candidates();
      listed.clear();
      for (const auto* list :
           {&occ.became_occupied, &occ.became_unoccupied, &cand.became_candidate, &cand.lost_candidate})
        listed.insert(listed.end(), list->begin(), list->end());
      std::sort(listed.begin(), listed.end(),
                [](const VoxelIndex& p, const VoxelIndex& q) { return pack_index(p) < pack_index(q); });
      listed.erase(std::unique(listed.begin(), listed.end()), listed.end());
      before.clear();
      for (const VoxelIndex& v : listed) before.push_back(inflator.is_source(v));
      const InflationUpdate& inf = inflator.update(map, trav, occ, cand);
      FrameFlips f;
      f.became_occupied = occ.became_occupied.size();
      f.inflation_changes = inf.became_inflated.size() + inf.became_uninflated.size();
      for (size_t i = 0; i < listed.size(); ++i) {
        const bool now = inflator.is_source(listed[i]);
        if (now == bool(before[i])) continue;
        f.voxels.push_back(listed[i]);
        f.after.push_back(now);
      }
      trav.apply_inflation(inflator, trav.pending_candidates(), inf);
      frames.push_back(std::move(f));
    }
  }
  std::vector<FrameFlips> frames;
};

const Sequence& sequence() {
  static const Sequence s;
  return s;
}

// Replays the recorded source flips on its own inflator, frame by frame.
class Replay {
 public:
  Replay() : inflator_(InflatorConfig{}, GridGeometry(0.05)) {}
  /// Applies frame `i` forward; returns the inflation update.
  const InflationUpdate& apply(size_t i) {
    const FrameFlips& f = sequence().frames[i];
    for (size_t k = 0; k < f.voxels.size(); ++k) status_.at(f.voxels[k]) = f.after[k];
    return inflator_.update({std::span<const VoxelIndex>(f.voxels)},
                            [&](const VoxelIndex& v) { return status_.get(v) != 0; });
  }
  [[nodiscard]] const IncrementalInflator& inflator() const { return inflator_; }

 private:
  IncrementalInflator inflator_;
  BlockGrid<uint8_t> status_{0};
};

double thread_cpu_ms() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return double(t.tv_sec) * 1e3 + double(t.tv_nsec) * 1e-6;
}

// Every iteration is the next frame of the route; after the last frame the
// inflator and the ESDF restart empty (untimed), so only forward exploration
// frames are timed.
enum class Method { kIncremental, kReference, kBox };

template <Method kMethod>
void run_frames(benchmark::State& state) {
  constexpr bool kIncremental = kMethod != Method::kBox;
  const Sequence& seq = sequence();
  auto replay = std::make_unique<Replay>();
  auto esdf = std::make_unique<Esdf>(EsdfConfig{}, GridGeometry(0.05));
  size_t next = 0;
  size_t changed = 0, examined = 0, recomputed = 0, inflation = 0, iterations = 0, in_band = 0, raised = 0;
  std::vector<double> cpu_ms;
  cpu_ms.reserve(1 << 16);
  for (auto _ : state) {
    state.PauseTiming();
    if (next == seq.frames.size()) {
      replay = std::make_unique<Replay>();
      esdf = std::make_unique<Esdf>(EsdfConfig{}, GridGeometry(0.05));
      next = 0;
    }
    const InflationUpdate& inf = replay->apply(next++);
    state.ResumeTiming();
    const double t0 = thread_cpu_ms();
    const EsdfUpdate& up = kMethod == Method::kIncremental ? esdf->update(replay->inflator(), inf)
                           : kMethod == Method::kReference ? esdf->update_reference(replay->inflator(), inf)
                                                           : esdf->update_box_recompute(replay->inflator(), inf);
    const double t1 = thread_cpu_ms();
    benchmark::DoNotOptimize(up.changed.data());
    if (cpu_ms.size() < cpu_ms.capacity()) cpu_ms.push_back(t1 - t0);
    changed += up.changed.size();
    for (const VoxelIndex& v : up.changed) in_band += v.z >= -1 && v.z <= 18;
    examined += kIncremental ? esdf->last_stats().examined_voxels : size_t(up.recomputed.volume());
    recomputed += kIncremental ? esdf->last_stats().recomputed_voxels : size_t(up.recomputed.volume());
    raised += kIncremental ? esdf->last_stats().raised_voxels : 0;
    inflation += inf.became_inflated.size() + inf.became_uninflated.size();
    ++iterations;
  }
  const double n = double(iterations);
  state.counters["changed_voxels"] = double(changed) / n;
  state.counters["examined_voxels"] = double(examined) / n;
  state.counters["recomputed_voxels"] = double(recomputed) / n;
  state.counters["inflation_changes"] = double(inflation) / n;
  if (kIncremental) state.counters["raised_voxels"] = double(raised) / n;
  // Changed voxels from the support layer (k = -1) to 0.9 m above it.
  state.counters["changed_in_body_band"] = double(in_band) / n;
  std::sort(cpu_ms.begin(), cpu_ms.end());
  if (!cpu_ms.empty()) {
    state.counters["median_cpu_ms"] = cpu_ms[cpu_ms.size() / 2];
    state.counters["p90_cpu_ms"] = cpu_ms[cpu_ms.size() * 9 / 10];
  }
}

void BM_EsdfFramesIncremental(benchmark::State& state) { run_frames<Method::kIncremental>(state); }
BENCHMARK(BM_EsdfFramesIncremental)->Unit(benchmark::kMillisecond)->Iterations(321);

void BM_EsdfFramesReference(benchmark::State& state) { run_frames<Method::kReference>(state); }
BENCHMARK(BM_EsdfFramesReference)->Unit(benchmark::kMillisecond)->Iterations(321);

void BM_EsdfFramesBox(benchmark::State& state) { run_frames<Method::kBox>(state); }
BENCHMARK(BM_EsdfFramesBox)->Unit(benchmark::kMillisecond)->Iterations(321);

// The recorded sequence itself (one iteration; counters only).
void BM_EsdfFrameSequenceStats(benchmark::State& state) {
  const Sequence& seq = sequence();
  for (auto _ : state) benchmark::DoNotOptimize(seq.frames.data());
  double occupied = 0, flips = 0, inflation = 0;
  for (const FrameFlips& f : seq.frames) {
    occupied += double(f.became_occupied);
    flips += double(f.voxels.size());
    inflation += double(f.inflation_changes);
  }
  const double n = double(seq.frames.size());
  state.counters["frames"] = n;
  state.counters["became_occupied_per_frame"] = occupied / n;
  state.counters["source_flips_per_frame"] = flips / n;
  state.counters["inflation_changes_per_frame"] = inflation / n;
}
BENCHMARK(BM_EsdfFrameSequenceStats)->Iterations(1);

}  // namespace
}  // namespace travexplorer

BENCHMARK_MAIN();
