#pragma once
/// Reference definitions the simulated segmenter's fast paths are checked
/// and benchmarked against.

#include <algorithm>
#include <cmath>
#include <span>

#include "travexplorer/semantics/simulated_perception.hpp"

namespace travexplorer::testing {

/// internal::count_instance_pixels one pixel at a time: a slot lookup, a box
/// update and a depth test per pixel.
template <typename SlotOf>
void count_instance_pixels_per_pixel(ImageView<int32_t> ids, ImageView<float> depth, SlotOf&& slot_of,
                                     std::span<internal::InstancePixels> out) {
  for (int v = 0; v < ids.height; ++v)
    for (int u = 0; u < ids.width; ++u) {
      const int s = slot_of(ids(u, v));
      if (s < 0) continue;
      internal::InstancePixels& p = out[size_t(s)];
      ++p.pixels;
      p.box.u0 = std::min(p.box.u0, u);
      p.box.u1 = std::max(p.box.u1, u + 1);
      p.box.v0 = std::min(p.box.v0, v);
      p.box.v1 = std::max(p.box.v1, v + 1);
      if (depth.empty()) continue;
      const float d = depth(u, v);
      if (d > 0.0f && std::isfinite(d)) {
        p.depth_sum += d;
        ++p.depth_n;
      }
    }
}

}  // namespace travexplorer::testing
