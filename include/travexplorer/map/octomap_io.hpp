#pragma once
/// Reading and writing VoxelMaps as OctoMap files, so maps open in octovis and
/// other OctoMap tools. OctoMap is a private dependency: only src/ includes it.
///
/// OctoMap's key of a coordinate c is floor(c / resolution) + 2^15, the same
/// floor rule as GridGeometry, so voxel (i, j, k) is OctoMap key
/// (i + 2^15, j + 2^15, k + 2^15) and the voxel centres coincide.

#include <filesystem>

#include "travexplorer/map/voxel_map.hpp"

namespace travexplorer {

/// Writes the known voxels of `map` to `path`: ".bt" (binary: occupied/free
/// bit per leaf, as OctoMap's writeBinary) or ".ot" (full: float log-odds per
/// node). The tree uses the map's resolution, hit/miss probabilities,
/// clamping and occupancy threshold; equal siblings are pruned. Unknown voxels
/// stay unknown. Throws InputError naming the file for another extension, a
/// map beyond OctoMap's +-2^15-voxel key range, or a write failure.
void save_octomap(const VoxelMap& map, const std::filesystem::path& path);

/// Reads a ".bt" or ".ot" OcTree file into a new VoxelMap: `base` with the
/// file's resolution. ".bt": occupied leaves become occupied voxels
/// (logit(p_max)), free leaves free voxels (logit(p_min)). ".ot": each leaf's
/// log-odds, clamped to [logit(p_min), logit(p_max)], so the state follows
/// base.p_occupied (an .ot file carries no threshold). Pruned inner nodes are
/// expanded to all the leaf voxels they cover. Throws InputError naming the
/// file when it is missing, unreadable, of another extension or tree type,
/// truncated or otherwise corrupt; ConfigError if `base` is invalid with the
/// file's resolution.
[[nodiscard]] VoxelMap load_octomap(const std::filesystem::path& path, const VoxelMapConfig& base = VoxelMapConfig{});

}  // namespace travexplorer
