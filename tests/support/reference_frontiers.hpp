#pragma once
/// Reference definitions the library's fast frontier scans are checked and
/// benchmarked against.

#include <vector>

#include "travexplorer/map/voxel_map.hpp"

namespace travexplorer::testing {

/// The unconstrained 3-D frontier cells by definition: every free voxel with
/// an unknown 6-neighbour, in for_each_known order, each voxel and neighbour
/// looked up through VoxelMap::state (one block-table lookup each).
inline void unconstrained_3d_frontier_cells_per_voxel(const VoxelMap& map, std::vector<VoxelIndex>& out) {
  out.clear();
  static constexpr VoxelIndex kN6[6] = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
  map.for_each_known([&](const VoxelIndex& v, float) {
    if (map.state(v) != VoxelState::Free) return;
    for (const VoxelIndex& n : kN6)
      if (map.state(v + n) == VoxelState::Unknown) {
        out.push_back(v);
        return;
      }
  });
}

}  // namespace travexplorer::testing
