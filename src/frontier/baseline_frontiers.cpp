#include "travexplorer/frontier/baseline_frontiers.hpp"

#include <cmath>

#include "travexplorer/core/voxel_grid.hpp"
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
  // A free voxel with an unknown 6-neighbour, in the order of for_each_known
  // (blocks in allocation order, voxels by offset). Block by block: the
  // neighbours inside the block are read from its array, those across a face
  // from the six face neighbours' arrays, looked up once per block (a missing
  // block is unknown space).
  using Grid = BlockGrid<VoxelMap::Cell>;
  constexpr int S = Grid::kSide, M = Grid::kMask, B = Grid::kBits;
  constexpr int kStride[3] = {1, S, S * S};
  static constexpr VoxelIndex kFace[6] = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
  const Grid& grid = map.cells();
  auto unknown = [](const VoxelMap::Cell* data, int offset) {
    return data == nullptr || data[offset] == VoxelMap::kUnknown;
  };
  for (const auto& block : grid.blocks()) {
    const VoxelMap::Cell* self = block->data.data();
    const VoxelMap::Cell* face[6];
    for (int f = 0; f < 6; ++f) {
      const Grid::Block* n = grid.find_block(block->index + kFace[f]);
      face[f] = n ? n->data.data() : nullptr;
    }
    for (int o = 0; o < Grid::kVoxelsPerBlock; ++o) {
      if (map.state_of(self[o]) != VoxelState::Free) continue;
      const int local[3] = {o & M, (o >> B) & M, o >> (2 * B)};
      bool frontier = false;
      for (int axis = 0; axis < 3 && !frontier; ++axis) {
        const int k = kStride[axis];
        // +axis: inside the block, or the same row of the + face neighbour's first layer.
        frontier = local[axis] < M ? self[o + k] == VoxelMap::kUnknown : unknown(face[2 * axis], o - M * k);
        if (!frontier)
          frontier = local[axis] > 0 ? self[o - k] == VoxelMap::kUnknown : unknown(face[2 * axis + 1], o + M * k);
      }
      if (frontier) out.push_back(Grid::voxel_of(block->index, o));
    }
  }
}

}  // namespace travexplorer
