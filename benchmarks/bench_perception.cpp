// The simulated segmenter's per-instance mask (SIMULATION backend, issue #22).
//
// Frozen settings -- do not change, or results stop being comparable:
//   image 640 x 480; one instance: an ellipse of 120 x 90 px centred at
//   (400, 260) with a ragged edge (every 7th boundary pixel dropped);
//   erosion radius 2 (the `paper` preset draws 1 or 2).
// BM_InstanceMask/0 is the baseline, what segment() did before: the
// instance's pixels written, eroded and counted over the whole image (with
// today's row-major erosion passes);
// /1 visits only the instance's bounding box (internal::erode_mask with the
// box), as SimulatedSegmenter::segment does. Same mask, same count (tested:
// ErodeMask.VisitingOnlyTheBoxOfTheMaskGivesTheFullImageResult).
// BM_CountInstancePixels: the per-frame pixel count, box and depth sum of
// every instance on a 640 x 480 id image of 24 rectangles (ids 0..23, 2..6 m
// depth, background -1). Arg 0 is the baseline, one slot lookup and box
// update per pixel (the former loop, testing::count_instance_pixels_per_pixel); Arg 1 is
// internal::count_instance_pixels (runs of one id). Same counts (tested:
// CountInstancePixels.RunsGiveThePerPixelCountsBoxesAndDepthSums).
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "travexplorer/semantics/simulated_perception.hpp"
#include "support/reference_perception.hpp"

namespace {

using namespace travexplorer;

constexpr int kW = 640, kH = 480, kId = 7, kRadius = 2;

struct Ids {
  std::vector<int32_t> ids = std::vector<int32_t>(size_t(kW) * kH, -1);
  internal::PixelBox box{kW, kH, 0, 0};
  Ids() {
    int edge = 0;
    for (int v = 0; v < kH; ++v)
      for (int u = 0; u < kW; ++u) {
        const double x = (u - 400) / 60.0, y = (v - 260) / 45.0, q = x * x + y * y;
        if (q > 1.0 || (q > 0.9 && ++edge % 7 == 0)) continue;
        ids[size_t(v) * kW + u] = kId;
        box.u0 = std::min(box.u0, u);
        box.v0 = std::min(box.v0, v);
        box.u1 = std::max(box.u1, u + 1);
        box.v1 = std::max(box.v1, v + 1);
      }
  }
};

const Ids& ids() {
  static const Ids i;
  return i;
}

void BM_InstanceMask(benchmark::State& state) {
  const Ids& in = ids();
  const bool box_only = state.range(0) == 1;
  const internal::PixelBox whole{0, 0, kW, kH};
  const internal::PixelBox& box = box_only ? in.box : whole;
  internal::ErodeScratch scratch;
  size_t left = 0;
  for (auto _ : state) {
    Mask m(kW, kH);
    for (int v = box.v0; v < box.v1; ++v)
      for (int u = box.u0; u < box.u1; ++u) m(u, v) = in.ids[size_t(v) * kW + u] == kId;
    left = internal::erode_mask(m, kRadius, box, scratch);
    benchmark::DoNotOptimize(m.data.data());
  }
  state.counters["pixels_left"] = double(left);
}
BENCHMARK(BM_InstanceMask)->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond);

struct Frame {
  std::vector<int32_t> ids = std::vector<int32_t>(size_t(kW) * kH, -1);
  std::vector<float> depth = std::vector<float>(size_t(kW) * kH, 0.0f);
  Frame() {
    for (int32_t id = 0; id < 24; ++id) {
      const int u0 = (id % 6) * 100 + 10, v0 = (id / 6) * 115 + 10, w = 40 + 9 * (id % 5), h = 30 + 11 * (id % 7);
      for (int v = v0; v < std::min(kH, v0 + h); ++v)
        for (int u = u0; u < std::min(kW, u0 + w); ++u) ids[size_t(v) * kW + u] = id;
    }
    for (size_t i = 0; i < depth.size(); ++i) depth[i] = 2.0f + float(i % 4001) * 1e-3f;
  }
};

const Frame& frame() {
  static const Frame f;
  return f;
}

void BM_CountInstancePixels(benchmark::State& state) {
  const Frame& f = frame();
  const ImageView<int32_t> ids{f.ids.data(), kW, kH};
  const ImageView<float> depth{f.depth.data(), kW, kH};
  auto slot_of = [](int32_t id) { return id >= 0 && id < 24 ? int(id) : -1; };
  std::vector<internal::InstancePixels> counts(24);
  const bool runs = state.range(0) == 1;
  for (auto _ : state) {
    std::fill(counts.begin(), counts.end(), internal::InstancePixels{});
    if (runs) {
      internal::count_instance_pixels(ids, depth, slot_of, std::span<internal::InstancePixels>(counts));
    } else {
      testing::count_instance_pixels_per_pixel(ids, depth, slot_of, std::span<internal::InstancePixels>(counts));
    }
    benchmark::DoNotOptimize(counts.data());
  }
  state.counters["pixels_0"] = double(counts[0].pixels);
}
BENCHMARK(BM_CountInstancePixels)->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
