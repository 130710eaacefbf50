#include "travexplorer/frontier/baseline_frontiers.hpp"

#include <cmath>

#include "travexplorer/map/voxel_map.hpp"

namespace travexplorer {

void projected_2d_frontier_cells(const VoxelMap& map, double floor_z_m, double band_min_m, double band_max_m,
                                 std::vector<VoxelIndex>& out) {
  out.clear();
  const GridGeometry& g = map.geometry();
  const double r = g.resolution_m();
  IndexBox known;
  for (const auto& b : map.cells().blocks()) {
    constexpr int S = BlockGrid<VoxelMap::Cell>::kSide;
    known.extend(VoxelIndex{b->index.x * S, b->index.y * S, b->index.z * S});
    known.extend(VoxelIndex{b->index.x * S + S - 1, b->index.y * S + S - 1, b->index.z * S + S - 1});
  }
  if (known.empty()) return;
  // Layers k with centre (k + 0.5) r in (floor + band_min, floor + band_max].
  const int k_lo = int(std::floor((floor_z_m + band_min_m) / r - 0.5)) + 1;
  const int k_hi = int(std::floor((floor_z_m + band_max_m) / r - 0.5));
  const int support_k = g.index_of(Vec3(0, 0, floor_z_m - 1e-3)).z;
  const int nx = known.max.x - known.min.x + 3, ny = known.max.y - known.min.y + 3;  // one unknown ring
  enum : uint8_t { kUnknown = 0, kFree = 1, kOccupied = 2 };
  std::vector<uint8_t> grid(size_t(nx) * size_t(ny), kUnknown);
  for (int y = known.min.y; y <= known.max.y; ++y)
    for (int x = known.min.x; x <= known.max.x; ++x) {
      uint8_t s = kUnknown;
      for (int k = k_lo; k <= k_hi && s != kOccupied; ++k) {
        const VoxelState st = map.state({x, y, k});
        if (st == VoxelState::Occupied)
          s = kOccupied;
        else if (st == VoxelState::Free)
          s = kFree;
      }
      grid[size_t(y - known.min.y + 1) * nx + size_t(x - known.min.x + 1)] = s;
    }
  for (int j = 1; j + 1 < ny; ++j)
    for (int i = 1; i + 1 < nx; ++i) {
      const size_t c = size_t(j) * nx + size_t(i);
      if (grid[c] != kFree) continue;
      if (grid[c - 1] == kUnknown || grid[c + 1] == kUnknown || grid[c - nx] == kUnknown || grid[c + nx] == kUnknown)
        out.push_back({i - 1 + known.min.x, j - 1 + known.min.y, support_k});
    }
}

void unconstrained_3d_frontier_cells(const VoxelMap& map, std::vector<VoxelIndex>& out) {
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

}  // namespace travexplorer
