// Frame rate of the simulator's RGB-D + instance camera (issue #3 target:
// >= 100 frames/s for all three images on 2 cores, 3-floor building).
//
// Frozen settings -- do not change, or results stop being comparable:
//   building: generate_building(num_floors = 3, defaults otherwise), seed 2024
//   camera: 640x480, HFOV 79 deg, depth 0.0-5.0 m, max_ray 60 m
//   views: every stair waypoint + 0.88 m, yaw k*60 deg (k = 0..5), pitch 0, cycled
// BM_RenderFrame/threads:2/colour:1 is the target; /threads:1 is the same
// renderer on one core, the baseline that shows the row-parallel speed-up;
// /colour:0 renders depth and instance ids only (what the episode runner
// needs with the simulated perception), beside its baseline /colour:1.
#include <benchmark/benchmark.h>

#include <ctime>
#include <numbers>

#include "travexplorer/sim/building_generator.hpp"
#include "travexplorer/sim/rgbd_camera.hpp"

namespace {

using namespace travexplorer;
using namespace travexplorer::sim;

const Building& building() {
  static const Building b = [] {
    BuildingConfig cfg;
    cfg.num_floors = 3;
    return generate_building(cfg, 2024);
  }();
  return b;
}

std::vector<Pose> views(const Building& b) {
  std::vector<Pose> out;
  for (const StairInfo& st : b.stairs)
    for (const Vec3& p : st.path)
      for (int k = 0; k < 6; ++k) out.push_back(camera_pose(p + Vec3(0, 0, 0.88), k * std::numbers::pi / 3, 0.0));
  return out;
}

/// range(0): threads; range(1): 1 = the RGB image too, 0 = depth and instance ids only.
void BM_RenderFrame(benchmark::State& state) {
  const Building& b = building();
  // /uncapped:1 lets Embree choose its kernels (AVX-512 where the CPU has it):
  // what the pinned kernels (kEmbreeDeviceConfig) cost beside /uncapped:0.
  const RayTracer tracer(b.scene, state.range(2) != 0 ? "threads=1" : kEmbreeDeviceConfig);
  RgbdCameraConfig cfg;
  cfg.num_threads = int(state.range(0));
  cfg.colour = state.range(1) != 0;
  RgbdCamera camera(tracer, cfg);
  const std::vector<Pose> poses = views(b);
  RgbdFrame frame;
  size_t i = 0;
  const std::clock_t cpu0 = std::clock();  // process CPU time, all threads
  for (auto _ : state) {
    camera.render(poses[i++ % poses.size()], frame);
    benchmark::DoNotOptimize(frame.depth_m.data());
    benchmark::DoNotOptimize(frame.instance.data());
    benchmark::DoNotOptimize(frame.rgb.data());
  }
  state.counters["fps"] = benchmark::Counter(double(state.iterations()), benchmark::Counter::kIsRate);
  // CPU time of all rendering threads per frame: on a loaded machine the wall
  // clock is not the renderer's cost, this is (frames/s on N idle cores ~ N*1000/cpu_ms).
  state.counters["cpu_ms_per_frame"] =
      1000.0 * double(std::clock() - cpu0) / CLOCKS_PER_SEC / double(state.iterations());
  state.counters["triangles"] = double(b.scene.triangles().size());
}
BENCHMARK(BM_RenderFrame)
    ->ArgNames({"threads", "colour", "uncapped"})
    ->Args({1, 1, 0})
    ->Args({2, 1, 0})
    ->Args({1, 0, 0})
    ->Args({2, 0, 0})
    ->Args({1, 0, 1})
    ->Args({2, 0, 1})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
