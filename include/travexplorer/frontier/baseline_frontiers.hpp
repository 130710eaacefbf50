#pragma once
/// Frontier cells of the baseline representations of the paper's comparison
/// (Fig. "frontier representations"): 2-D frontiers on a single-floor
/// top-down projection (VLFM / ApexNav style) and unconstrained 3-D frontiers
/// (FUEL style). FrontierManager::extract_baseline clusters them like the
/// traversable frontiers.

#include <vector>

#include "travexplorer/core/types.hpp"

namespace travexplorer {

class VoxelMap;

/// 2-D frontier cells: the map is projected onto a grid over the xy extent of
/// the known voxels, using only layers whose centres lie in
/// (floor_z + band_min_m, floor_z + band_max_m]. A column is occupied when any
/// band voxel is occupied, free when none is occupied and some is observed
/// free, unknown otherwise. A frontier cell is a free column with an unknown
/// 4-neighbour; it is reported at the support layer of the floor (the voxel
/// containing floor_z - 1e-3). Appends to `out` (cleared first). O(xy extent x band).
void projected_2d_frontier_cells(const VoxelMap& map, double floor_z_m, double band_min_m, double band_max_m,
                                 std::vector<VoxelIndex>& out);

/// 3-D frontier cells: observed-free voxels with an unknown 6-neighbour.
/// Appends to `out` (cleared first). O(known voxels).
void unconstrained_3d_frontier_cells(const VoxelMap& map, std::vector<VoxelIndex>& out);

}  // namespace travexplorer
